// Tests of E_human (paper eq. 8) and of the reconstruction of a mesh from its Laplace
// coordinates (paper §5.4).
#include "bodyshape/shape_space/reconstruction.h"

#include <gtest/gtest.h>

#include <random>

#include "bodyshape/core/error.h"
#include "bodyshape/mesh/primitives.h"
#include "bodyshape/mesh/topology.h"
#include "shape_space/synthetic_shapes.h"

namespace bodyshape {
namespace {

/// Max distance between corresponding vertices after the best rigid alignment (Kabsch).
double rigid_aligned_error(const Vertices& A, const Vertices& B) {
  const Eigen::RowVector3d ca = A.colwise().mean(), cb = B.colwise().mean();
  const Eigen::MatrixX3d a = A.rowwise() - ca, b = B.rowwise() - cb;
  const Eigen::Matrix3d H = a.transpose() * b;
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(H, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d D = Eigen::Matrix3d::Identity();
  D(2, 2) = (svd.matrixV() * svd.matrixU().transpose()).determinant() < 0 ? -1 : 1;
  const Eigen::Matrix3d R = svd.matrixV() * D * svd.matrixU().transpose();  // b ≈ R a
  return ((a * R.transpose()) - b).rowwise().norm().maxCoeff();
}

TEST(HumanEnergy, GradientMatchesFiniteDifferences) {
  // A non-symmetric mesh and target coordinates from a different shape, so every term of the
  // gradient (linear part, normal, first-neighbour tangent) is active.
  const Mesh sphere = icosphere(1.0, 2);
  const LaplaceTopology topo(sphere.F, sphere.V.rows());
  const Vertices V = testing::bend(testing::limb_shape(sphere.V, 0.3, 0.25, 0.6, 0.2), 0.5, 0.3);
  const Vertices omega = laplace_coordinates(
      testing::limb_shape(sphere.V, 0.35, 0.2, 0.5, -0.1), topo);
  Vertices G;
  const double e = human_energy(V, topo, omega, &G);
  EXPECT_GT(e, 0);
  std::mt19937_64 rng(7);
  std::uniform_int_distribution<Eigen::Index> pick(0, V.rows() - 1);
  const double h = 1e-6;
  double max_rel = 0;
  for (int s = 0; s < 60; ++s) {
    const Eigen::Index i = pick(rng);
    for (int c = 0; c < 3; ++c) {
      Vertices Vp = V, Vm = V;
      Vp(i, c) += h;
      Vm(i, c) -= h;
      const double fd =
          (human_energy(Vp, topo, omega) - human_energy(Vm, topo, omega)) / (2 * h);
      max_rel = std::max(max_rel, std::abs(fd - G(i, c)) / (G.cwiseAbs().maxCoeff()));
    }
  }
  EXPECT_LT(max_rel, 1e-6) << "largest FD discrepancy relative to max |gradient|";
  // Directional derivative along a random direction: checks all entries at once.
  Vertices D = Vertices::Random(V.rows(), 3);
  const double fd = (human_energy(V + h * D, topo, omega) - human_energy(V - h * D, topo, omega)) /
                    (2 * h);
  const double an = (G.array() * D.array()).sum();
  EXPECT_NEAR(fd, an, 1e-6 * std::abs(an));
}

TEST(HumanEnergy, ZeroAtOwnCoordinatesAndRigidInvariant) {
  const Mesh sphere = icosphere(1.0, 2);
  const LaplaceTopology topo(sphere.F, sphere.V.rows());
  const Vertices V = testing::limb_shape(sphere.V, 0.3, 0.25, 0.6, 0.2);
  const Vertices omega = laplace_coordinates(V, topo);
  EXPECT_LT(human_energy(V, topo, omega), 1e-28);
  const Vertices W = testing::rigid_motion(V, {1, 2, 3}, 0.7, {0.5, -1, 2});
  EXPECT_LT(human_energy(W, topo, omega), 1e-26);
  Vertices G;
  human_energy(testing::bend(V, 0.4, 0.3), topo, omega, &G);
  // Translation invariance: the gradient sums to zero.
  EXPECT_LT(G.colwise().sum().norm(), 1e-12 * G.norm());
}

}  // namespace
}  // namespace bodyshape

namespace bodyshape {
namespace {

struct Case {
  const char* name;
  ReconstructionMethod method;
};

TEST(Reconstruction, Explore) {
  const Mesh sphere = icosphere(1.0, 3);
  const LaplaceTopology topo(sphere.F, sphere.V.rows());
  const Vertices V = testing::limb_shape(sphere.V, 0.12, 0.1, 0.5, 0.15);
  const Vertices omega = laplace_coordinates(V, topo);
  std::mt19937_64 rng(3);
  std::normal_distribution<double> N(0, 1);
  Vertices noisy = V;
  for (Eigen::Index i = 0; i < V.rows(); ++i)
    for (int c = 0; c < 3; ++c) noisy(i, c) += 0.003 * N(rng);
  const Vertices bent = testing::bend(V, 0.6, 0.15);
  const Vertices other = testing::limb_shape(sphere.V, 0.14, 0.09, 0.45, 0.0);
  for (const auto& [sname, start] : std::vector<std::pair<const char*, Vertices>>{
           {"noisy", noisy}, {"bent", bent}, {"other", other}}) {
    for (const Case& c : {Case{"qn", ReconstructionMethod::QuasiNewton},
                          Case{"ff", ReconstructionMethod::FixedFrame},
                          Case{"ff+qn", ReconstructionMethod::FixedFrameThenQuasiNewton}}) {
      ReconstructionOptions o;
      o.method = c.method;
      const auto r = reconstruct_from_coordinates(start, topo, omega, o);
      std::printf("%s %s: err %.3g mm, %s, %.3f s\n", sname, c.name,
                  1e3 * rigid_aligned_error(r.V, V), r.message.c_str(), r.seconds);
    }
  }
}

}  // namespace
}  // namespace bodyshape
