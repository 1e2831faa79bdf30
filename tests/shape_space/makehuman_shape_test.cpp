// Shape-space properties on the MakeHuman base body (13 380 vertices): the real template size.
#include <gtest/gtest.h>

#include <limits>
#include <random>

#include "bodyshape/shape_space/laplace_coordinates.h"
#include "bodyshape/shape_space/reconstruction.h"
#include "bodyshape/synth/makehuman.h"
#include "shape_space/synthetic_shapes.h"
#include "test_util.h"

namespace bodyshape {
namespace {

TEST(MakeHumanShape, LaplaceCoordinatesAreRigidInvariant) {
  const Mesh body = read_base_body(testing::makehuman_dir()).body();
  ASSERT_EQ(body.V.rows(), 13380);
  const LaplaceTopology topo(body.F, body.V.rows());
  const Vertices omega = laplace_coordinates(body.V, topo);
  const Vertices moved = testing::rigid_motion(body.V, {0.3, 1.0, -0.2}, 2.1, {0.5, 1.0, -3.0});
  const double err = (laplace_coordinates(moved, topo) - omega).cwiseAbs().maxCoeff();
  EXPECT_LT(err, 1e-12 * omega.cwiseAbs().maxCoeff());
}

TEST(MakeHumanShape, ReconstructsTheBodyFromItsOwnCoordinates) {
  const Mesh body = read_base_body(testing::makehuman_dir()).body();
  const LaplaceTopology topo(body.F, body.V);  // longest-edge first neighbours
  const Vertices omega = laplace_coordinates(body.V, topo);
  // Starts: (a) Gaussian noise of 3 % of each vertex's shortest edge (fingers and toes have
  // 1 mm edges, so a fixed noise of a fraction of a millimetre would scramble their normals);
  // (b) the same plus a smooth 2 % stretch of x along the height, a low-frequency deformation
  // that changes E_human very little (the ill-conditioned direction of Laplacian
  // reconstruction), measured here, not bounded.
  std::mt19937_64 rng(17);
  std::normal_distribution<double> N(0, 1);
  Vertices noisy = body.V, stretched = body.V;
  for (Eigen::Index i = 0; i < body.V.rows(); ++i) {
    double shortest = std::numeric_limits<double>::infinity();
    for (int a = topo.ring_start()[i]; a < topo.ring_start()[i + 1]; ++a)
      shortest = std::min(shortest, (body.V.row(topo.ring_index()[a]) - body.V.row(i)).norm());
    for (int c = 0; c < 3; ++c) noisy(i, c) += 0.03 * shortest * N(rng);
    stretched.row(i) = noisy.row(i);
    stretched(i, 0) *= 1.0 + 0.02 * std::sin(3.0 * body.V(i, 1));
  }
  for (int which = 0; which < 2; ++which) {
    const Vertices& start = which == 0 ? noisy : stretched;
    const double start_err = testing::rigid_aligned_distances(start, body.V).mean();
    ReconstructionOptions o;
    o.max_iterations = 300;
    const ReconstructionResult r = reconstruct_from_coordinates(start, topo, omega, o);
    const Eigen::VectorXd d = testing::rigid_aligned_distances(r.V, body.V);
    std::printf(
        "MakeHuman body, %s start (mean error %.3f mm): max error %.4f mm, mean %.4f mm, %s, "
        "%.2f s\n",
        which == 0 ? "noisy" : "stretched", 1e3 * start_err, 1e3 * d.maxCoeff(), 1e3 * d.mean(),
        r.message.c_str(), r.seconds);
    EXPECT_LT(r.final_energy, 0.05 * r.initial_energy);
    // From a noisy start the paper's quasi-Newton removes the noise (a local correction).
    if (which == 0) {
      EXPECT_LT(d.mean(), 0.5 * start_err);
      EXPECT_LT(d.maxCoeff(), 1e-3);  // sub-millimetre
    }
  }
}

}  // namespace
}  // namespace bodyshape
