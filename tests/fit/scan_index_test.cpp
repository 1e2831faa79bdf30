#include "bodyshape/fit/scan_index.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>

#include "bodyshape/core/error.h"
#include "bodyshape/mesh/primitives.h"

namespace bodyshape {
namespace {

// Mean angle (radians) between the index's normals and the sphere's radial directions.
double mean_angle_to_radial(const ScanIndex& index, const Vertices& exact) {
  double sum = 0;
  for (Eigen::Index i = 0; i < exact.rows(); ++i) {
    const double c = index.N().row(i).dot(exact.row(i).normalized());
    sum += std::acos(std::clamp(c, -1.0, 1.0));
  }
  return sum / static_cast<double>(exact.rows());
}

TEST(ScanIndex, SmoothedNormalsRecoverTheSurfaceOfANoisySphere) {
  // A 30 cm sphere at about 5 mm edges with 4.5 mm Gaussian vertex noise (the squat noise
  // check's): the face normals scatter by tens of degrees; averaged over 1.5 cm they point
  // outwards again. On the clean sphere the averaging changes them by little.
  const Mesh clean = icosphere(0.3, 6);
  Mesh noisy = clean;
  std::mt19937_64 rng(3);
  std::normal_distribution<double> n(0, 0.0045);
  for (Eigen::Index i = 0; i < noisy.V.rows(); ++i)
    noisy.V.row(i) += Eigen::RowVector3d(n(rng), n(rng), n(rng));
  noisy.N = Normals();  // recomputed from the faces by the index

  const double raw = mean_angle_to_radial(ScanIndex(noisy), clean.V);
  const double smooth = mean_angle_to_radial(ScanIndex(noisy, 0.015), clean.V);
  std::printf("[ measured ] noisy sphere normals: %.1f deg raw, %.1f deg averaged over 1.5 cm\n",
              raw * 180 / M_PI, smooth * 180 / M_PI);
  EXPECT_GT(raw, 20 * M_PI / 180);
  EXPECT_LT(smooth, 0.5 * raw);

  Mesh plain = clean;
  plain.N = Normals();
  EXPECT_LT(mean_angle_to_radial(ScanIndex(plain, 0.015), clean.V), 0.5 * M_PI / 180);
  EXPECT_THROW(ScanIndex(plain, -1), InvalidInput);
  EXPECT_THROW(ScanIndex(plain, std::nan("")), InvalidInput);
}

}  // namespace
}  // namespace bodyshape
