#include "bodyshape/mesh/topology.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <set>

#include "bodyshape/core/error.h"
#include "bodyshape/mesh/primitives.h"

namespace bodyshape {
namespace {

// Euler characteristic V − E + F = 2 − 2g − b holds for every primitive (genus 0).
void expect_euler(const Mesh& m, int expected) {
  const auto E = edges(m.F);
  EXPECT_EQ(m.V.rows() - E.rows() + m.F.rows(), expected);
}

// The signed volume of a closed outward-oriented mesh (divergence theorem).
double signed_volume(const Mesh& m) {
  double vol = 0;
  for (Eigen::Index f = 0; f < m.F.rows(); ++f) {
    const Eigen::Vector3d a = m.V.row(m.F(f, 0)), b = m.V.row(m.F(f, 1)), c = m.V.row(m.F(f, 2));
    vol += a.dot(b.cross(c)) / 6.0;
  }
  return vol;
}

TEST(Topology, PrimitivesAreClosedOutwardAndHaveTheRightCounts) {
  const Mesh ico = icosphere(1.0, 3);
  EXPECT_EQ(ico.V.rows(), 10 * 64 + 2);
  expect_euler(ico, 2);
  EXPECT_TRUE(boundary_loops(ico.F).empty());
  // Volume converges to 4/3 π from below; at 642 vertices it is within 1.5 %.
  EXPECT_NEAR(signed_volume(ico), 4.0 / 3.0 * std::numbers::pi, 0.015 * 4.2);
  EXPECT_GT(signed_volume(ico), 0);

  const Mesh uv = uv_sphere(2.0, 12, 24);
  expect_euler(uv, 2);
  EXPECT_TRUE(boundary_loops(uv.F).empty());
  EXPECT_GT(signed_volume(uv), 0);

  const Mesh cyl = cylinder(0.3, 0.2, 1.5, 64, 4);
  expect_euler(cyl, 2);
  EXPECT_TRUE(boundary_loops(cyl.F).empty());
  // Inscribed polygon area: n/2 · sin(2π/n) · a · b.
  const double area = 64 / 2.0 * std::sin(2 * std::numbers::pi / 64) * 0.3 * 0.2;
  EXPECT_NEAR(signed_volume(cyl), area * 1.5, 1e-12);

  const Mesh bx = box({0, 0, 0}, {1, 2, 3}, 3);
  expect_euler(bx, 2);
  EXPECT_TRUE(boundary_loops(bx.F).empty());
  EXPECT_NEAR(signed_volume(bx), 6.0, 1e-12);
}

TEST(Topology, GridBoundaryAreaAndNormals) {
  const Mesh g = grid(2.0, 1.0, 8, 4);
  expect_euler(g, 1);
  const auto loops = boundary_loops(g.F);
  ASSERT_EQ(loops.size(), 1u);
  EXPECT_EQ(loops[0].size(), 2u * (8 + 4));
  EXPECT_NEAR(face_areas(g.V, g.F).sum(), 2.0, 1e-12);
  const Normals N = vertex_normals(g.V, g.F);
  for (Eigen::Index i = 0; i < N.rows(); ++i) EXPECT_NEAR(N(i, 2), 1.0, 1e-12);
  // Loop is a cycle along existing edges.
  const auto nb = vertex_neighbors(g.F, g.V.rows());
  for (size_t k = 0; k < loops[0].size(); ++k) {
    const int a = loops[0][k], b = loops[0][(k + 1) % loops[0].size()];
    const auto& n = nb[static_cast<size_t>(a)];
    EXPECT_TRUE(std::binary_search(n.begin(), n.end(), b));
  }
}

TEST(Topology, SphereNormalsPointRadially) {
  const Mesh s = icosphere(0.5, 4);
  const Normals N = vertex_normals(s.V, s.F);
  for (Eigen::Index i = 0; i < s.V.rows(); ++i) {
    EXPECT_GT(N.row(i).dot(s.V.row(i).normalized()), 0.9999);
  }
  const Normals FN = face_normals(s.V, s.F);
  for (Eigen::Index f = 0; f < s.F.rows(); ++f) {
    const Eigen::RowVector3d c = (s.V.row(s.F(f, 0)) + s.V.row(s.F(f, 1)) + s.V.row(s.F(f, 2))) / 3;
    EXPECT_GT(FN.row(f).dot(c.normalized()), 0.999);
  }
}

TEST(Topology, NeighborsMatchBruteForceEdges) {
  const Mesh s = icosphere(1.0, 2);
  const auto nb = vertex_neighbors(s.F, s.V.rows());
  const auto E = edges(s.F);
  std::set<std::pair<int, int>> from_nb;
  for (size_t v = 0; v < nb.size(); ++v) {
    for (int w : nb[v]) from_nb.emplace(std::min<int>(int(v), w), std::max<int>(int(v), w));
  }
  ASSERT_EQ(from_nb.size(), static_cast<size_t>(E.rows()));
  for (Eigen::Index e = 0; e < E.rows(); ++e) EXPECT_TRUE(from_nb.count({E(e, 0), E(e, 1)}));
  // Icosphere valences are 5 (12 original vertices) or 6.
  for (size_t v = 0; v < nb.size(); ++v) EXPECT_EQ(nb[v].size(), v < 12 ? 5u : 6u);
  const auto vf = vertex_faces(s.F, s.V.rows());
  for (size_t v = 0; v < vf.size(); ++v) EXPECT_EQ(vf[v].size(), nb[v].size());
  // Edge lengths of a unit icosphere at level 2 are all near 2π/... : check against brute force.
  const auto L = edge_lengths(s.V, s.F);
  for (Eigen::Index e = 0; e < E.rows(); ++e) {
    EXPECT_DOUBLE_EQ(L(e), (s.V.row(E(e, 0)) - s.V.row(E(e, 1))).norm());
  }
  EXPECT_NEAR(mean_edge_length(s.V, s.F), L.mean(), 1e-15);
}

TEST(Topology, ComponentsAndSubmesh) {
  Mesh a = icosphere(1.0, 1);
  Mesh b = box({3, 0, 0}, {4, 1, 1}, 2);
  Mesh both;
  both.V.resize(a.V.rows() + b.V.rows() + 1, 3);
  both.V << a.V, b.V, Eigen::RowVector3d(9, 9, 9);  // plus one isolated vertex
  both.F.resize(a.F.rows() + b.F.rows(), 3);
  both.F << a.F, (b.F.array() + int(a.V.rows())).matrix();
  int count = 0;
  const Eigen::VectorXi label = connected_components(both.F, both.V.rows(), &count);
  EXPECT_EQ(count, 3);
  for (Eigen::Index i = 0; i < a.V.rows(); ++i) EXPECT_EQ(label(i), 0);
  for (Eigen::Index i = 0; i < b.V.rows(); ++i) EXPECT_EQ(label(a.V.rows() + i), 1);
  EXPECT_EQ(label(both.V.rows() - 1), 2);

  std::vector<int> keep;
  for (int f = int(a.F.rows()); f < both.F.rows(); ++f) keep.push_back(f);
  std::vector<int> old;
  const Mesh sub = submesh(both, keep, &old);
  EXPECT_EQ(sub.V.rows(), b.V.rows());
  EXPECT_EQ(sub.F, b.F);  // order kept, so indices shift back exactly
  for (size_t i = 0; i < old.size(); ++i) EXPECT_EQ(old[i], int(a.V.rows() + i));
}

TEST(Topology, BoundaryLoopsOfACylinderWithoutCaps) {
  Mesh c = cylinder(1, 1, 1, 16, 3);
  std::vector<int> side;
  for (int f = 0; f < 16 * 3 * 2; ++f) side.push_back(f);
  const Mesh tube = submesh(c, side);
  const auto loops = boundary_loops(tube.F);
  ASSERT_EQ(loops.size(), 2u);
  EXPECT_EQ(loops[0].size(), 16u);
  EXPECT_EQ(loops[1].size(), 16u);
}

TEST(Topology, BadInputIsRejected) {
  Faces F(1, 3);
  F << 0, 1, 5;
  EXPECT_THROW(vertex_neighbors(F, 3), InvalidInput);
  EXPECT_THROW(bounding_box(Vertices(0, 3)), InvalidInput);
  EXPECT_THROW(icosphere(-1, 2), InvalidInput);
  const BoundingBox bb = bounding_box(box({-1, -2, -3}, {1, 2, 3}).V);
  EXPECT_EQ(bb.extent(), Eigen::Vector3d(2, 4, 6));
}

}  // namespace
}  // namespace bodyshape
