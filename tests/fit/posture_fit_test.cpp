#include "bodyshape/fit/posture_fit.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <numeric>
#include <random>

#include "bodyshape/core/error.h"
#include "bodyshape/mesh/topology.h"
#include "bodyshape/skeleton/posture_sampling.h"
#include "fit_fixtures.h"

namespace bodyshape {
namespace {

double max_vertex_error(const Vertices& a, const Vertices& b) {
  return (a - b).rowwise().norm().maxCoeff();
}

// The template posed by `p`, as a scan.
Mesh posed_scan(const RiggedTemplate& t, const Posture& p) {
  Mesh scan;
  scan.V = pose_template(t, p);
  scan.F = t.F;
  return scan;
}

TEST(PostureFit, RecoversAPostureFromKnownCorrespondences) {
  const RiggedTemplate& t = testing::makehuman_base_template();
  const Posture truth = testing::random_test_posture(3, 0.25);
  const Vertices target = pose_template(t, truth);
  // Every 7th vertex: enough to determine all 55 parameters, and fast for the L-BFGS variant.
  std::vector<int> all;
  for (int v = 0; v < t.V.rows(); v += 7) all.push_back(v);
  Vertices sub(static_cast<Eigen::Index>(all.size()), 3);
  for (size_t i = 0; i < all.size(); ++i) sub.row(Eigen::Index(i)) = target.row(all[i]);
  for (SolverKind solver : {SolverKind::kNormalEquationsLm, SolverKind::kLbfgs}) {
    PostureFitOptions o;
    o.solver = solver;
    o.max_iterations = solver == SolverKind::kLbfgs ? 2000 : 100;
    const auto r = fit_posture_to_points(t, all, sub, identity_posture(), o);
    EXPECT_LT(r.final_energy, r.initial_energy) << to_string(solver);
    const double err = max_vertex_error(pose_template(t, r.posture), target);
    EXPECT_LT(err, solver == SolverKind::kLbfgs ? 2e-3 : 1e-6)
        << to_string(solver) << ": " << r.summary();
  }
}

TEST(PostureFit, LandmarksThenScanFitAPosedBody) {
  const RiggedTemplate& t = testing::makehuman_base_template();
  const Mesh scan = posed_scan(t, testing::random_test_posture(11, 0.2));
  const LandmarkPositions lm = landmark_positions(scan.V, hm08_landmarks());
  // Frame 1: closed-form similarity, then E_lnd, then E_nn (paper §5.2, DESIGN §6).
  const Posture init = initial_posture_from_landmarks(t, lm);
  const auto r_lnd = fit_posture_to_landmarks(t, lm, init);
  EXPECT_LE(r_lnd.final_energy, r_lnd.initial_energy);
  const LandmarkPositions got =
      landmark_positions(pose_template(t, r_lnd.posture), hm08_landmarks());
  EXPECT_LT((got - lm).rowwise().norm().maxCoeff(), 0.01) << r_lnd.summary();
  const ScanIndex index(scan);
  const auto r_nn = fit_posture_to_scan(t, index, r_lnd.posture);
  EXPECT_LE(r_nn.final_energy, r_nn.initial_energy + 1e-12) << r_nn.summary();
  EXPECT_LT(r_nn.mean_distance, 0.003) << r_nn.summary();  // vertex spacing ~1 cm
  // Point-to-point ICP on a same-resolution surface slides slowly; it must still improve on the
  // landmark-only posture and end within a few millimetres.
  const double err_lnd = (pose_template(t, r_lnd.posture) - scan.V).rowwise().norm().mean();
  const double err_nn = (pose_template(t, r_nn.posture) - scan.V).rowwise().norm().mean();
  EXPECT_LT(err_nn, err_lnd) << r_nn.summary();
  EXPECT_LT(err_nn, 0.008) << r_nn.summary();
}

// E_lnd's rotation prior: the 14 landmarks leave the feet (one landmark 4 cm from the ankle
// joint) and the bones' twists nearly free. Without the prior, E_lnd turns them by radians to
// absorb the other landmarks' misfit, and E_nn does not recover on some postures; with it, the
// feet stay near their start and E_nn reaches the exact posture on every one.
TEST(PostureFit, RotationPriorHoldsTheBonesTheLandmarksLeaveFree) {
  const RiggedTemplate& t = testing::makehuman_base_template();
  // The template posed by its own rig, hip bones included: the hip-bone prior is off here.
  PostureFitOptions held_bones, free_bones;
  held_bones.hip_bone_prior = free_bones.hip_bone_prior = 0;
  free_bones.rotation_prior = 0;
  double foot_free = 0, foot_held = 0, worst_held = 0;
  for (unsigned seed : {3u, 5u, 11u, 13u}) {
    const Mesh scan = posed_scan(t, testing::random_test_posture(seed, 0.2));
    const LandmarkPositions lm = landmark_positions(scan.V, hm08_landmarks());
    const Posture init = initial_posture_from_landmarks(t, lm);
    const Posture held = fit_posture_to_landmarks(t, lm, init, held_bones).posture;
    const Posture free = fit_posture_to_landmarks(t, lm, init, free_bones).posture;
    for (int b : {bone::kFootL, bone::kFootR}) {
      foot_held = std::max(foot_held, (held.rotation[size_t(b)] - init.rotation[size_t(b)]).norm());
      foot_free = std::max(foot_free, (free.rotation[size_t(b)] - init.rotation[size_t(b)]).norm());
    }
    const ScanIndex index(scan);
    const Posture nn = fit_posture_to_scan(t, index, held, held_bones).posture;
    worst_held = std::max(worst_held, (pose_template(t, nn) - scan.V).rowwise().norm().mean());
  }
  EXPECT_LT(foot_held, 0.5);
  EXPECT_GT(foot_free, 2 * foot_held);
  EXPECT_LT(worst_held, 0.003);
  const LandmarkPositions lm = landmark_positions(t.V, hm08_landmarks());
  for (double bad : {-1e-3, 2.0, std::nan("")}) {
    PostureFitOptions o;
    o.rotation_prior = bad;
    EXPECT_THROW(fit_posture_to_landmarks(t, lm, Posture{}, o), InvalidInput) << bad;
  }
}

// Clothes lie outside the body: a scan whose lower body is covered by a garment 3 cm thick
// pulls the symmetric E_nn (paper eq. 2) into the garment through the root scale; with the
// pairs inside the scan down-weighted (clothing_distance) the fit stays with the uncovered
// body. On the bare scan both weightings reach the exact posture.
TEST(PostureFit, ClothingDistanceKeepsALooseGarmentFromInflatingTheScale) {
  const RiggedTemplate& t = testing::makehuman_base_template();
  const Posture truth = testing::random_test_posture(5, 0.15);
  const Mesh bare = posed_scan(t, truth);
  Mesh dressed = bare;
  const Normals N = vertex_normals(bare.V, bare.F);
  const double waist =
      bare.V.col(1).minCoeff() + 0.55 * (bare.V.col(1).maxCoeff() - bare.V.col(1).minCoeff());
  for (Eigen::Index v = 0; v < dressed.V.rows(); ++v)
    if (bare.V(v, 1) < waist) dressed.V.row(v) += 0.03 * N.row(v);
  const LandmarkPositions lm = landmark_positions(bare.V, hm08_landmarks());
  PostureFitOptions symmetric, clothing;  // posed by the template's rig: no hip-bone prior
  symmetric.hip_bone_prior = clothing.hip_bone_prior = 0;
  const Posture init =
      fit_posture_to_landmarks(t, lm, initial_posture_from_landmarks(t, lm), symmetric).posture;
  clothing.clothing_distance = 0.02;
  const ScanIndex bare_index(bare), dressed_index(dressed);
  for (const PostureFitOptions& o : {symmetric, clothing}) {
    const auto r = fit_posture_to_scan(t, bare_index, init, o);
    EXPECT_LT(std::abs(r.posture.scale / truth.scale - 1), 0.003) << r.summary();
  }
  const double s_sym =
      fit_posture_to_scan(t, dressed_index, init, symmetric).posture.scale / truth.scale - 1;
  const double s_clo =
      fit_posture_to_scan(t, dressed_index, init, clothing).posture.scale / truth.scale - 1;
  EXPECT_GT(s_sym, 0.01);  // the symmetric fit grows into the garment
  EXPECT_LT(std::abs(s_clo), 0.5 * s_sym);
  clothing.clothing_distance = -0.01;
  EXPECT_THROW(fit_posture_to_scan(t, dressed_index, init, clothing), InvalidInput);
}

// E_nn's landmark pairs: on an exact scan with its own landmarks they agree with the nearest
// neighbours, so the fit ends at least as close to the truth as without them; landmarks moved
// off the scan draw the fitted landmark vertices towards them, the more the larger the weight.
TEST(PostureFit, LandmarkPairsWeighInTheScanFitByTheirWeight) {
  const RiggedTemplate& t = testing::makehuman_base_template();
  const Posture truth = testing::random_test_posture(7, 0.2);
  const Mesh scan = posed_scan(t, truth);
  const ScanIndex index(scan);
  const LandmarkPositions lm = landmark_positions(scan.V, hm08_landmarks());
  PostureFitOptions without, with;  // posed by the template's rig: no hip-bone prior
  without.hip_bone_prior = with.hip_bone_prior = 0;
  const Posture init =
      fit_posture_to_landmarks(t, lm, initial_posture_from_landmarks(t, lm), without).posture;
  with.landmark_weight = 0.1;
  const auto error = [&](const PostureFitResult& r) {
    return (pose_template(t, r.posture) - scan.V).rowwise().norm().mean();
  };
  const auto r0 = fit_posture_to_scan(t, index, init, without, &lm);
  const auto r1 = fit_posture_to_scan(t, index, init, with, &lm);
  EXPECT_EQ(r0.pairs, r1.pairs);  // the landmark pairs are not counted as scan pairs
  EXPECT_LE(error(r1), error(r0) + 1e-4) << r0.summary() << " / " << r1.summary();
  EXPECT_LT(error(r1), 0.008) << r1.summary();

  LandmarkPositions moved = lm;
  moved.col(0).array() += 0.03;
  double previous = 1e9;
  for (double w : {0.0, 0.1, 10.0}) {
    PostureFitOptions o = without;
    o.landmark_weight = w;
    const auto r = fit_posture_to_scan(t, index, init, o, &moved);
    const double d = (landmark_positions(pose_template(t, r.posture), hm08_landmarks()) - moved)
                         .rowwise()
                         .norm()
                         .mean();
    EXPECT_LT(d, previous - 1e-3) << "weight " << w << ": " << r.summary();
    previous = d;
  }
  with.landmark_weight = 11;
  EXPECT_THROW(fit_posture_to_scan(t, index, init, with, &lm), InvalidInput);
  with.landmark_weight = 0.1;
  moved(2, 1) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(fit_posture_to_scan(t, index, init, with, &moved), InvalidInput);
}

// The hip-bone prior: a person whose legs are 8 % longer than the template's, standing in the
// standard posture. The hip bones, inside the rigid pelvis, can move the thigh joints; without the
// prior the fit turns them to stand in for the proportions, with it they stay near rest. Either
// way the body fits its scan.
TEST(PostureFit, HipBonePriorKeepsThePelvisFromStandingInForProportions) {
  const RiggedTemplate& t = testing::makehuman_base_template();
  Mesh scan{t.V, t.F};
  const double crotch = t.skeleton.joints(joint::kThighL, 1);
  for (Eigen::Index v = 0; v < scan.V.rows(); ++v)
    if (scan.V(v, 1) < crotch) scan.V(v, 1) = crotch + 1.08 * (scan.V(v, 1) - crotch);
  const LandmarkPositions lm = landmark_positions(scan.V, hm08_landmarks());
  const ScanIndex index(scan);
  const auto hip_angle = [](const Posture& p) {
    return std::max(p.rotation[size_t(bone::kHipL)].norm(), p.rotation[size_t(bone::kHipR)].norm());
  };
  PostureFitOptions free_hips, held_hips;
  free_hips.hip_bone_prior = 0;
  double angle[2], distance[2];
  int k = 0;
  for (const PostureFitOptions& o : {free_hips, held_hips}) {
    const Posture init =
        fit_posture_to_landmarks(t, lm, initial_posture_from_landmarks(t, lm), o).posture;
    const PostureFitResult r = fit_posture_to_scan(t, index, init, o);
    angle[k] = hip_angle(r.posture);
    distance[k] = r.mean_distance;
    ++k;
  }
  EXPECT_GT(angle[0], 0.15);
  EXPECT_LT(angle[1], 0.3 * angle[0]);
  EXPECT_LT(distance[0], 0.01);
  EXPECT_LT(distance[1], 0.01);
  held_hips.hip_bone_prior = -0.01;
  EXPECT_THROW(fit_posture_to_scan(t, index, Posture{}, held_hips), InvalidInput);
  EXPECT_THROW(fit_posture_to_landmarks(t, lm, Posture{}, held_hips), InvalidInput);
}

// The joint-limit term: zero within the limits (widened by the fit's margin), so a posture
// inside them is fitted exactly as without it; beyond them it pulls the bone back, here a knee
// bent 60° the wrong way past the widened limit.
TEST(PostureFit, JointLimitsActOnlyBeyondTheLimits) {
  const RiggedTemplate& t = testing::makehuman_base_template();
  std::mt19937_64 rng(5);
  PostureSamplingOptions mild;
  mild.range_fraction = 0.3;
  const Posture inside = sample_posture(t.skeleton, rng, mild);
  ASSERT_TRUE(within_limits(t.skeleton, inside, default_joint_limits()));
  const auto F = joint_frames(t.skeleton);
  const auto shin = size_t(bone::kShinL);
  Posture beyond = inside;
  const double flex = -kJointLimitMarginDeg - 60;  // knee limits: flexion 0..140
  beyond.rotation[shin] = matrix_to_axis_angle(joint_rotation(F[shin], {flex, 0, 0}));
  PostureFitOptions free_limbs, held_limbs;
  free_limbs.joint_limit_prior = 0;
  for (int k = 0; k < 2; ++k) {
    const Posture& truth = k == 0 ? inside : beyond;
    const Mesh scan = posed_scan(t, truth);
    const ScanIndex index(scan);
    Posture start = truth;
    start.rotation[shin] += Eigen::Vector3d(0.1, 0, 0);
    const PostureFitResult free = fit_posture_to_scan(t, index, start, free_limbs);
    const PostureFitResult held = fit_posture_to_scan(t, index, start, held_limbs);
    const auto flex_of = [&](const Posture& p) {
      return joint_angles(F[shin], axis_angle_to_matrix(p.rotation[shin]))(0);
    };
    const double free_flex = flex_of(free.posture), held_flex = flex_of(held.posture);
    if (k == 0) {
      EXPECT_EQ(to_vector(held.posture), to_vector(free.posture)) << held.summary();
    } else {
      EXPECT_NEAR(free_flex, flex, 1) << free.summary();
      EXPECT_GT(held_flex, flex + 10) << held.summary();
      EXPECT_LT(held_flex, -kJointLimitMarginDeg) << held.summary();
    }
  }
  held_limbs.joint_limit_prior = 2;
  const Mesh scan = posed_scan(t, inside);
  const ScanIndex index(scan);
  EXPECT_THROW(fit_posture_to_scan(t, index, inside, held_limbs), InvalidInput);
}

TEST(PostureFit, InitialSimilarityIsExactForASimilarityTransform) {
  const RiggedTemplate& t = testing::makehuman_base_template();
  Posture p = identity_posture();
  p.root_rotation = Eigen::Vector3d(0.1, 1.2, -0.3);
  p.scale = 1.07;
  p.translation = Eigen::Vector3d(0.3, -0.1, 2.0);
  const Vertices posed = pose_template(t, p);
  const Posture q = initial_posture_from_landmarks(t, landmark_positions(posed, hm08_landmarks()));
  EXPECT_LT(max_vertex_error(pose_template(t, q), posed), 1e-9);
}

// Every 7th template vertex with targets from `truth` plus Gaussian noise (sigma metres) and
// random per-vertex weights in [0.5, 2]: a problem with a non-zero minimum.
struct NoisyProblem {
  std::vector<int> vertices;
  Vertices targets;
  std::vector<double> weights;
};
NoisyProblem noisy_problem(const RiggedTemplate& t, const Posture& truth, double sigma,
                           unsigned seed) {
  const Vertices posed = pose_template(t, truth);
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0, sigma);
  std::uniform_real_distribution<double> w(0.5, 2.0);
  NoisyProblem p;
  for (int v = 0; v < t.V.rows(); v += 7) p.vertices.push_back(v);
  p.targets.resize(static_cast<Eigen::Index>(p.vertices.size()), 3);
  for (size_t i = 0; i < p.vertices.size(); ++i) {
    for (int d = 0; d < 3; ++d)
      p.targets(Eigen::Index(i), d) = posed(p.vertices[i], d) + noise(rng);
    p.weights.push_back(w(rng));
  }
  return p;
}

TEST(PostureFit, NormalEquationsMatchFiniteDifferencesAndTheDenseJacobian) {
  const RiggedTemplate& t = testing::makehuman_base_template();
  const NoisyProblem p = noisy_problem(t, testing::random_test_posture(4, 0.3), 0.01, 1);
  const Posture at = testing::random_test_posture(6, 0.3);  // away from the minimum
  const PostureNormalEquations ne =
      posture_normal_equations(t, p.vertices, p.targets, at, p.weights);
  // Brute force: the dense 3n × 55 Jacobian from skinned_point_jacobian, row by row.
  const PostureDerivatives d = bone_transforms_with_jacobian(t.skeleton, at);
  const Vertices posed = pose_template(t, at);
  Eigen::Matrix<double, kNumPostureParams, kNumPostureParams> jtj;
  jtj.setZero();
  PostureVector jtr = PostureVector::Zero();
  double e = 0;
  for (size_t i = 0; i < p.vertices.size(); ++i) {
    const int v = p.vertices[i];
    PointJacobian J;
    skinned_point_jacobian(d, t.weights, v, t.V.row(v).transpose(), J);
    const double c = std::sqrt(p.weights[i]);
    const Eigen::Vector3d r = c * (posed.row(v) - p.targets.row(Eigen::Index(i))).transpose();
    jtj += c * c * J.transpose() * J;
    jtr += c * J.transpose() * r;
    e += r.squaredNorm();
  }
  EXPECT_NEAR(ne.energy, e, 1e-12 * e);
  EXPECT_LT((ne.jtj - jtj).cwiseAbs().maxCoeff(), 1e-10 * jtj.cwiseAbs().maxCoeff());
  EXPECT_LT((ne.jtr - jtr).cwiseAbs().maxCoeff(), 1e-10 * jtr.cwiseAbs().maxCoeff());
  EXPECT_LT((ne.jtj - ne.jtj.transpose()).cwiseAbs().maxCoeff(), 1e-12 * jtj.norm());
  // Gradient 2 Jᵀr against central differences of the energy.
  auto energy = [&](const PostureVector& x) {
    return posture_normal_equations(t, p.vertices, p.targets, from_vector(x), p.weights).energy;
  };
  const PostureVector x0 = to_vector(at);
  const double h = 1e-6;
  double worst = 0;
  for (int k = 0; k < kNumPostureParams; ++k) {
    PostureVector a = x0, b = x0;
    a[k] += h;
    b[k] -= h;
    const double fd = (energy(a) - energy(b)) / (2 * h);
    worst = std::max(worst, std::abs(fd - 2 * ne.jtr[k]));
  }
  EXPECT_LT(worst, 1e-6 * 2 * ne.jtr.cwiseAbs().maxCoeff()) << "max |FD - 2 J^T r| " << worst;
  // At a zero-residual posture the Hessian of E is exactly 2 JᵀJ: central differences of the
  // (verified) gradient give it.
  const Posture truth = testing::random_test_posture(8, 0.3);
  const Vertices exact = pose_template(t, truth);
  Vertices targets(Eigen::Index(p.vertices.size()), 3);
  for (size_t i = 0; i < p.vertices.size(); ++i)
    targets.row(Eigen::Index(i)) = exact.row(p.vertices[i]);
  const PostureNormalEquations n0 = posture_normal_equations(t, p.vertices, targets, truth);
  EXPECT_LT(n0.energy, 1e-20);
  const PostureVector xt = to_vector(truth);
  double worst_h = 0;
  for (int k = 0; k < kNumPostureParams; ++k) {
    PostureVector a = xt, b = xt;
    a[k] += h;
    b[k] -= h;
    const PostureVector ga = posture_normal_equations(t, p.vertices, targets, from_vector(a)).jtr;
    const PostureVector gb = posture_normal_equations(t, p.vertices, targets, from_vector(b)).jtr;
    worst_h =
        std::max(worst_h, ((2 * ga - 2 * gb) / (2 * h) - 2 * n0.jtj.col(k)).cwiseAbs().maxCoeff());
  }
  EXPECT_LT(worst_h, 1e-5 * 2 * n0.jtj.cwiseAbs().maxCoeff())
      << "max |FD Hessian - 2 J^T J| " << worst_h;
}

TEST(PostureFit, NormalEquationsLmReachesAStationaryPointBelowLbfgs) {
  // A weighted problem with noise (non-zero minimum), from the identity posture: the
  // Levenberg–Marquardt solve ends where the gradient 2 Jᵀr vanishes, at an energy no higher
  // than a long run of the paper's L-BFGS on the same energy.
  const RiggedTemplate& t = testing::makehuman_base_template();
  const NoisyProblem p = noisy_problem(t, testing::random_test_posture(9, 0.25), 0.005, 2);
  PostureFitOptions o;
  o.solver = SolverKind::kNormalEquationsLm;
  const auto ne = fit_posture_to_points(t, p.vertices, p.targets, identity_posture(), o, p.weights);
  o.solver = SolverKind::kLbfgs;
  o.max_iterations = 3000;
  const auto lbfgs =
      fit_posture_to_points(t, p.vertices, p.targets, identity_posture(), o, p.weights);
  std::printf("normal-equations LM: %s\nL-BFGS: %s\n", ne.summary().c_str(),
              lbfgs.summary().c_str());
  EXPECT_EQ(ne.status, SolverStatus::kConverged) << ne.summary();
  EXPECT_LE(ne.final_energy, lbfgs.final_energy * (1 + 1e-6));
  const PostureNormalEquations at_start =
      posture_normal_equations(t, p.vertices, p.targets, identity_posture(), p.weights);
  const PostureNormalEquations at_end =
      posture_normal_equations(t, p.vertices, p.targets, ne.posture, p.weights);
  EXPECT_LT(at_end.jtr.norm(), 1e-6 * at_start.jtr.norm());
  EXPECT_NEAR(at_end.energy, ne.final_energy, 1e-12 + 1e-9 * ne.final_energy);
}

TEST(PostureFit, BatchNearestNeighboursMatchBruteForce) {
  const RiggedTemplate& t = testing::makehuman_base_template();
  Mesh scan;
  scan.V = pose_template(t, testing::random_test_posture(12, 0.2));
  scan.F = t.F;
  const ScanIndex index(scan);
  std::mt19937 rng(3);
  std::normal_distribution<double> noise(0, 0.02);
  std::uniform_int_distribution<int> any(0, int(scan.V.rows()) - 1);
  Vertices q(3000, 3);
  for (Eigen::Index i = 0; i < q.rows(); ++i) {
    const int v = any(rng);
    for (int d = 0; d < 3; ++d) q(i, d) = scan.V(v, d) + noise(rng);
  }
  std::vector<int> nn;
  std::vector<double> d2;
  index.nearest(q, nn, d2);
  ASSERT_EQ(nn.size(), 3000u);
  for (Eigen::Index i = 0; i < q.rows(); ++i) {
    double best = std::numeric_limits<double>::infinity();
    for (Eigen::Index v = 0; v < scan.V.rows(); ++v)
      best = std::min(best, (scan.V.row(v) - q.row(i)).squaredNorm());
    ASSERT_NEAR(d2[size_t(i)], best, 1e-15) << i;
    ASSERT_NEAR((scan.V.row(nn[size_t(i)]) - q.row(i)).squaredNorm(), best, 1e-15) << i;
  }
}

TEST(PostureFit, BadInputIsRejected) {
  const RiggedTemplate& t = testing::makehuman_base_template();
  Vertices targets(2, 3);
  targets.setZero();
  EXPECT_THROW(fit_posture_to_points(t, {0}, targets, identity_posture()), InvalidInput);
  EXPECT_THROW(fit_posture_to_points(t, {0, int(t.V.rows())}, targets, identity_posture()),
               InvalidInput);
  targets(0, 0) = std::nan("");
  EXPECT_THROW(fit_posture_to_points(t, {0, 1}, targets, identity_posture()), InvalidInput);
  Mesh empty;
  EXPECT_THROW(ScanIndex{empty}, InvalidInput);
}

}  // namespace
}  // namespace bodyshape
