#include "bodyshape/fit/shape_fit.h"

#include <gtest/gtest.h>

#include <random>

#include "bodyshape/core/error.h"
#include "bodyshape/mesh/primitives.h"
#include "bodyshape/mesh/topology.h"
#include "bodyshape/synth/makehuman.h"
#include "fit_fixtures.h"
#include "test_util.h"

namespace bodyshape {
namespace {

constexpr int K = kShapeParamsPerVertex;

// Random parameters: translations up to `t_max`, axes of norm 0.5..2 (so r/‖r‖ is exercised),
// angles up to ±1 rad.
Eigen::VectorXd random_parameters(Eigen::Index n, double t_max, unsigned seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-1, 1), len(0.5, 2);
  Eigen::VectorXd x(K * n);
  for (Eigen::Index j = 0; j < n; ++j) {
    for (int i = 0; i < 3; ++i) x[K * j + i] = t_max * u(rng);
    Eigen::Vector3d r(u(rng), u(rng), u(rng));
    r = r.normalized() * len(rng);
    x.segment<3>(K * j + 3) = r;
    x[K * j + 6] = u(rng);
  }
  return x;
}

double fd_max_error(const Vertices& V, const ShapeNeighbourhoods& D, const ShapeCorrespondences& c,
                    const ShapeWeights& w, const Eigen::VectorXd& x, double* grad_scale) {
  Eigen::VectorXd g;
  shape_energy(V, D, c, w, x, &g);
  const double h = 1e-6;
  double err = 0;
  Eigen::VectorXd xp = x;
  for (Eigen::Index i = 0; i < x.size(); ++i) {
    xp[i] = x[i] + h;
    const double ep = shape_energy(V, D, c, w, xp).total();
    xp[i] = x[i] - h;
    const double em = shape_energy(V, D, c, w, xp).total();
    xp[i] = x[i];
    err = std::max(err, std::abs((ep - em) / (2 * h) - g[i]));
  }
  *grad_scale = g.cwiseAbs().maxCoeff();
  return err;
}

double distance_to_sphere_mean(const Vertices& V, double radius) {
  return (V.rowwise().norm().array() - radius).abs().mean();
}

TEST(ShapeFit, GradientMatchesFiniteDifferencesForEveryTerm) {
  const Mesh t = icosphere(1.0, 1);  // 42 vertices
  Mesh s = icosphere(1.0, 2);
  const ScanIndex scan(s);
  const Eigen::VectorXd x = random_parameters(t.V.rows(), 0.08, 7);
  const Vertices deformed = deformed_vertices(t.V, x);
  const ShapeCorrespondences c = shape_correspondences(deformed, t.F, scan, M_PI / 2);
  const ShapeNeighbourhoods D = shape_neighbourhoods(t.V, 2 * mean_edge_length(t.V, t.F));
  ASSERT_GT(D.index.size(), 0u);
  // The clothing term must be active at some vertices and inactive at others; no vertex may
  // sit on its kink (non-differentiable), which a finite difference would straddle.
  int outside = 0, active = 0;
  for (Eigen::Index j = 0; j < t.V.rows(); ++j) {
    if (!c.active[size_t(j)]) continue;
    ++active;
    const double sj = c.normal.row(j).dot(deformed.row(j) - c.target.row(j));
    ASSERT_GT(std::abs(sj), 1e-5);
    outside += sj > 0;
  }
  ASSERT_GT(outside, 3);
  ASSERT_LT(outside, active - 3);
  struct Case {
    const char* name;
    ShapeWeights w;
  };
  std::vector<Case> cases = {
      {"data", {1, 0, 0}}, {"clothing", {0, 1, 0}}, {"smoothness", {0, 0, 1}}, {"all", {1, 1, 5}}};
  for (const Case& cs : cases) {
    double scale = 0;
    const double err = fd_max_error(t.V, D, c, cs.w, x, &scale);
    EXPECT_GT(scale, 1e-3) << cs.name;
    EXPECT_LT(err, 1e-6 * std::max(1.0, scale)) << cs.name;
  }
  // The axis part of the smoothness term alone: all t and α equal, only axes differ.
  Eigen::VectorXd xr = x;
  for (Eigen::Index j = 0; j < t.V.rows(); ++j) {
    xr.segment<3>(K * j).setConstant(0.01);
    xr[K * j + 6] = 0.3;
  }
  double scale = 0;
  const ShapeWeights smooth{0, 0, 1};
  EXPECT_LT(fd_max_error(t.V, D, c, smooth, xr, &scale), 1e-6 * std::max(1.0, scale));
  EXPECT_GT(scale, 1e-2);
  // The energy does not depend on ‖r‖ (only on r/‖r‖).
  Eigen::VectorXd xs = x;
  for (Eigen::Index j = 0; j < t.V.rows(); ++j) xs.segment<3>(K * j + 3) *= 1.0 + 0.1 * double(j);
  EXPECT_NEAR(shape_energy(t.V, D, c, {1, 1, 5}, xs).total(),
              shape_energy(t.V, D, c, {1, 1, 5}, x).total(), 1e-10);
  // r = 0 (where r/‖r‖ is singular) gives a finite energy and gradient.
  Eigen::VectorXd x0 = x;
  x0.segment<3>(3).setZero();
  Eigen::VectorXd g0;
  EXPECT_TRUE(std::isfinite(shape_energy(t.V, D, c, {1, 1, 5}, x0, &g0).total()));
  EXPECT_TRUE(g0.allFinite());
}

TEST(ShapeFit, DeformationIsARotatedTranslationAboutTheVertex) {
  // A_j v_j = v_j + R(r_j, α_j) t_j: with t along the axis, rotation leaves it unchanged; with t
  // perpendicular, a quarter turn maps it to a × t.
  Vertices V(1, 3);
  V << 0.3, -0.2, 1.0;
  Eigen::VectorXd x(K);
  x << 0, 0, 0.1, 0, 0, 2.0, M_PI / 2;  // t along z, axis z
  EXPECT_LT((deformed_vertices(V, x).row(0) - (V.row(0) + Eigen::RowVector3d(0, 0, 0.1))).norm(),
            1e-12);
  x << 0.1, 0, 0, 0, 0, 2.0, M_PI / 2;  // t along x, axis z: R t = 0.1 y
  EXPECT_LT((deformed_vertices(V, x).row(0) - (V.row(0) + Eigen::RowVector3d(0, 0.1, 0))).norm(),
            1e-12);
}

TEST(ShapeFit, NeighbourhoodsAreTheVerticesWithinD) {
  const Mesh m = icosphere(1.0, 2);
  const double d = 2 * mean_edge_length(m.V, m.F);
  const ShapeNeighbourhoods D = shape_neighbourhoods(m.V, d);
  for (Eigen::Index j = 0; j < m.V.rows(); ++j) {
    std::vector<int> brute;
    for (Eigen::Index k = 0; k < m.V.rows(); ++k) {
      if (k != j && (m.V.row(j) - m.V.row(k)).squaredNorm() < d * d) brute.push_back(int(k));
    }
    const std::vector<int> got(D.index.begin() + D.offset[size_t(j)],
                               D.index.begin() + D.offset[size_t(j) + 1]);
    ASSERT_EQ(got, brute) << "vertex " << j;
    for (int q = D.offset[size_t(j)]; q < D.offset[size_t(j) + 1]; ++q) {
      const double dist2 = (m.V.row(j) - m.V.row(D.index[size_t(q)])).squaredNorm();
      EXPECT_NEAR(D.weight[size_t(q)], 1 - dist2 / (d * d), 1e-12);
    }
  }
}

struct SphereCase {
  Mesh templ = icosphere(0.5, 3);  // 642 vertices, edge ≈ 3.4 cm
  Mesh scan_mesh = icosphere(0.55, 5);
  ScanIndex scan{scan_mesh};
};

TEST(ShapeFit, SphereTemplateFitsALargerConcentricSphere) {
  const SphereCase sc;
  const double R0 = 0.5, R1 = 0.55;
  // Analytic equilibrium: by symmetry t_j = δ n_j (α = 0) and the template stays inside, so
  // E(δ) = ω_d N (R0 + δ − R1)² + ω_s δ² S with S = Σ_j Σ_{k∈D_j} w_jk ‖n_j − n_k‖², minimised
  // by δ* = (R1 − R0) ω_d N / (ω_d N + ω_s S): the paper's smoothness of translations resists
  // the change of curvature, so the fit ends slightly inside unless ω_smooth → 0.
  const ShapeNeighbourhoods D =
      shape_neighbourhoods(sc.templ.V, 2 * mean_edge_length(sc.templ.V, sc.templ.F));
  double S = 0;
  for (Eigen::Index j = 0; j < sc.templ.V.rows(); ++j) {
    for (int q = D.offset[size_t(j)]; q < D.offset[size_t(j) + 1]; ++q) {
      S += D.weight[size_t(q)] *
           (sc.templ.V.row(j) - sc.templ.V.row(D.index[size_t(q)])).squaredNorm() / (R0 * R0);
    }
  }
  const double N = double(sc.templ.V.rows());
  ShapeFitOptions o;
  o.local_neighbourhoods = false;  // the paper's global d, as in S above
  const ShapeFitResult r = fit_shape(sc.templ.V, sc.templ.F, sc.scan, o);
  SCOPED_TRACE(r.summary());
  const double delta = (R1 - R0) * N / (N + r.final_smooth_weight * S);
  const Eigen::ArrayXd radius = r.V.rowwise().norm().array();
  // Within 0.2 mm of the analytic radius (the scan's vertices, 1 cm apart, are the targets,
  // not its surface; the ICP steps per stage are capped).
  EXPECT_NEAR(radius.mean(), R0 + delta, 2e-4);
  EXPECT_LT(radius.maxCoeff() - radius.minCoeff(), 1e-3);
  EXPECT_LT(std::abs(radius.mean() - R1), 0.05 * (R1 - R0));
  EXPECT_LT(r.final_energy, r.initial_energy);
  // Each stage lowers its energy.
  for (const ShapeFitStage& st : r.stages) EXPECT_LE(st.end_energy, st.start_energy);
}

// One ICP step's solve over the translations alone (the default) against the paper's solve over
// translations and rotations, the reference, on the same fixed pairs from the start: the same
// energy and the same body. The rotations barely move in the reference (their smoothness weighs
// radians against metres), which is why the translations alone lose nothing.
void expect_translations_match_full_solve(const Vertices& V, const Faces& F, const ScanIndex& scan,
                                          int iterations, double energy_tolerance,
                                          double vertex_gap) {
  // energy_tolerance: relative; vertex_gap: mean distance between the two bodies, metres.
  const ShapeNeighbourhoods D = shape_neighbourhoods_local(V, F, 2);
  const ShapeCorrespondences c = shape_correspondences(V, F, scan, 1.5707963267948966);
  const ShapeWeights w{1, 1, 0.5};
  const Eigen::VectorXd x0 = initial_shape_parameters(V.rows());
  Eigen::VectorXd full = x0, fast = x0;
  minimise_shape_energy(V, D, c, w, full, true, iterations, 1e-12);
  minimise_shape_energy(V, D, c, w, fast, false, iterations, 1e-12);
  const double e_full = shape_energy(V, D, c, w, full).total();
  const double e_fast = shape_energy(V, D, c, w, fast).total();
  EXPECT_LT(e_fast, shape_energy(V, D, c, w, x0).total() * 0.5);
  EXPECT_LT(e_fast, e_full * (1 + energy_tolerance)) << e_full;
  const Vertices Vfull = deformed_vertices(V, full), Vfast = deformed_vertices(V, fast);
  EXPECT_LT((Vfast - Vfull).rowwise().norm().mean(), vertex_gap);
  // The fast solve kept every rotation at its start.
  for (Eigen::Index j = 0; j < V.rows(); ++j)
    ASSERT_EQ(fast.segment<4>(K * j + 3), x0.segment<4>(K * j + 3)) << "vertex " << j;
}

TEST(ShapeFit, TranslationsAloneReachTheEnergyOfTheFullSolveOnAnEllipsoid) {
  const Mesh templ = icosphere(0.5, 3);
  Mesh scan_mesh = icosphere(0.5, 5);
  scan_mesh.V = scan_mesh.V * Eigen::Vector3d(1.12, 1.0, 0.9).asDiagonal();
  scan_mesh.N = vertex_normals(scan_mesh.V, scan_mesh.F);
  expect_translations_match_full_solve(templ.V, templ.F, ScanIndex(scan_mesh), 3000, 1e-4, 5e-4);
}

TEST(ShapeFit, TranslationsAloneReachTheEnergyOfTheFullSolveOnABody) {
  const RiggedTemplate& t = testing::makehuman_base_template();
  // The scan: the template pregnant and 6 mm fuller along its normals.
  Vertices all = Vertices::Zero(kMakeHumanVertexCount, 3);
  all.topRows(t.V.rows()) = t.V;
  read_target(testing::makehuman_dir() / "targets/stomach/stomach-pregnant-incr.target")
      .accumulate(1.0, all);
  Mesh scan_mesh;
  scan_mesh.V = all.topRows(t.V.rows());
  scan_mesh.V += 0.006 * vertex_normals(scan_mesh.V, t.F);
  scan_mesh.F = t.F;
  // Short solves (full resolution), as in the fit: 100 iterations each.
  expect_translations_match_full_solve(t.V, t.F, ScanIndex(scan_mesh), 100, 5e-3, 1e-4);
}

TEST(ShapeFit, ScheduleStopsAsSpecified) {
  const SphereCase sc;
  // The default schedule: ω_smooth = 5, 2.5, ... halving; stop at the relative change < 0.001
  // between stages or when ω_smooth would drop below 0.1.
  {
    std::vector<std::pair<int, double>> progress;
    ShapeFitOptions o;
    o.progress = [&](int stage, double e) { progress.emplace_back(stage, e); };
    const ShapeFitResult r = fit_shape(sc.templ.V, sc.templ.F, sc.scan, o);
    ASSERT_GE(r.stages.size(), 1u);
    ASSERT_EQ(progress.size(), r.stages.size());
    for (size_t s = 0; s < r.stages.size(); ++s) {
      EXPECT_DOUBLE_EQ(r.stages[s].smooth_weight, 5 * std::pow(0.5, double(s)));
      EXPECT_GE(r.stages[s].smooth_weight, 0.1);
      EXPECT_EQ(progress[s].first, int(s));
      EXPECT_DOUBLE_EQ(progress[s].second, r.stages[s].end_energy);
    }
    for (size_t s = 1; s + 1 < r.stages.size(); ++s) {
      const double before = r.stages[s - 1].end_energy, after = r.stages[s].end_energy;
      EXPECT_GE(std::abs(before - after) / before, 1e-3) << "should have stopped at stage " << s;
    }
    const size_t last = r.stages.size() - 1;
    const bool rel =
        last > 0 && std::abs(r.stages[last - 1].end_energy - r.stages[last].end_energy) /
                            r.stages[last - 1].end_energy <
                        1e-3;
    const bool omega = r.stages[last].smooth_weight * 0.5 < 0.1;
    EXPECT_TRUE(rel || omega) << r.summary();
    EXPECT_DOUBLE_EQ(r.final_smooth_weight, r.stages[last].smooth_weight);
  }
  // Only the ω rule: 5 · 0.5^k ≥ 0.1 for k = 0..5, so six stages.
  {
    ShapeFitOptions o;
    o.relative_tolerance = 0;
    const ShapeFitResult r = fit_shape(sc.templ.V, sc.templ.F, sc.scan, o);
    EXPECT_EQ(r.stages.size(), 6u) << r.summary();
    EXPECT_DOUBLE_EQ(r.final_smooth_weight, 5.0 / 32);
    EXPECT_EQ(r.stop_reason, "omega_smooth below minimum");
  }
  // A larger minimum: 5 and 2.5 ≥ 2, 1.25 < 2: two stages.
  {
    ShapeFitOptions o;
    o.relative_tolerance = 0;
    o.smooth_weight_min = 2;
    EXPECT_EQ(fit_shape(sc.templ.V, sc.templ.F, sc.scan, o).stages.size(), 2u);
  }
  // Only the relative rule: a tolerance no change can reach from above stops after the first
  // comparison (stage 2).
  {
    ShapeFitOptions o;
    o.relative_tolerance = 10;
    const ShapeFitResult r = fit_shape(sc.templ.V, sc.templ.F, sc.scan, o);
    EXPECT_EQ(r.stages.size(), 2u) << r.summary();
    EXPECT_EQ(r.stop_reason, "relative energy change below tolerance");
  }
}

double mean_nn_distance(const Vertices& V, const ScanIndex& scan) {
  double sum = 0;
  for (Eigen::Index j = 0; j < V.rows(); ++j) {
    double d2 = 0;
    scan.nearest(V.row(j).transpose(), &d2);
    sum += std::sqrt(d2);
  }
  return sum / double(V.rows());
}

Vertices rigid(const Vertices& V, const Eigen::Matrix3d& R, const Eigen::Vector3d& t) {
  return ((V * R.transpose()).rowwise() + t.transpose()).eval();
}

TEST(ShapeFit, RigidMotionOfTemplateAndScanTogetherChangesNothing) {
  // An ellipsoid template inside an offset larger ellipsoid scan.
  Mesh templ = icosphere(1.0, 3);
  templ.V = (templ.V.array().rowwise() * Eigen::Array3d(0.3, 0.5, 0.2).transpose()).matrix();
  Mesh scan = icosphere(1.0, 5);
  scan.V = (scan.V.array().rowwise() * Eigen::Array3d(0.33, 0.52, 0.24).transpose()).matrix();
  scan.V.rowwise() += Eigen::RowVector3d(0.01, -0.02, 0.005);
  const ScanIndex scan0(scan);
  ShapeFitOptions o;  // capped for speed: the comparison, not the optimum, is under test
  o.max_icp_iterations_per_stage = 3;
  o.max_solver_iterations = 50;
  const ShapeFitResult a = fit_shape(templ.V, templ.F, scan0, o);
  EXPECT_LT(a.mean_distance, 0.2 * mean_nn_distance(templ.V, scan0)) << a.summary();
  // A rotation about (1,1,1) – the paper's initial axis, so the parametrisation moves along
  // exactly – plus a translation: the same fit, moved.
  const Eigen::Matrix3d R1 = Eigen::AngleAxisd(1.1, Eigen::Vector3d::Ones().normalized()).matrix();
  const Eigen::Vector3d tr(0.7, -1.3, 2.1);
  Mesh scan1 = scan;
  scan1.V = rigid(scan.V, R1, tr);
  const ShapeFitResult b = fit_shape(rigid(templ.V, R1, tr), templ.F, ScanIndex(scan1), o);
  // The optimiser stops on tolerances and iteration caps, so rounding differences of the moved
  // input change its path a little: the same fit up to a fraction of the residual.
  EXPECT_NEAR(b.mean_distance, a.mean_distance, 0.1 * a.mean_distance);
  EXPECT_LT((b.V - rigid(a.V, R1, tr)).rowwise().norm().mean(), 0.5 * a.mean_distance);
  // Any rotation: the initial axis (1,1,1)/√3 does not rotate with the data, so the path of the
  // optimiser differs also through α ≠ 0 (which the data barely need).
  const Eigen::Matrix3d R2 =
      Eigen::AngleAxisd(0.8, Eigen::Vector3d(1, -2, 0.5).normalized()).matrix();
  Mesh scan2 = scan;
  scan2.V = rigid(scan.V, R2, tr);
  const ShapeFitResult c = fit_shape(rigid(templ.V, R2, tr), templ.F, ScanIndex(scan2), o);
  EXPECT_NEAR(c.mean_distance, a.mean_distance, 0.1 * a.mean_distance);
  EXPECT_LT((c.V - rigid(a.V, R2, tr)).rowwise().norm().mean(), 0.5 * a.mean_distance);
}

double fraction_outside_box(const Vertices& V, double half, double tol) {
  int out = 0;
  for (Eigen::Index j = 0; j < V.rows(); ++j) out += V.row(j).cwiseAbs().maxCoeff() > half + tol;
  return double(out) / double(V.rows());
}

TEST(ShapeFit, ClothingTermPullsTheTemplateIntoTheScan) {
  // A sphere of radius 0.58 bulges through the faces of the box [−0.5, 0.5]³ (and lies inside
  // near its corners): the clothing term ρ penalises the parts outside the scan.
  const Mesh templ = icosphere(0.58, 3);
  const Mesh box_scan = box(Eigen::Vector3d::Constant(-0.5), Eigen::Vector3d::Constant(0.5), 40);
  const ScanIndex scan(box_scan);
  const double before = fraction_outside_box(templ.V, 0.5, 1e-3);
  ASSERT_GT(before, 0.3);
  ShapeFitOptions with;
  ShapeFitOptions without;
  without.clothing_weight = 0;
  const ShapeFitResult rw = fit_shape(templ.V, templ.F, scan, with);
  const ShapeFitResult rn = fit_shape(templ.V, templ.F, scan, without);
  const double after_with = fraction_outside_box(rw.V, 0.5, 1e-3);
  const double after_without = fraction_outside_box(rn.V, 0.5, 1e-3);
  EXPECT_LT(after_with, 0.5 * before) << rw.summary();
  EXPECT_LT(after_with, after_without) << rw.summary() << " / " << rn.summary();
  // How far outside, on average, over the vertices outside.
  auto mean_excess = [](const Vertices& V) {
    return (V.rowwise().lpNorm<Eigen::Infinity>().array() - 0.5).max(0.0).mean();
  };
  EXPECT_LT(mean_excess(rw.V), mean_excess(rn.V));
}

// Mean distance of V's vertices from the origin.
double mean_radius(const Vertices& V) {
  return V.rowwise().norm().mean();
}

// A noisy scan of a sphere of radius 0.55 (Gaussian noise along the radius, σ = 3 mm) and a
// coarser template sphere of the same radius. The scan is the surface itself, so the data term
// alone (the fit's minimal clothing) lands on it on average; the clothing term ρ, one-sided and
// linear, outweighs the quadratic data term within the noise and holds the template inside the
// noisy points: below the surface by a sizeable part of σ.
TEST(ShapeFit, WithoutTheClothingTermANoisySphereKeepsItsRadius) {
  const double R = 0.55, sigma = 0.003;
  Mesh scan_mesh = icosphere(R, 5);
  std::mt19937_64 rng(77);
  std::normal_distribution<double> noise(0, sigma);
  for (Eigen::Index i = 0; i < scan_mesh.V.rows(); ++i) scan_mesh.V.row(i) *= (R + noise(rng)) / R;
  const ScanIndex scan(scan_mesh);
  const Mesh templ = icosphere(R, 3);
  ShapeFitOptions minimal;
  minimal.clothing_weight = 0;
  const ShapeFitResult rn = fit_shape(templ.V, templ.F, scan, minimal);
  const ShapeFitResult rw = fit_shape(templ.V, templ.F, scan, ShapeFitOptions{});
  std::cout << "[ measured ] mean radius " << mean_radius(rn.V) << " without, " << mean_radius(rw.V)
            << " with rho\n";
  EXPECT_NEAR(mean_radius(rn.V), R, sigma / 4) << rn.summary();
  EXPECT_LT(mean_radius(rw.V), R - sigma / 2) << rw.summary();
}

TEST(ShapeFit, MakeHumanBodyFitsADifferentSubjectInTheSamePosture) {
  const RiggedTemplate& t = testing::makehuman_base_template();
  // The "scan": the same body with MakeHuman shape targets applied (a fuller, apple-shaped
  // subject), in the same posture.
  const auto dir = testing::makehuman_dir() / "targets";
  Vertices subject = t.V;
  Vertices all(kMakeHumanVertexCount, 3);
  all.setZero();
  all.topRows(t.V.rows()) = t.V;
  read_target(dir / "bodyshapes/bodyshapes-elvs-man-apple.target").accumulate(1.0, all);
  read_target(dir / "stomach/stomach-pregnant-incr.target").accumulate(1.0, all);
  subject = all.topRows(t.V.rows());
  // ... and fuller everywhere: 6 mm along the outer normals.
  subject += 0.006 * vertex_normals(subject, t.F);
  Mesh scan_mesh;
  scan_mesh.V = subject;
  scan_mesh.F = t.F;
  const ScanIndex scan(scan_mesh);
  const double before = mean_nn_distance(t.V, scan);
  const double gt_before = (t.V - subject).rowwise().norm().mean();
  ASSERT_GT(gt_before, 0.004);
  // Fewer ICP steps and iterations than the defaults keep the full-resolution test fast.
  ShapeFitOptions o;
  o.max_icp_iterations_per_stage = 2;
  o.max_solver_iterations = 40;
  const ShapeFitResult r = fit_shape(t.V, t.F, scan, o);
  const double gt_after = (r.V - subject).rowwise().norm().mean();
  SCOPED_TRACE(r.summary());
  EXPECT_LT(r.mean_distance, 0.45 * before) << before;
  EXPECT_LT(gt_after, 0.6 * gt_before) << gt_before;
  for (const ShapeFitStage& st : r.stages) EXPECT_LE(st.end_energy, st.start_energy);
}

TEST(ShapeFit, BadInputIsRejected) {
  const Mesh m = icosphere(1, 1);
  const ScanIndex scan(m);
  EXPECT_THROW(fit_shape(Vertices(0, 3), m.F, scan), InvalidInput);
  Faces bad = m.F;
  bad(0, 0) = int(m.V.rows());
  EXPECT_THROW(fit_shape(m.V, bad, scan), InvalidInput);
  ShapeFitOptions o;
  o.smooth_weight_factor = 1.5;
  EXPECT_THROW(fit_shape(m.V, m.F, scan, o), InvalidInput);
  o = {};
  o.smooth_weight_start = 0;
  EXPECT_THROW(fit_shape(m.V, m.F, scan, o), InvalidInput);
  // A solve over the translations alone from rotated vertices would minimise the wrong energy.
  const ShapeNeighbourhoods D = shape_neighbourhoods_local(m.V, m.F, 2);
  const ShapeCorrespondences c = shape_correspondences(m.V, m.F, scan, 1.5);
  Eigen::VectorXd x = initial_shape_parameters(m.V.rows());
  x[6] = 0.1;
  EXPECT_THROW(minimise_shape_energy(m.V, D, c, {}, x, false, 10, 1e-6), InvalidInput);
  EXPECT_NO_THROW(minimise_shape_energy(m.V, D, c, {}, x, true, 10, 1e-6));
  Eigen::VectorXd short_x = x.head(7);
  EXPECT_THROW(minimise_shape_energy(m.V, D, c, {}, short_x, true, 10, 1e-6), InvalidInput);
}

}  // namespace
}  // namespace bodyshape
