#include "bodyshape/fit/scan_term.h"

#include <gtest/gtest.h>

#include "bodyshape/core/error.h"
#include "bodyshape/mesh/primitives.h"

namespace bodyshape {
namespace {

double mean_radius(const Vertices& V, const Eigen::RowVector3d& centre) {
  return (V.rowwise() - centre).rowwise().norm().mean();
}

// A body sphere of 162 vertices; the scan is a finer sphere of radius 0.3 m at the origin.
struct Spheres {
  Mesh body = icosphere(1, 2);
  LaplaceTopology topo{body.F, body.V.rows()};
  Mesh scan = icosphere(0.3, 5);
  ScanIndex index{scan};
  Vertices at(double radius, const Eigen::RowVector3d& centre) const {
    return (body.V * radius).rowwise() + centre;
  }
};

TEST(ScanTerm, OneSidedABodyOutsideTheScanIsDrawnOntoItAndOneInsideStays) {
  const Spheres s;
  const Eigen::RowVector3d origin = Eigen::RowVector3d::Zero();
  const ScanTermOptions o;
  // 1.5 cm outside: every vertex is drawn onto the scan (a uniform shrink costs the
  // displacement's Laplace offsets little against the hinge's 1.5 cm per vertex).
  const Vertices outside = s.at(0.315, origin);
  EXPECT_GT(share_outside(outside, s.index, 0.005, o.max_distance), 0.99);
  const Vertices V = apply_scan_term(outside, s.topo, s.index, o);
  EXPECT_NEAR(mean_radius(V, origin), 0.3, 0.003);
  EXPECT_LT(share_outside(V, s.index, 0.005, o.max_distance), 0.01);
  // 1.5 cm inside: no vertex is outside, so the body does not move.
  const Vertices inside = s.at(0.285, origin);
  EXPECT_EQ(apply_scan_term(inside, s.topo, s.index, o), inside);
}

TEST(ScanTerm, APartlyOutsideBodyMovesBackAndTheWeightZeroIsTheIdentity) {
  // A body of the scan's size 1.5 cm off centre: its outer side is pulled in and the body moves
  // back towards the scan's centre, its far side (inside the scan) following; weight 0 leaves it.
  const Spheres s;
  const Eigen::RowVector3d off(0.015, 0, 0);
  const Vertices start = s.at(0.3, off);
  ScanTermOptions o;
  const Vertices V = apply_scan_term(start, s.topo, s.index, o);
  EXPECT_LT(V.colwise().mean().norm(), 0.0075);
  EXPECT_LT(share_outside(V, s.index, 0.005, o.max_distance), 0.01);
  o.weight = 0;
  EXPECT_EQ(apply_scan_term(start, s.topo, s.index, o), start);
}

TEST(ScanTerm, TwoSidedItDrawsABodyOntoTheScanFromInsideAndFromBumpsBothWays) {
  // Minimal clothing: the scan is the body's surface. 1.5 cm inside, the body is drawn out onto
  // it; a body whose vertices stand ±6 mm off the scan, alternately in and out, is brought to
  // within a quarter of that (the smoothness resists a pattern this fine).
  const Spheres s;
  const Eigen::RowVector3d origin = Eigen::RowVector3d::Zero();
  ScanTermOptions o;
  o.two_sided = true;
  const Vertices V = apply_scan_term(s.at(0.285, origin), s.topo, s.index, o);
  EXPECT_NEAR(mean_radius(V, origin), 0.3, 0.003);
  Vertices bumpy = s.at(0.3, origin);
  for (Eigen::Index j = 0; j < bumpy.rows(); ++j) bumpy.row(j) *= j % 2 ? 1.02 : 0.98;
  const auto off = [](const Vertices& W) {
    return ((W.rowwise().norm().array() - 0.3).abs()).mean();
  };
  EXPECT_GT(off(bumpy), 0.0059);
  EXPECT_LT(off(apply_scan_term(bumpy, s.topo, s.index, o)), 0.0015);
  // One-sided, the vertices inside stay where they are.
  o.two_sided = false;
  const Vertices one = apply_scan_term(bumpy, s.topo, s.index, o);
  EXPECT_LT(one.rowwise().norm().minCoeff(), 0.2945);
}

TEST(ScanTerm, FarPairsAreIgnored) {
  // A body 5 cm outside the scan is farther than max_distance (2 cm) from it: untouched.
  const Spheres s;
  const Vertices start = s.at(0.35, Eigen::RowVector3d::Zero());
  EXPECT_EQ(share_outside(start, s.index, 0.005, ScanTermOptions{}.max_distance), 0);
  EXPECT_EQ(apply_scan_term(start, s.topo, s.index, ScanTermOptions{}), start);
}

TEST(ScanTerm, OptionsOutOfRangeAndAMismatchedMeshAreErrors) {
  const Spheres s;
  const Vertices start = s.at(0.3, Eigen::RowVector3d::Zero());
  ScanTermOptions o;
  o.rounds = 0;
  EXPECT_THROW(apply_scan_term(start, s.topo, s.index, o), InvalidInput);
  o = ScanTermOptions{};
  o.weight = -1;
  EXPECT_THROW(apply_scan_term(start, s.topo, s.index, o), InvalidInput);
  EXPECT_THROW(apply_scan_term(start.topRows(10), s.topo, s.index, ScanTermOptions{}),
               InvalidInput);
}

}  // namespace
}  // namespace bodyshape
