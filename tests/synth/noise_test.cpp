// Noise oracles: each corruption changes exactly what it says (paper §6.3 models).
#include "bodyshape/synth/noise.h"

#include <gtest/gtest.h>

#include <cmath>
#include <iostream>

#include "bodyshape/core/error.h"
#include "bodyshape/mesh/primitives.h"
#include "bodyshape/mesh/topology.h"

namespace bodyshape {
namespace {

Mesh test_sphere() {
  Mesh s = icosphere(0.5, 5);  // 10242 vertices, R = 0.5 m
  s.V.rowwise() += Eigen::RowVector3d(0.2, 1.0, 0.0);
  return s;
}

TEST(Noise, GaussianSigmaIsTheRequestedFractionOfTheBoundingRadius) {
  const Mesh s = test_sphere();
  NoiseOptions o;
  o.gaussian = 0.01;
  o.seed = 7;
  const NoiseResult r = add_noise(s, o);
  ASSERT_EQ(r.mesh.V.rows(), s.V.rows());
  EXPECT_NEAR(r.bounding_radius, 0.5, 1e-9);
  EXPECT_NEAR(r.gaussian_sigma, 0.005, 1e-12);
  const Eigen::MatrixXd e = r.mesh.V - s.V;
  const double measured = std::sqrt(e.squaredNorm() / static_cast<double>(e.size()));
  std::cout << "gaussian: requested sigma " << r.gaussian_sigma << " m, measured " << measured
            << " m\n";
  EXPECT_NEAR(measured / r.gaussian_sigma, 1.0, 0.10);
  EXPECT_NEAR(r.measured_sigma, measured, 1e-12);
  // Isotropic: each axis has the same spread, and the mean offset is ~0.
  for (int k = 0; k < 3; ++k) {
    const double sk = std::sqrt(e.col(k).squaredNorm() / static_cast<double>(e.rows()));
    EXPECT_NEAR(sk / r.gaussian_sigma, 1.0, 0.05) << "axis " << k;
    EXPECT_NEAR(e.col(k).mean(), 0.0, 4 * r.gaussian_sigma / std::sqrt(e.rows()));
  }
  EXPECT_EQ(r.mesh.F, s.F);
  EXPECT_TRUE(r.outlier_vertices.empty());
}

TEST(Noise, OutliersFollowThePaperModel) {
  const Mesh s = test_sphere();
  NoiseOptions o;
  o.outliers = 0.02;  // the paper's 1/50
  o.seed = 11;
  const NoiseResult r = add_noise(s, o);
  const double n = static_cast<double>(s.V.rows()), p = 0.02;
  const double k = static_cast<double>(r.outlier_vertices.size());
  const double sd = std::sqrt(n * p * (1 - p));
  std::cout << "outliers: " << k << " of " << n << " vertices (expected " << n * p << " ± " << sd
            << "), r = " << r.mean_edge_length << " m\n";
  EXPECT_NEAR(k, n * p, 4 * sd);  // binomial bound
  const double r4 = 4 * mean_edge_length(s.V, s.F);
  const Normals nrm = vertex_normals(s.V, s.F);
  std::vector<char> is_outlier(s.V.rows(), 0);
  double mean_mag = 0;
  for (std::size_t j = 0; j < r.outlier_vertices.size(); ++j) {
    const int v = r.outlier_vertices[j];
    is_outlier[v] = 1;
    const Eigen::RowVector3d d = r.mesh.V.row(v) - s.V.row(v);
    const double m = r.outlier_offsets[j];
    EXPECT_GE(m, 0.0);
    EXPECT_LE(m, r4);
    EXPECT_NEAR((d - m * nrm.row(v)).norm(), 0.0, 1e-12);  // along the outward normal
    mean_mag += m;
  }
  mean_mag /= k;
  // U[0, 4r] has mean 2r and sd 4r/√12.
  EXPECT_NEAR(mean_mag, r4 / 2, 4 * (r4 / std::sqrt(12.0)) / std::sqrt(k));
  for (Eigen::Index v = 0; v < s.V.rows(); ++v)
    if (!is_outlier[v]) ASSERT_EQ(r.mesh.V.row(v), s.V.row(v)) << "vertex " << v;
}

TEST(Noise, HoleCountIsExact) {
  const Mesh s = test_sphere();
  ASSERT_TRUE(boundary_loops(s.F).empty());
  for (int holes : {1, 5, 12}) {
    NoiseOptions o;
    o.holes = holes;
    o.seed = 3;
    const NoiseResult r = add_noise(s, o);
    EXPECT_EQ(r.holes_made, holes);
    EXPECT_TRUE(r.message.empty()) << r.message;
    EXPECT_EQ(boundary_loops(r.mesh.F).size(), static_cast<std::size_t>(holes));
    EXPECT_EQ(r.mesh.F.rows(), s.F.rows() - r.faces_removed);
    int comps = 0;
    connected_components(r.mesh.F, r.mesh.V.rows(), &comps);
    EXPECT_EQ(comps, 1);
    // Each patch is the faces touching the geodesic disc of radius ρ = 0.04·R = 2 cm: its area
    // lies between π ρ² and π (ρ + 1.5 r)², r the mean edge length.
    const double removed_area = face_areas(s.V, s.F).sum() - face_areas(r.mesh.V, r.mesh.F).sum();
    const double rho = 0.04 * 0.5, edge = r.mean_edge_length;
    EXPECT_GT(removed_area, holes * M_PI * rho * rho);
    EXPECT_LT(removed_area, holes * M_PI * std::pow(rho + 1.5 * edge, 2));
  }
}

TEST(Noise, HolesAddToExistingBoundariesExactly) {
  // A mesh that already has a boundary (an open grid): holes stay clear of it and of each other.
  const Mesh g = grid(1.0, 1.0, 60, 60);
  NoiseOptions o;
  o.holes = 4;
  o.hole_radius = 0.05;
  o.seed = 5;
  const NoiseResult r = add_noise(g, o);
  EXPECT_EQ(r.holes_made, 4);
  EXPECT_EQ(boundary_loops(r.mesh.F).size(), 5u);
  // Too many holes for the surface: reported, not thrown, and the count is still exact.
  o.holes = 40;
  o.hole_radius = 0.1;
  const NoiseResult full = add_noise(g, o);
  EXPECT_LT(full.holes_made, 40);
  EXPECT_GT(full.holes_made, 0);
  EXPECT_FALSE(full.message.empty());
  EXPECT_EQ(boundary_loops(full.mesh.F).size(), static_cast<std::size_t>(full.holes_made + 1));
}

TEST(Noise, CombinedAndDeterministicPerSeed) {
  const Mesh s = test_sphere();
  NoiseOptions o = parse_noise_spec("gaussian=0.01,outliers=0.02,holes=5");
  o.seed = 42;
  const NoiseResult a = add_noise(s, o), b = add_noise(s, o);
  EXPECT_EQ(a.mesh.V, b.mesh.V);
  EXPECT_EQ(a.mesh.F, b.mesh.F);
  EXPECT_EQ(a.outlier_vertices, b.outlier_vertices);
  EXPECT_EQ(a.holes_made, 5);
  EXPECT_EQ(boundary_loops(a.mesh.F).size(), 5u);
  EXPECT_NEAR(a.measured_sigma / a.gaussian_sigma, 1.0, 0.1);
  o.seed = 43;
  const NoiseResult c = add_noise(s, o);
  EXPECT_FALSE(c.mesh.V.rows() == a.mesh.V.rows() && c.mesh.V == a.mesh.V);
  std::cout << a.summary() << "\n";
}

TEST(Noise, NormalsAreKeptConsistent) {
  Mesh s = test_sphere();
  s.N = vertex_normals(s.V, s.F);
  NoiseOptions o;
  o.holes = 2;
  o.gaussian = 0.001;
  const NoiseResult r = add_noise(s, o);
  ASSERT_TRUE(r.mesh.has_normals());
  EXPECT_NEAR(r.mesh.N.rowwise().norm().minCoeff(), 1.0, 1e-9);
}

TEST(NoiseSpec, ParsesAndRoundTrips) {
  const NoiseOptions o = parse_noise_spec(" gaussian=0.01, outliers=0.02 ,holes=5");
  EXPECT_DOUBLE_EQ(o.gaussian, 0.01);
  EXPECT_DOUBLE_EQ(o.outliers, 0.02);
  EXPECT_EQ(o.holes, 5);
  EXPECT_DOUBLE_EQ(o.hole_radius, NoiseOptions{}.hole_radius);
  EXPECT_EQ(noise_spec(o), "gaussian=0.01,outliers=0.02,holes=5");
  const NoiseOptions p = parse_noise_spec("holes=3,hole_radius=0.1,gaussian=1e-3");
  const NoiseOptions q = parse_noise_spec(noise_spec(p));
  EXPECT_EQ(q.holes, 3);
  EXPECT_DOUBLE_EQ(q.hole_radius, 0.1);
  EXPECT_DOUBLE_EQ(q.gaussian, 1e-3);
  EXPECT_FALSE(parse_noise_spec("").any());
  EXPECT_FALSE(parse_noise_spec("none").any());
  EXPECT_EQ(noise_spec(NoiseOptions{}), "none");
}

TEST(NoiseSpec, RejectsBadSpecsWithAClearMessage) {
  auto message = [](const std::string& spec) -> std::string {
    try {
      parse_noise_spec(spec);
    } catch (const InvalidInput& e) {
      return e.what();
    }
    return "(no error)";
  };
  EXPECT_NE(message("gauss=0.01").find("unknown key 'gauss'"), std::string::npos);
  EXPECT_NE(message("gaussian=abc").find("not a finite number"), std::string::npos);
  EXPECT_NE(message("gaussian=0.01x").find("not a finite number"), std::string::npos);
  EXPECT_NE(message("gaussian=nan").find("not a finite number"), std::string::npos);
  EXPECT_NE(message("gaussian=").find("not a finite number"), std::string::npos);
  EXPECT_NE(message("gaussian=-0.1").find("must not be negative"), std::string::npos);
  EXPECT_NE(message("holes=2.5").find("whole number"), std::string::npos);
  EXPECT_NE(message("outliers=1.5").find("<= 1"), std::string::npos);
  EXPECT_NE(message("holes=1,holes=2").find("given twice"), std::string::npos);
  EXPECT_NE(message("gaussian").find("not key=value"), std::string::npos);
  EXPECT_NE(message("gaussian=0.1,").find("stray comma"), std::string::npos);
  EXPECT_NE(message("gaussian=0.1,,holes=1").find("stray comma"), std::string::npos);
  EXPECT_NE(message("hole_radius=0").find("hole_radius must be > 0"), std::string::npos);
  EXPECT_NE(message("gauss=0.01").find("noise spec 'gauss=0.01'"), std::string::npos);
}

TEST(Noise, RejectsBadOptions) {
  const Mesh s = icosphere(0.3, 2);
  NoiseOptions o;
  o.gaussian = -1;
  EXPECT_THROW(add_noise(s, o), InvalidInput);
  o = {};
  o.outliers = 2;
  EXPECT_THROW(add_noise(s, o), InvalidInput);
  EXPECT_THROW(add_noise(Mesh{}, {}), InvalidInput);
}

}  // namespace
}  // namespace bodyshape
