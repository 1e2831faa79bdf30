#include "bodyshape/fit/inside_scan.h"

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

TEST(InsideScan, ABodyOutsideTheScanIsDrawnOntoItAndOneInsideStays) {
  const Spheres s;
  const Eigen::RowVector3d origin = Eigen::RowVector3d::Zero();
  const InsideScanOptions o;
  // 1.5 cm outside: every vertex is drawn onto the scan (a uniform shrink costs the
  // displacement's Laplace offsets little against the hinge's 1.5 cm per vertex).
  const Vertices outside = s.at(0.315, origin);
  EXPECT_GT(share_outside(outside, s.index, 0.005, o.max_distance), 0.99);
  const Vertices V = keep_inside_scan(outside, s.topo, s.index, o);
  EXPECT_NEAR(mean_radius(V, origin), 0.3, 0.003);
  EXPECT_LT(share_outside(V, s.index, 0.005, o.max_distance), 0.01);
  // 1.5 cm inside: no vertex is outside, so the body does not move.
  const Vertices inside = s.at(0.285, origin);
  EXPECT_EQ(keep_inside_scan(inside, s.topo, s.index, o), inside);
}

TEST(InsideScan, APartlyOutsideBodyMovesBackAndTheWeightZeroIsTheIdentity) {
  // A body of the scan's size 1.5 cm off centre: its outer side is pulled in and the body moves
  // back towards the scan's centre, its far side (inside the scan) following; weight 0 leaves it.
  const Spheres s;
  const Eigen::RowVector3d off(0.015, 0, 0);
  const Vertices start = s.at(0.3, off);
  InsideScanOptions o;
  const Vertices V = keep_inside_scan(start, s.topo, s.index, o);
  EXPECT_LT(V.colwise().mean().norm(), 0.0075);
  EXPECT_LT(share_outside(V, s.index, 0.005, o.max_distance), 0.01);
  o.weight = 0;
  EXPECT_EQ(keep_inside_scan(start, s.topo, s.index, o), start);
}

TEST(InsideScan, FarPairsAreIgnored) {
  // A body 5 cm outside the scan is farther than max_distance (2 cm) from it: untouched.
  const Spheres s;
  const Vertices start = s.at(0.35, Eigen::RowVector3d::Zero());
  EXPECT_EQ(share_outside(start, s.index, 0.005, InsideScanOptions{}.max_distance), 0);
  EXPECT_EQ(keep_inside_scan(start, s.topo, s.index, InsideScanOptions{}), start);
}

TEST(InsideScan, OptionsOutOfRangeAndAMismatchedMeshAreErrors) {
  const Spheres s;
  const Vertices start = s.at(0.3, Eigen::RowVector3d::Zero());
  InsideScanOptions o;
  o.rounds = 0;
  EXPECT_THROW(keep_inside_scan(start, s.topo, s.index, o), InvalidInput);
  o = InsideScanOptions{};
  o.weight = -1;
  EXPECT_THROW(keep_inside_scan(start, s.topo, s.index, o), InvalidInput);
  EXPECT_THROW(keep_inside_scan(start.topRows(10), s.topo, s.index, InsideScanOptions{}),
               InvalidInput);
}

}  // namespace
}  // namespace bodyshape
