// Tests of the localised Laplace coordinates (paper §4.2).
#include "bodyshape/shape_space/laplace_coordinates.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "bodyshape/core/error.h"
#include "bodyshape/mesh/primitives.h"
#include "bodyshape/mesh/topology.h"
#include "shape_space/synthetic_shapes.h"

namespace bodyshape {
namespace {

TEST(LaplaceCoordinates, FramesAreOrthonormalAndUseTheAreaWeightedNormal) {
  const Mesh s = icosphere(1.0, 2);
  const Vertices V = testing::bend(testing::limb_shape(s.V, 0.3, 0.2, 0.6, 0.2), 0.7, 0.3);
  const LaplaceTopology topo(s.F, V.rows());
  const LocalFrames fr = local_frames(V, topo);
  // f1 is the same vertex normal as mesh/topology's vertex_normals (area-weighted).
  const Normals N = vertex_normals(V, s.F);
  EXPECT_LT((fr.f1 - N).cwiseAbs().maxCoeff(), 1e-13);
  for (Eigen::Index j = 0; j < V.rows(); ++j) {
    const Eigen::Vector3d f1 = fr.f1.row(j), f2 = fr.f2.row(j), f3 = fr.f3.row(j);
    EXPECT_NEAR(f1.norm(), 1, 1e-14);
    EXPECT_NEAR(f2.norm(), 1, 1e-14);
    EXPECT_NEAR(f1.dot(f2), 0, 1e-14);
    EXPECT_LT((f3 - f1.cross(f2)).norm(), 1e-14);
    // f2 points towards the first neighbour, which is the smallest-index neighbour.
    const int k = topo.first_neighbor()[j];
    EXPECT_EQ(k, topo.ring_index()[topo.ring_start()[j]]);
    const Eigen::Vector3d e = (V.row(k) - V.row(j)).transpose();
    EXPECT_NEAR(f2.dot(e), (e - e.dot(f1) * f1).norm(), 1e-14);
  }
}

TEST(LaplaceCoordinates, OffsetsAreTheLaplacianAndTheFramesExpressThem) {
  const Mesh s = icosphere(1.0, 2);
  const Vertices V = testing::limb_shape(s.V, 0.3, 0.2, 0.6, 0.2);
  const LaplaceTopology topo(s.F, V.rows());
  const Vertices D = laplace_offsets(V, topo);
  const Eigen::MatrixX3d LV = combinatorial_laplacian(topo) * Eigen::MatrixX3d(V);
  EXPECT_LT((Eigen::MatrixX3d(D) - LV).cwiseAbs().maxCoeff(), 1e-15);
  // Paper §4.2 eq. 2: Δ_j = Σ_c ω_j^c f_c(v_j).
  const Vertices omega = laplace_coordinates(V, topo);
  const Vertices D2 = offsets_from_coordinates(omega, local_frames(V, topo));
  EXPECT_LT((D - D2).cwiseAbs().maxCoeff(), 1e-15);
}

TEST(LaplaceCoordinates, AnalyticValueAtTheSpherePole) {
  // At the pole of a UV sphere the ring is a circle at polar angle π/rings: Δ is along the
  // outward normal with length R(1 − cos(π/rings)), and has no tangential part.
  const double R = 0.7;
  const int rings = 12;
  const Mesh s = uv_sphere(R, rings, 16);
  const LaplaceTopology topo(s.F, s.V.rows());
  const Vertices omega = laplace_coordinates(s.V, topo);
  EXPECT_NEAR(omega(0, 0), R * (1 - std::cos(std::numbers::pi / rings)), 1e-14);
  EXPECT_NEAR(omega(0, 1), 0, 1e-14);
  EXPECT_NEAR(omega(0, 2), 0, 1e-14);
}

TEST(LaplaceCoordinates, InvariantToRigidMotions) {
  const Mesh s = icosphere(1.0, 3);
  const Vertices V = testing::bend(testing::limb_shape(s.V, 0.12, 0.1, 0.5, 0.15), 0.5, 0.15);
  const LaplaceTopology topo(s.F, V.rows());
  const Vertices omega = laplace_coordinates(V, topo);
  const double scale = omega.cwiseAbs().maxCoeff();
  for (int trial = 0; trial < 3; ++trial) {
    const Vertices W = testing::rigid_motion(V, Eigen::Vector3d(1.0, trial - 1.0, 0.5 * trial),
                                             0.4 + trial, Eigen::Vector3d(2.0, -1.0, 0.3 * trial));
    const Vertices w = laplace_coordinates(W, topo);
    EXPECT_LT((w - omega).cwiseAbs().maxCoeff(), 1e-12 * scale) << "trial " << trial;
  }
  // A reflection is not a rigid motion: the normal flips relative to the tangent frame, so the
  // coordinates change (the oracle can fail).
  Vertices M = V;
  M.col(0) *= -1;
  EXPECT_GT((laplace_coordinates(M, topo) - omega).cwiseAbs().maxCoeff(), 0.1 * scale);
}

TEST(LaplaceCoordinates, ChangeMuchLessUnderBendingThanUnderShapeChange) {
  // A limb with near-isotropic triangles (on strongly anisotropic triangles the tangential
  // offsets are dominated by the stretch a bend causes, see the shape-space tests' family).
  const Mesh s = testing::limb_template(24, 50);
  const LaplaceTopology topo(s.F, s.V.rows());
  const Vertices A = testing::limb_shape(s.V, 0.065, 0.055, 0.8, 0.05);
  const Vertices B = testing::limb_shape(s.V, 0.075, 0.05, 0.8, 0.15);
  const Vertices bent = testing::bend(A, 0.8, 0.2);
  const Vertices wa = laplace_coordinates(A, topo);
  const double d_bend = (laplace_coordinates(bent, topo) - wa).norm();
  const double d_shape = (laplace_coordinates(B, topo) - wa).norm();
  // Positions: the same bend moves the vertices far more than the shape change does.
  const double p_bend = (bent - A).norm(), p_shape = (B - A).norm();
  std::printf("bend/shape change ratio: %.3f in Laplace coordinates, %.2f in positions\n",
              d_bend / d_shape, p_bend / p_shape);
  EXPECT_LT(d_bend / d_shape, 0.5);
  EXPECT_GT(p_bend / p_shape, 2);
}

TEST(LaplaceCoordinates, StoredFirstNeighbourAndBadInput) {
  const Mesh s = icosphere(1.0, 1);
  const LaplaceTopology topo(s.F, s.V.rows());
  const LaplaceTopology same(s.F, s.V.rows(), topo.first_neighbor());
  EXPECT_EQ(same.first_neighbor(), topo.first_neighbor());
  // A different valid choice (the largest neighbour) changes f2, f3 but not f1.
  std::vector<int> last(s.V.rows());
  for (Eigen::Index j = 0; j < s.V.rows(); ++j)
    last[j] = topo.ring_index()[topo.ring_start()[j + 1] - 1];
  const LaplaceTopology other(s.F, s.V.rows(), last);
  const Vertices w1 = laplace_coordinates(s.V, topo), w2 = laplace_coordinates(s.V, other);
  EXPECT_LT((w1.col(0) - w2.col(0)).cwiseAbs().maxCoeff(), 1e-15);
  // Reverse map: j is listed under its first neighbour.
  for (Eigen::Index j = 0; j < s.V.rows(); ++j) {
    const int k = topo.first_neighbor()[j];
    bool found = false;
    for (int a = topo.first_of_start()[k]; a < topo.first_of_start()[k + 1]; ++a)
      found = found || topo.first_of_index()[a] == j;
    EXPECT_TRUE(found);
  }
  std::vector<int> bad = topo.first_neighbor();
  bad[3] = 3;  // not a neighbour of itself
  EXPECT_THROW(LaplaceTopology(s.F, s.V.rows(), bad), InvalidInput);
  EXPECT_THROW(LaplaceTopology(s.F, s.V.rows() + 1), InvalidInput);  // isolated vertex
  Faces F = s.F;
  F(0, 0) = 1000;
  EXPECT_THROW(LaplaceTopology(F, s.V.rows()), InvalidInput);
  EXPECT_THROW(laplace_coordinates(s.V.topRows(5), topo), InvalidInput);
  try {
    LaplaceTopology(s.F, s.V.rows() + 1);
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("vertex " + std::to_string(s.V.rows())), std::string::npos)
        << e.what();
  }
}

TEST(LaplaceCoordinates, FeatureVectorRoundTrip) {
  const Mesh s = icosphere(1.0, 1);
  const LaplaceTopology topo(s.F, s.V.rows());
  const Vertices omega = laplace_coordinates(s.V * 0.3, topo);
  const Eigen::VectorXd x = feature_vector(omega, 0.42);
  ASSERT_EQ(x.size(), 3 * s.V.rows() + 1);
  EXPECT_EQ(x(3 * 5 + 2), omega(5, 2));
  Vertices w;
  double sc = 0;
  split_feature_vector(x, w, sc);
  EXPECT_EQ(w, omega);
  EXPECT_EQ(sc, 0.42);
  EXPECT_THROW(split_feature_vector(Eigen::VectorXd::Zero(5), w, sc), InvalidInput);
}

}  // namespace
}  // namespace bodyshape
