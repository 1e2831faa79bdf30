#include "bodyshape/mesh/smoothing.h"

#include <gtest/gtest.h>

#include <random>

#include "bodyshape/core/error.h"
#include "bodyshape/mesh/primitives.h"

namespace bodyshape {
namespace {

// Mean | ‖v‖ − R | over the vertices: the distance to the exact sphere.
double off_sphere(const Vertices& V, double R) {
  return (V.rowwise().norm().array() - R).abs().mean();
}

TEST(TaubinSmoothing, RemovesNoiseFromASphereWithoutShrinkingIt) {
  // A 30 cm sphere at about 5 mm edges with 4.5 mm Gaussian vertex noise, as the squat noise
  // check's scans: 5 λ|μ pairs bring the surface back close to the sphere, and the clean
  // sphere keeps its radius (plain Laplacian smoothing, μ = 0, would shrink it).
  const double R = 0.3;
  const Mesh clean = icosphere(R, 6);
  Mesh noisy = clean;
  std::mt19937_64 rng(4);
  std::normal_distribution<double> n(0, 0.0045);
  for (Eigen::Index i = 0; i < noisy.V.rows(); ++i)
    noisy.V.row(i) += Eigen::RowVector3d(n(rng), n(rng), n(rng));
  const double before = off_sphere(noisy.V, R);
  const double after = off_sphere(taubin_smooth(noisy).V, R);
  std::printf("[ measured ] noisy sphere: %.2f mm off the sphere, %.2f mm after smoothing\n",
              before * 1000, after * 1000);
  EXPECT_LT(after, 0.5 * before);
  const Mesh smoothed = taubin_smooth(clean);
  EXPECT_NEAR(smoothed.V.rowwise().norm().mean(), R, 0.002 * R);
  EXPECT_EQ(smoothed.F, clean.F);
}

TEST(TaubinSmoothing, KeepsAPlanesInteriorAndZeroIterationsIsIdentity) {
  // On a regular grid the umbrella operator vanishes at interior vertices whose one-ring is
  // symmetric, so a flat grid stays flat (z = 0 exactly), and 0 iterations changes nothing.
  const Mesh g = grid(1.0, 1.0, 20, 20);
  const Mesh s = taubin_smooth(g);
  EXPECT_EQ(s.V.col(2).cwiseAbs().maxCoeff(), 0.0);
  TaubinOptions none;
  none.iterations = 0;
  EXPECT_EQ(taubin_smooth(g, none).V, g.V);
  TaubinOptions bad;
  bad.mu = -0.1;  // |μ| < λ: not a Taubin filter
  EXPECT_THROW(taubin_smooth(g, bad), InvalidInput);
  bad = {};
  bad.iterations = -1;
  EXPECT_THROW(taubin_smooth(g, bad), InvalidInput);
}

}  // namespace
}  // namespace bodyshape
