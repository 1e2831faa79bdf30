// Farthest-point sampling (spread, invariants, seeds) and the average geodesic distance
// (sphere: πR/2; brute force over all vertex pairs).
#include "bodyshape/geodesic/sampling.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <numbers>
#include <set>

#include "bodyshape/core/error.h"
#include "geodesic/test_meshes.h"

namespace bodyshape {
namespace {

TEST(FarthestPointSampling, SpreadsPointsOnTheSphereNearThePackingBound) {
  const Mesh m = testmesh::icosphere(4);  // 2562 vertices
  FastMarching fm(m);
  FarthestPointOptions o;
  o.count = 60;
  o.seed = 3;
  const FarthestPointResult r = farthest_point_sampling(fm, o);
  ASSERT_EQ(r.samples.size(), 60u);
  EXPECT_EQ(std::set<int>(r.samples.begin(), r.samples.end()).size(), 60u);
  // Minimum pairwise geodesic (great-circle) distance of the samples.
  double min_pair = 1e9;
  for (size_t i = 0; i < r.samples.size(); ++i)
    for (size_t j = i + 1; j < r.samples.size(); ++j) {
      const Eigen::Vector3d a = m.V.row(r.samples[i]), b = m.V.row(r.samples[j]);
      min_pair = std::min(min_pair, std::atan2(a.cross(b).norm(), a.dot(b)));
    }
  // A hexagonal packing of n disks of diameter d on area 4π has n (√3/2) d² <= 4π, so no n
  // points have a larger separation than d_hex (up to curvature); greedy farthest-point
  // sampling is a 2-approximation of the best separation.
  const double d_hex = std::sqrt(8 * std::numbers::pi / (std::sqrt(3.0) * 60));
  std::printf(
      "[FPS 60 on the unit sphere] min pairwise %.4f, hexagonal packing bound %.4f, "
      "ratio %.3f; covering radius %.4f\n",
      min_pair, d_hex, min_pair / d_hex, r.distance.maxCoeff());
  EXPECT_GT(min_pair, 0.5 * d_hex);
  EXPECT_LT(min_pair, 1.05 * d_hex);
  // Greedy invariants: radius[i] is non-increasing; the final covering radius is below the
  // last one; radius[i] is the distance from samples[i] to the earlier samples.
  for (size_t i = 2; i < r.radius.size(); ++i) EXPECT_LE(r.radius[i], r.radius[i - 1]);
  EXPECT_LE(r.distance.maxCoeff(), r.radius.back());
  EXPECT_NEAR(min_pair, r.radius.back(), 0.01 * min_pair);
  // Every vertex's distance is its nearest sample's (up to marching error).
  for (Eigen::Index v = 0; v < m.V.rows(); v += 37) {
    const Eigen::Vector3d p = m.V.row(v), s = m.V.row(r.samples[static_cast<size_t>(r.nearest[v])]);
    EXPECT_NEAR(r.distance[v], std::atan2(p.cross(s).norm(), p.dot(s)), 0.01);
  }
}

TEST(FarthestPointSampling, SeedDecidesTheStartAndIsReproducible) {
  const Mesh m = testmesh::icosphere(3);
  FastMarching fm(m);
  FarthestPointOptions o;
  o.count = 20;
  o.seed = 5;
  const auto a = farthest_point_sampling(fm, o), b = farthest_point_sampling(fm, o);
  EXPECT_EQ(a.samples, b.samples);
  o.seed = 6;
  EXPECT_NE(farthest_point_sampling(fm, o).samples[0], a.samples[0]);
  o.start_vertex = 9;
  EXPECT_EQ(farthest_point_sampling(fm, o).samples[0], 9);
  o.count = 0;
  EXPECT_THROW(farthest_point_sampling(fm, o), InvalidInput);
  o.count = 5;
  o.start_vertex = static_cast<int>(m.V.rows());
  EXPECT_THROW(farthest_point_sampling(fm, o), InvalidInput);
}

TEST(FarthestPointSampling, PrunedMarchesEqualTheMinimumOverFullMarches) {
  const Mesh m = testmesh::square(61, 1.0, 0.3, 4);
  FastMarching fm(m);
  FarthestPointOptions o;
  o.count = 25;
  const auto r = farthest_point_sampling(fm, o);
  Eigen::VectorXd best = Eigen::VectorXd::Constant(m.V.rows(), 1e9);
  for (int s : r.samples) {
    fm.march(s);
    best = best.cwiseMin(fm.distance_vector());
  }
  // Voronoi cells are star-shaped along geodesics, so marching only the new cell loses nothing
  // (apart from the planar-front updates where two cells meet).
  const Eigen::ArrayXd diff = (r.distance - best).array().abs();
  const double max_rel = (diff / best.array().max(1e-9)).maxCoeff();
  std::printf(
      "[FPS pruned vs full marches] max |diff| %.2e m (edge %.2e m), mean %.2e m, max "
      "relative %.3f%%\n",
      diff.maxCoeff(), 1.0 / 60, diff.mean(), 100 * max_rel);
  EXPECT_LT(diff.maxCoeff(), 0.1 / 60);  // a tenth of an edge
  EXPECT_LT(diff.mean(), 1e-5);
}

TEST(FarthestPointSampling, EveryComponentIsSampled) {
  Mesh a = testmesh::icosphere(2), m;
  m.V.resize(a.V.rows() * 2, 3);
  m.V << a.V, (a.V.rowwise() + Eigen::RowVector3d(4, 0, 0));
  m.F.resize(a.F.rows() * 2, 3);
  m.F << a.F, (a.F.array() + static_cast<int>(a.V.rows())).matrix();
  FastMarching fm(m);
  FarthestPointOptions o;
  o.count = 2;
  o.start_vertex = 0;
  const auto r = farthest_point_sampling(fm, o);
  EXPECT_GE(r.samples[1], a.V.rows());
  EXPECT_TRUE(std::isinf(r.radius[1]));
  EXPECT_TRUE(r.distance.allFinite());
}

TEST(AverageGeodesicDistance, SphereIsPiROverTwo) {
  // Uniform points on a sphere of radius R are on average πR/2 apart (the angle between two
  // uniform directions has density sin(θ)/2 on [0, π], mean π/2).
  for (double R : {1.0, 0.35}) {
    const Mesh m = testmesh::icosphere(4, R);
    FastMarching fm(m);
    const AverageGeodesicResult r = average_geodesic_distance(fm);
    std::printf("[average geodesic distance, R = %.2f, 64 sources] %.5f vs πR/2 = %.5f (%.3f%%)\n",
                R, r.mean, std::numbers::pi * R / 2,
                100 * (r.mean / (std::numbers::pi * R / 2) - 1));
    EXPECT_NEAR(r.mean, std::numbers::pi * R / 2, 0.005 * std::numbers::pi * R / 2);
    EXPECT_EQ(r.sources.size(), 64u);
    double w = 0;
    for (double x : r.source_weight) w += x;
    EXPECT_NEAR(w, 1.0, 1e-12);
  }
  // The estimator against the exact vertex mean of the same fast-marching distances: measured
  // -0.316 % above comes from the marching (the polyhedron is shorter than the sphere and the
  // fronts meet at the antipode), not from estimating with 64 sources.
  const Mesh m = testmesh::icosphere(3);
  FastMarching fm(m);
  double all = 0;
  for (int s = 0; s < fm.num_vertices(); ++s) {
    fm.march(s);
    all += fm.distance_vector().sum();
  }
  all /= static_cast<double>(m.V.rows()) * static_cast<double>(m.V.rows());
  AverageGeodesicOptions o;
  o.num_sources = 16;
  const double est = average_geodesic_distance(fm, o).mean;
  std::printf(
      "[average geodesic distance, icosphere(3)] all pairs %.5f, 16-source estimate %.5f "
      "(%.3f%%)\n",
      all, est, 100 * (est / all - 1));
  EXPECT_NEAR(est, all, 0.001 * all);
}

TEST(AverageGeodesicDistance, MatchesAllPairsOnAnUnevenMesh) {
  // A plane patch with uneven density (vertices crowded to one side): the vertex-weighted mean
  // differs from the area-weighted one, and the estimate must follow the vertex weighting.
  Mesh m = testmesh::square(31, 1.0);
  for (Eigen::Index i = 0; i < m.V.rows(); ++i) {
    const double x = m.V(i, 0) + 0.5;  // 0..1
    m.V(i, 0) = x * x - 0.5;           // crowd towards x = -0.5
  }
  FastMarching fm(m);
  double all = 0;
  for (int s = 0; s < fm.num_vertices(); ++s) {
    fm.march(s);
    all += fm.distance_vector().sum();
  }
  all /= static_cast<double>(m.V.rows()) * static_cast<double>(m.V.rows());
  AverageGeodesicOptions o;
  o.num_sources = 64;
  const double est = average_geodesic_distance(fm, o).mean;
  // Unweighted mean over the sources (what sampling evenly in area would give).
  const auto r = average_geodesic_distance(fm, o);
  double plain = 0;
  for (double x : r.source_mean) plain += x / static_cast<double>(r.source_mean.size());
  std::printf(
      "[average geodesic distance, uneven plane] all pairs %.5f, estimate %.5f (%.3f%%), "
      "unweighted source mean %.5f (%.2f%%)\n",
      all, est, 100 * (est / all - 1), plain, 100 * (plain / all - 1));
  EXPECT_NEAR(est, all, 0.01 * all);
  EXPECT_GT(std::abs(plain - all), std::abs(est - all));
}

}  // namespace
}  // namespace bodyshape
