// Geodesic disk areas and the node-potential descriptor against analytic areas (plane disk,
// spherical cap), a Monte-Carlo integral of the same interpolated field, and its derivative.
#include "bodyshape/geodesic/disk_area.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <numbers>
#include <random>

#include "bodyshape/core/error.h"
#include "geodesic/test_meshes.h"

namespace bodyshape {
namespace {

int nearest_vertex(const Mesh& m, const Eigen::Vector3d& p) {
  Eigen::Index arg = 0;
  (m.V.rowwise() - p.transpose()).rowwise().squaredNorm().minCoeff(&arg);
  return static_cast<int>(arg);
}

double mean_edge(const Mesh& m) {
  double sum = 0;
  for (Eigen::Index f = 0; f < m.F.rows(); ++f)
    for (int k = 0; k < 3; ++k) sum += (m.V.row(m.F(f, k)) - m.V.row(m.F(f, (k + 1) % 3))).norm();
  return sum / (3.0 * m.F.rows());
}

// Tolerance of the descriptor at radius a on a mesh with mean edge h. Interpolating the distance
// linearly inside each face overestimates it (the distance is convex across the front), so the
// disk shrinks by a relative ~c (h/a)²; measured c: 0.13 on the regular 5.7 mm grid, 0.2 with
// jittered vertices, 0.14 on the icosphere and 0.35 on the staggered UV sphere (at a = 1 cm,
// h/a = 0.57); at a >= 5 cm the error is at most 0.4 % (marching and polyhedral area).
double descriptor_tolerance(double h, double a) {
  return 0.4 * (h / a) * (h / a) + 0.004;
}

TEST(DiskArea, DescriptorRadiiAreThePapers) {
  const Eigen::VectorXd r = descriptor_radii();
  ASSERT_EQ(r.size(), 20);
  for (int k = 0; k < 20; ++k) EXPECT_NEAR(r[k], 0.01 * (k + 1), 1e-15);
}

// Plane: the descriptor is 1 at every radius (the disk lies inside the 1 m square).
TEST(DiskArea, PlaneDescriptorIsOne) {
  for (double jitter : {0.0, 0.3}) {
    const Mesh m = testmesh::square(201, 1.0, jitter, 5);  // 5 mm edges
    FastMarching fm(m);
    for (const Eigen::Vector3d& c :
         {Eigen::Vector3d(0.013, -0.021, 0), Eigen::Vector3d(-0.1, 0.08, 0)}) {
      const int v = nearest_vertex(m, c);
      const Eigen::VectorXd radii = descriptor_radii();
      const Eigen::VectorXd d = disk_area_descriptor(fm, v, radii);
      const double h = mean_edge(m);
      double worst = 0;  // largest error / tolerance
      for (int k = 0; k < 20; ++k) {
        EXPECT_NEAR(d[k], 1.0, descriptor_tolerance(h, radii[k])) << "radius " << radii[k];
        worst = std::max(worst, std::abs(d[k] - 1) / ((h / radii[k]) * (h / radii[k])));
      }
      std::printf(
          "[plane, jitter %.1f, h = %.1f mm] |descriptor - 1|: 1 cm %.2e, 2 cm %.2e, 5 cm "
          "%.2e, 10 cm %.2e, 20 cm %.2e; max |d-1| / (h/a)^2 = %.3f\n",
          jitter, 1000 * h, std::abs(d[0] - 1), std::abs(d[1] - 1), std::abs(d[4] - 1),
          std::abs(d[9] - 1), std::abs(d[19] - 1), worst);
      EXPECT_LE(d.maxCoeff(), 1.0 + 1e-9);  // never larger than the flat disk
    }
  }
}

// Sphere of radius R: the cap of geodesic radius a has area 2πR²(1 - cos(a / R)).
TEST(DiskArea, SphereDescriptorMatchesSphericalCap) {
  for (const Mesh& m : {testmesh::icosphere(5, 0.15), testmesh::staggered_uv_sphere(160, 80)}) {
    const double R = m.V.row(0).norm();
    Mesh scaled = m;
    scaled.V *= 0.15 / R;
    FastMarching fm(scaled);
    const int v = nearest_vertex(scaled, 0.15 * Eigen::Vector3d(0.2, 0.9, -0.3).normalized());
    const Eigen::VectorXd radii = descriptor_radii();
    const Eigen::VectorXd d = disk_area_descriptor(fm, v, radii);
    const double h = mean_edge(scaled);
    double worst = 0, far_rel = 0;
    for (int k = 0; k < 20; ++k) {
      const double a = radii[k];
      const double cap = 2 * std::numbers::pi * 0.15 * 0.15 * (1 - std::cos(a / 0.15));
      const double rel = std::abs(d[k] / (cap / (std::numbers::pi * a * a)) - 1);
      EXPECT_LT(rel, descriptor_tolerance(h, a)) << "radius " << a;
      worst = std::max(worst, rel / ((h / a) * (h / a)));
      if (a >= 0.05) far_rel = std::max(far_rel, rel);
    }
    std::printf(
        "[sphere R = 15 cm, %ld vertices, h = %.1f mm] descriptor at 20 cm %.4f (cap "
        "%.4f); relative error at 1 cm %.2e, max over 5..20 cm %.2e; max rel / (h/a)^2 = "
        "%.3f\n",
        static_cast<long>(scaled.V.rows()), 1000 * h, d[19],
        2 * 0.15 * 0.15 * (1 - std::cos(0.2 / 0.15)) / (0.2 * 0.2),
        std::abs(d[0] / (2 * 0.0225 * (1 - std::cos(0.01 / 0.15)) / 1e-4) - 1), far_rel, worst);
  }
}

// The clipped-face integral equals a Monte-Carlo integral of the same piecewise-linear field.
TEST(DiskArea, PartialFacesMatchMonteCarloOfInterpolatedField) {
  const Mesh m = testmesh::icosphere(2, 0.3);  // coarse: most of the disk is partial faces
  FastMarching fm(m);
  fm.march(7);
  const Eigen::VectorXd radii = Eigen::VectorXd::LinSpaced(6, 0.02, 0.5);
  const Eigen::VectorXd exact = geodesic_disk_areas(fm, radii);
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u01(0, 1);
  Eigen::VectorXd mc = Eigen::VectorXd::Zero(radii.size());
  const int samples = 4000;
  for (int f = 0; f < fm.num_faces(); ++f) {
    const auto& t = fm.face(f);
    for (int s = 0; s < samples; ++s) {
      double b1 = u01(rng), b2 = u01(rng);
      if (b1 + b2 > 1) {
        b1 = 1 - b1;
        b2 = 1 - b2;
      }
      const double d =
          (1 - b1 - b2) * fm.distance(t[0]) + b1 * fm.distance(t[1]) + b2 * fm.distance(t[2]);
      for (Eigen::Index k = 0; k < radii.size(); ++k)
        if (d <= radii[k]) mc[k] += fm.face_area(f) / samples;
    }
  }
  for (Eigen::Index k = 0; k < radii.size(); ++k) {
    // Standard error per face <= area / (2 sqrt(samples)), summed in quadrature over faces.
    EXPECT_NEAR(exact[k], mc[k],
                4 * 0.5 * std::sqrt(m.F.rows() * 1.0) * (4 * std::numbers::pi * 0.09 / m.F.rows()) /
                    std::sqrt(samples * 1.0))
        << "radius " << radii[k];
  }
}

// Counting partial faces makes the area differentiable in the radius: dA/da = perimeter 2πa.
TEST(DiskArea, AreaIsSmoothInTheRadius) {
  const Mesh m = testmesh::square(101, 1.0, 0.3, 2);
  FastMarching fm(m);
  fm.march(nearest_vertex(m, {0.01, 0.02, 0}), 0.3);
  const double eps = 1e-5;
  for (double a : {0.0537, 0.111, 0.2013}) {
    const Eigen::Vector2d r(a - eps, a + eps);
    const Eigen::VectorXd A = geodesic_disk_areas(fm, r);
    const double slope = (A[1] - A[0]) / (2 * eps);
    EXPECT_NEAR(slope / (2 * std::numbers::pi * a), 1.0, 0.02) << "a = " << a;
  }
}

TEST(DiskArea, BatchEqualsSingleAndRejectsBadRadii) {
  const Mesh m = testmesh::icosphere(4, 0.2);
  const FastMarching fm(m);
  const std::vector<int> vs = {0, 5, 77, 1000, 2001, 13, 14, 15, 16, 17, 18, 19};
  const Eigen::MatrixXd D = disk_area_descriptors(fm, vs, descriptor_radii());
  FastMarching single(m);
  for (size_t i = 0; i < vs.size(); ++i) {
    const Eigen::VectorXd d = disk_area_descriptor(single, vs[i], descriptor_radii());
    for (int k = 0; k < 20; ++k) ASSERT_EQ(D(static_cast<Eigen::Index>(i), k), d[k]);
  }
  single.march(0, 0.1);
  EXPECT_THROW(geodesic_disk_areas(single, Eigen::Vector2d(0.05, 0.2)), InvalidInput);
  EXPECT_THROW(disk_area_descriptor(single, 0, Eigen::Vector2d(0.0, 0.2)), InvalidInput);
  EXPECT_THROW(disk_area_descriptors(fm, std::vector<int>{-1}, descriptor_radii()), InvalidInput);
}

}  // namespace
}  // namespace bodyshape
