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

TEST(ScanIndex, NormalsFromTheFacesPointOutwardsAndNearestMatchesBruteForce) {
  // A 30 cm sphere at about 5 mm edges: the area-weighted vertex normals are radial.
  Mesh sphere = icosphere(0.3, 6);
  sphere.N = Normals();  // recomputed from the faces by the index
  const ScanIndex index(sphere);
  EXPECT_LT(mean_angle_to_radial(index, sphere.V), 0.5 * M_PI / 180);

  std::mt19937_64 rng(3);
  std::normal_distribution<double> n(0, 0.2);
  for (int q = 0; q < 200; ++q) {
    const Eigen::Vector3d p(n(rng), n(rng), n(rng));
    double d2 = 0;
    const int got = index.nearest(p, &d2);
    Eigen::Index best = 0;
    const double brute =
        (sphere.V.rowwise() - p.transpose()).rowwise().squaredNorm().minCoeff(&best);
    EXPECT_NEAR(d2, brute, 1e-15);
    EXPECT_NEAR((sphere.V.row(got).transpose() - p).squaredNorm(), brute, 1e-15);
  }
  EXPECT_THROW(ScanIndex(Mesh{}), InvalidInput);
  Mesh bad = sphere;
  bad.V(0, 0) = std::nan("");
  EXPECT_THROW(ScanIndex{bad}, InvalidInput);
}

}  // namespace
}  // namespace bodyshape
