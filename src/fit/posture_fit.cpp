#include "bodyshape/fit/posture_fit.h"

#include <LBFGS.h>
#include <Eigen/Geometry>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numeric>
#include <sstream>

#include "bodyshape/core/error.h"
#include "bodyshape/mesh/topology.h"
#include "bodyshape/skeleton/posture_sampling.h"

namespace bodyshape {

namespace {

using Clock = std::chrono::steady_clock;

// Stopping rules of the Levenberg–Marquardt solver (named as Ceres names its).
constexpr double kGradientTolerance = 1e-12;
constexpr double kParameterTolerance = 1e-10;

// Vertices per block of the parallel accumulation. The blocks are fixed (not per thread) and
// their partial sums are added in block order, so the result does not depend on the number of
// threads or their scheduling; blocks are handed out dynamically, so a thread the OS
// deschedules (a loaded machine) does not hold up the others.
constexpr Eigen::Index kBlock = 512;

using Hessian = Eigen::Matrix<double, kNumPostureParams, kNumPostureParams>;

// Bones whose parameters move a point skinned to bone b: b and its ancestors (skeleton.h: the
// derivative of B_k x is zero for bones off the chain root..k).
std::array<std::uint32_t, kNumBones> chain_masks() {
  std::array<std::uint32_t, kNumBones> m{};
  for (int b = 0; b < kNumBones; ++b)
    for (int i = b; i >= 0; i = kBoneParent[static_cast<size_t>(i)])
      m[static_cast<size_t>(b)] |= 1u << i;
  return m;
}

// The residuals r_j = √c_j (Σ_k w_jk B_k v_j − u_j) of fit_posture_to_points and their Jacobian
// with respect to the 55 posture parameters (skeleton.h's analytic derivatives).
struct PointProblem {
  const RiggedTemplate& t;
  const std::vector<int>& vertices;
  const Vertices& targets;
  const std::vector<double>& weights;
  // A prior Σ_i μ_i (x_i − c_i)² on the parameters (μ = 0: none).
  PostureVector prior_weight = PostureVector::Zero();
  PostureVector prior_centre = PostureVector::Zero();
  // The joint limits (PostureFitOptions::joint_limit_prior): + μ Σ_b ‖e_b‖², e_b the radians by
  // which bone b's angles lie outside its anatomical limits (μ = 0: none).
  double limit_weight = 0;
  std::array<Eigen::Matrix3d, kNumBones> limit_frames{};

  // The limit term's energy; with g and H, its gradient half (Σ μ J_bᵀ e_b) and Gauss–Newton
  // matrix (Σ μ J_bᵀ J_b) added.
  double limit_term(const PostureVector& x, PostureVector* g, Hessian* H) const {
    if (!(limit_weight > 0)) return 0;
    const std::array<JointLimit, kNumBones>& limits = fit_joint_limits();
    double e = 0;
    for (int b = 1; b < kNumBones; ++b) {
      const int i = rotation_param_index(b);
      const LimitExcess ex =
          limit_excess(limit_frames[static_cast<size_t>(b)], limits[static_cast<size_t>(b)],
                       x.segment<3>(i), g != nullptr);
      e += limit_weight * ex.excess.squaredNorm();
      if (g) g->segment<3>(i) += limit_weight * ex.jacobian.transpose() * ex.excess;
      if (H) H->block<3, 3>(i, i) += limit_weight * ex.jacobian.transpose() * ex.jacobian;
    }
    return e;
  }

  int num_residuals() const { return 3 * static_cast<int>(vertices.size()); }
  Eigen::Index num_points() const { return static_cast<Eigen::Index>(vertices.size()); }

  double sqrt_weight(Eigen::Index i) const {
    return weights.empty() ? 1.0 : std::sqrt(weights[static_cast<size_t>(i)]);
  }

  Eigen::Vector3d residual(const BoneTransforms& bones, Eigen::Index i) const {
    const int j = vertices[static_cast<size_t>(i)];
    const Eigen::Vector3d v = t.V.row(j).transpose();
    Eigen::Vector3d posed = Eigen::Vector3d::Zero();
    for (SkinWeights::InnerIterator it(t.weights, j); it; ++it) {
      posed += it.value() * (bones[static_cast<size_t>(it.col())] * v);
    }
    return sqrt_weight(i) * (posed - targets.row(i).transpose());
  }

  // ‖r‖² at x, without Jacobians (InvalidInput, from bone_transforms, for an invalid posture).
  double energy_at(const PostureVector& x) const {
    const BoneTransforms bones = bone_transforms(t.skeleton, from_vector(x));
    const Eigen::Index n = num_points(), blocks = (n + kBlock - 1) / kBlock;
    std::vector<double> part(static_cast<size_t>(blocks), 0.0);
#pragma omp parallel for schedule(dynamic, 1) if (n > 2000)
    for (Eigen::Index b = 0; b < blocks; ++b) {
      double e = 0;
      for (Eigen::Index i = b * kBlock; i < std::min(n, (b + 1) * kBlock); ++i)
        e += residual(bones, i).squaredNorm();
      part[static_cast<size_t>(b)] = e;
    }
    double e = 0;
    for (double v : part) e += v;
    return e + (prior_weight.array() * (x - prior_centre).array().square()).sum() +
           limit_term(x, nullptr, nullptr);
  }

  // The normal equations at x: H = JᵀJ (55 × 55, only if `H`), g = Jᵀr; returns ‖r‖².
  //
  // A vertex's 3 rows of J are non-zero only in the columns of the root (rotation, scale,
  // translation) and of the bones on the chains of its weighted bones (~19 of 55 for a limb
  // vertex). They are formed compactly: with q_b = B_b v and, for each bone i on those chains,
  // ū_i = Σ_{b: i on chain(b)} w_b (q_b − P_i), skeleton.h's derivative sums to
  //   ∂v'/∂r_i = −[ū_i]× Q_parent(i) J_l(r_i),  ∂v'/∂s = ū_root / s,  ∂v'/∂t = Σ_b w_b I.
  // Vertices with the same set of columns share a dense accumulator: their compact Jacobians are
  // buffered (kBatch vertices) and added as one rank-3·kBatch update of an m × m matrix (a
  // blocked product, far faster than one small update per vertex), scattered into H once per
  // block.
  double normal_equations(const PostureVector& x, Hessian* H, PostureVector& g) const {
    static const std::array<std::uint32_t, kNumBones> chain = chain_masks();
    using Compact = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::ColMajor,
                                  kNumPostureParams, kNumPostureParams>;
    using CompactJ =
        Eigen::Matrix<double, 3, Eigen::Dynamic, Eigen::ColMajor, 3, kNumPostureParams>;
    using CompactVector =
        Eigen::Matrix<double, Eigen::Dynamic, 1, Eigen::ColMajor, kNumPostureParams, 1>;
    constexpr Eigen::Index kBatch = 64;
    struct Group {
      std::uint32_t mask;
      std::vector<int> cols;
      Compact H;
      CompactVector g;
      Eigen::MatrixXd Jt;  // m × 3·kBatch: buffered Jᵀ columns
      Eigen::VectorXd r;   // 3·kBatch buffered residuals
      Eigen::Index count = 0;
      void flush(bool hessian) {
        if (count == 0) return;
        if (hessian) H.template selfadjointView<Eigen::Lower>().rankUpdate(Jt.leftCols(count));
        g.noalias() += Jt.leftCols(count) * r.head(count);
        count = 0;
      }
    };
    const PostureDerivatives d = bone_transforms_with_jacobian(t.skeleton, from_vector(x));
    const Eigen::Index n = num_points(), blocks = (n + kBlock - 1) / kBlock;
    std::vector<Hessian> Hp(H ? static_cast<size_t>(blocks) : 0);
    std::vector<PostureVector> gp(static_cast<size_t>(blocks));
    std::vector<double> ep(static_cast<size_t>(blocks));
#pragma omp parallel for schedule(dynamic, 1) if (n > 2000)
    for (Eigen::Index blk = 0; blk < blocks; ++blk) {
      std::vector<Group> groups;
      size_t last = 0;
      double eb = 0;
      std::array<Eigen::Vector3d, kNumBones> wq;  // Σ w_b q_b over bones b whose chain has i
      std::array<double, kNumBones> ws;           // Σ w_b over the same bones
      for (Eigen::Index i = blk * kBlock; i < std::min(n, (blk + 1) * kBlock); ++i) {
        const int j = vertices[static_cast<size_t>(i)];
        const Eigen::Vector3d v = t.V.row(j).transpose();
        std::uint32_t mask = 0;
        for (SkinWeights::InnerIterator it(t.weights, j); it; ++it)
          mask |= chain[static_cast<size_t>(it.col())];
        for (int k = 0; k < kNumBones; ++k) {
          if (!(mask & (1u << k))) continue;
          wq[static_cast<size_t>(k)].setZero();
          ws[static_cast<size_t>(k)] = 0;
        }
        Eigen::Vector3d posed = Eigen::Vector3d::Zero();
        for (SkinWeights::InnerIterator it(t.weights, j); it; ++it) {
          const int bone = static_cast<int>(it.col());
          const double w = it.value();
          const Eigen::Vector3d q = d.bones[static_cast<size_t>(bone)] * v;
          posed += w * q;
          for (int k = bone; k >= 0; k = kBoneParent[static_cast<size_t>(k)]) {
            wq[static_cast<size_t>(k)] += w * q;
            ws[static_cast<size_t>(k)] += w;
          }
        }
        const double c = sqrt_weight(i);
        const Eigen::Vector3d r = c * (posed - targets.row(i).transpose());
        eb += r.squaredNorm();
        if (groups.empty() || groups[last].mask != mask) {
          last = 0;
          while (last < groups.size() && groups[last].mask != mask) ++last;
          if (last == groups.size()) {
            Group gr;
            gr.mask = mask;
            for (int k = 0; k < rotation_param_index(1); ++k) gr.cols.push_back(k);
            for (int bone = 1; bone < kNumBones; ++bone)
              if (mask & (1u << bone))
                for (int k = 0; k < 3; ++k) gr.cols.push_back(rotation_param_index(bone) + k);
            const auto m = static_cast<Eigen::Index>(gr.cols.size());
            gr.H.setZero(m, m);
            gr.g.setZero(m);
            gr.Jt.resize(m, 3 * kBatch);
            gr.r.resize(3 * kBatch);
            groups.push_back(std::move(gr));
          }
        }
        Group& gr = groups[last];
        CompactJ J(3, static_cast<Eigen::Index>(gr.cols.size()));
        auto rotation_block = [&](int bone, Eigen::Index col) {
          const Eigen::Vector3d u =
              wq[static_cast<size_t>(bone)] -
              ws[static_cast<size_t>(bone)] * d.head[static_cast<size_t>(bone)];
          const Eigen::Matrix3d& A = d.axis[static_cast<size_t>(bone)];
          for (int k = 0; k < 3; ++k) J.col(col + k) = -c * u.cross(A.col(k));
          return u;
        };
        const Eigen::Vector3d u0 = rotation_block(0, 0);
        J.col(kScaleParam) = (c / d.scale) * u0;
        J.middleCols<3>(kTranslationParam) = (c * ws[0]) * Eigen::Matrix3d::Identity();
        Eigen::Index col = rotation_param_index(1);
        for (int bone = 1; bone < kNumBones; ++bone) {
          if (!(mask & (1u << bone))) continue;
          rotation_block(bone, col);
          col += 3;
        }
        gr.Jt.middleCols<3>(gr.count) = J.transpose();
        gr.r.segment<3>(gr.count) = r;
        gr.count += 3;
        if (gr.count == 3 * kBatch) gr.flush(H != nullptr);
      }
      for (Group& gr : groups) gr.flush(H != nullptr);
      PostureVector gb = PostureVector::Zero();
      Hessian Hb;
      if (H) Hb.setZero();
      for (const Group& gr : groups) {
        const auto m = static_cast<Eigen::Index>(gr.cols.size());
        for (Eigen::Index a2 = 0; a2 < m; ++a2) {
          const int ca = gr.cols[static_cast<size_t>(a2)];
          gb[ca] += gr.g[a2];
          if (!H) continue;
          // cols ascend, so the group's lower triangle lands in H's lower triangle.
          for (Eigen::Index b2 = 0; b2 <= a2; ++b2)
            Hb(ca, gr.cols[static_cast<size_t>(b2)]) += gr.H(a2, b2);
        }
      }
      if (H) Hp[static_cast<size_t>(blk)] = Hb;
      gp[static_cast<size_t>(blk)] = gb;
      ep[static_cast<size_t>(blk)] = eb;
    }
    g.setZero();
    double e = 0;
    if (H) H->setZero();
    for (size_t blk = 0; blk < static_cast<size_t>(blocks); ++blk) {
      g += gp[blk];
      e += ep[blk];
      if (H) *H += Hp[blk];
    }
    if (H) *H = H->selfadjointView<Eigen::Lower>();
    g.array() += prior_weight.array() * (x - prior_centre).array();
    if (H) H->diagonal() += prior_weight;
    return e + (prior_weight.array() * (x - prior_centre).array().square()).sum() +
           limit_term(x, &g, H);
  }
};

double energy(const PointProblem& p, const PostureVector& x) {
  return p.energy_at(x);
}

// Levenberg–Marquardt on the accumulated normal equations (SolverKind::kNormalEquationsLm). The
// damping follows Ceres' LM strategy (Nielsen's update of μ = 1/radius, initial radius 1e4,
// diagonal D = diag(JᵀJ) clamped to [1e-6, 1e32], steps kept when the actual decrease is at
// least 1e-3 of the predicted one), and the stopping rules are Ceres' function, gradient and
// parameter tolerances; only the linear algebra differs (JᵀJ accumulated, never J).
void solve_normal_equations(const PointProblem& problem, PostureVector& x,
                            const PostureFitOptions& o, int max_iterations,
                            PostureFitResult& result) {
  Hessian H;
  PostureVector g;
  double e = problem.normal_equations(x, &H, g);
  if (!std::isfinite(e)) {
    result.status = SolverStatus::kFailed;
    return;
  }
  double mu = 1e-4, nu = 2;
  result.status = SolverStatus::kMaxIterations;
  for (int it = 0; it < max_iterations; ++it) {
    if (g.lpNorm<Eigen::Infinity>() <= kGradientTolerance) {
      result.status = SolverStatus::kConverged;
      break;
    }
    ++result.iterations;
    Hessian A = H;
    A.diagonal() += mu * H.diagonal().cwiseMax(1e-6).cwiseMin(1e32);
    const PostureVector delta = A.ldlt().solve(-g);
    if (!delta.allFinite()) {
      result.status = SolverStatus::kFailed;
      break;
    }
    if (delta.norm() <= kParameterTolerance * (x.norm() + kParameterTolerance)) {
      result.status = SolverStatus::kConverged;
      break;
    }
    const PostureVector x_new = x + delta;
    // A step to scale ≤ 0 (or overflow) is an invalid posture: rejected like a bad step.
    const double e_new = x_new.allFinite() && x_new[kScaleParam] > 0
                             ? problem.energy_at(x_new)
                             : std::numeric_limits<double>::infinity();
    // ‖r + Jδ‖² = e + 2 gᵀδ + δᵀHδ.
    const double predicted = -(2 * g.dot(delta) + delta.dot(H * delta));
    const double rho = predicted > 0 ? (e - e_new) / predicted : -1;
    if (e_new < e && rho > 1e-3) {
      x = x_new;
      const double decrease = e - e_new;
      mu = std::max(1e-16, mu * std::max(1.0 / 3.0, 1 - std::pow(2 * rho - 1, 3)));
      nu = 2;
      e = problem.normal_equations(x, &H, g);
      if (decrease <= o.function_tolerance * (e + decrease)) {
        result.status = SolverStatus::kConverged;
        break;
      }
    } else {
      mu *= nu;
      nu *= 2;
      if (mu > 1e32) {  // Ceres: trust region radius below 1e-32
        result.status = SolverStatus::kConverged;
        break;
      }
    }
  }
}

// Solves the fixed-correspondence problem from x (updated in place).
void solve(const PointProblem& problem, PostureVector& x, const PostureFitOptions& o,
           int max_iterations, PostureFitResult& result) {
  if (problem.num_residuals() == 0) {
    result.status = SolverStatus::kFailed;
    return;
  }
  if (o.solver == SolverKind::kNormalEquationsLm) {
    solve_normal_equations(problem, x, o, max_iterations, result);
    return;
  }
  // The paper's solver: quasi-Newton (L-BFGS) on E = ‖r‖², ∇E = 2 Jᵀ r (accumulated per
  // vertex like the normal equations, without forming J).
  LBFGSpp::LBFGSParam<double> param;
  param.max_iterations = max_iterations;
  param.epsilon = 1e-8;
  param.epsilon_rel = 1e-8;
  param.past = 1;
  param.delta = o.function_tolerance;
  LBFGSpp::LBFGSSolver<double> solver(param);
  auto f = [&](const Eigen::VectorXd& xv, Eigen::VectorXd& grad) {
    const PostureVector xp = xv;
    PostureVector gp;
    const double e = problem.normal_equations(xp, nullptr, gp);
    grad = 2.0 * gp;
    return e;
  };
  Eigen::VectorXd xv = x;
  double fx = 0;
  try {
    const int it = solver.minimize(f, xv, fx);
    result.iterations += it;
    result.status = it >= max_iterations ? SolverStatus::kMaxIterations : SolverStatus::kConverged;
    x = xv;
  } catch (const std::exception&) {
    // LBFGS++ throws when the line search fails; keep the best point it reached.
    result.status = SolverStatus::kFailed;
  }
}

PostureFitResult finish(PostureFitResult r, Clock::time_point t0) {
  r.seconds = std::chrono::duration<double>(Clock::now() - t0).count();
  return r;
}

// Solves `problem` from `init` (fit_posture_to_points, fit_posture_to_landmarks).
PostureFitResult solve_from(const PointProblem& problem, const Posture& init,
                            const PostureFitOptions& options, Clock::time_point t0) {
  PostureVector x = to_vector(init);
  PostureFitResult result;
  result.initial_energy = energy(problem, x);
  solve(problem, x, options, options.max_iterations, result);
  result.posture = from_vector(x);
  result.final_energy = energy(problem, x);
  return finish(result, t0);
}

}  // namespace

const std::array<JointLimit, kNumBones>& fit_joint_limits() {
  static const std::array<JointLimit, kNumBones> limits = [] {
    std::array<JointLimit, kNumBones> l = default_joint_limits();
    for (JointLimit& j : l)
      for (std::array<double, 2>* r : {&j.flex, &j.twist, &j.abduct}) {
        (*r)[0] -= kJointLimitMarginDeg;
        (*r)[1] += kJointLimitMarginDeg;
      }
    return l;
  }();
  return limits;
}

std::string PostureFitResult::summary() const {
  std::ostringstream s;
  s << to_string(status) << ", " << iterations << " iterations";
  if (icp_iterations) s << " (" << icp_iterations << " ICP steps, " << pairs << " pairs)";
  s << ", energy " << initial_energy << " -> " << final_energy << " m^2";
  if (icp_iterations) s << ", mean distance " << mean_distance * 1000 << " mm";
  s << ", " << seconds << " s";
  return s.str();
}

Posture initial_posture_from_landmarks(const RiggedTemplate& t, const LandmarkPositions& target) {
  if (!target.allFinite()) throw InvalidInput("initial posture: non-finite landmark positions");
  // The similarity x ↦ s R x + τ minimising Σ‖s R a_j + τ − b_j‖² (Umeyama).
  Eigen::Matrix<double, 3, kNumLandmarks> A, B;
  for (int k = 0; k < kNumLandmarks; ++k) {
    A.col(k) = t.V.row(t.landmark_vertex[static_cast<size_t>(k)]).transpose();
    B.col(k) = target.row(k).transpose();
  }
  if ((A.colwise() - A.rowwise().mean()).squaredNorm() <= 0)
    throw InvalidInput("initial posture: template landmarks coincide");
  const Eigen::Matrix4d T = Eigen::umeyama(A, B, true);
  const double s = T.topLeftCorner<3, 3>().col(0).norm();
  if (!(s > 0)) throw InvalidInput("initial posture: the given landmarks coincide");
  const Eigen::Matrix3d R = T.topLeftCorner<3, 3>() / s;
  const Eigen::Vector3d tau = T.topRightCorner<3, 1>();
  // The root transform is x ↦ T(hips + τ') s R (x − hips): τ' = s R hips + τ − hips.
  const Eigen::Vector3d hips = t.skeleton.joints.row(0).transpose();
  Posture p = identity_posture();
  p.root_rotation = matrix_to_axis_angle(R);
  p.scale = s;
  p.translation = s * R * hips + tau - hips;
  return p;
}

namespace {
void check_point_problem(const RiggedTemplate& t, const std::vector<int>& vertices,
                         const Vertices& targets, const std::vector<double>& weights) {
  if (static_cast<Eigen::Index>(vertices.size()) != targets.rows()) {
    throw InvalidInput("posture fit: " + std::to_string(vertices.size()) + " vertices but " +
                       std::to_string(targets.rows()) + " targets");
  }
  if (!weights.empty() && weights.size() != vertices.size()) {
    throw InvalidInput("posture fit: weights and vertices differ in number");
  }
  for (int v : vertices) {
    if (v < 0 || v >= t.V.rows()) throw InvalidInput("posture fit: vertex index out of range");
  }
  if (!targets.allFinite()) throw InvalidInput("posture fit: non-finite target positions");
}
}  // namespace

PostureNormalEquations posture_normal_equations(const RiggedTemplate& t,
                                                const std::vector<int>& vertices,
                                                const Vertices& targets, const Posture& posture,
                                                const std::vector<double>& weights) {
  check_point_problem(t, vertices, targets, weights);
  const PointProblem problem{t, vertices, targets, weights};
  PostureNormalEquations ne;
  ne.energy = problem.normal_equations(to_vector(posture), &ne.jtj, ne.jtr);
  return ne;
}

PostureFitResult fit_posture_to_points(const RiggedTemplate& t, const std::vector<int>& vertices,
                                       const Vertices& targets, const Posture& init,
                                       const PostureFitOptions& options,
                                       const std::vector<double>& weights) {
  const auto t0 = Clock::now();
  check_point_problem(t, vertices, targets, weights);
  return solve_from(PointProblem{t, vertices, targets, weights}, init, options, t0);
}

// The hip-bone prior (PostureFitOptions::hip_bone_prior) on top of the problem's own prior: the
// sum μ₁ (x − c₁)² + μ₂ x² of the two is one prior of weight μ₁ + μ₂ centred on
// μ₁ c₁ / (μ₁ + μ₂), plus a constant.
void add_hip_bone_prior(PointProblem& problem, double sigma, double total_weight) {
  if (!(sigma > 0)) return;
  const double mu = sigma * sigma * total_weight;
  for (int b : {bone::kHipL, bone::kHipR}) {
    const Eigen::Index i = rotation_param_index(b);
    for (Eigen::Index k = i; k < i + 3; ++k) {
      const double mu1 = problem.prior_weight(k);
      problem.prior_centre(k) *= mu1 / (mu1 + mu);
      problem.prior_weight(k) = mu1 + mu;
    }
  }
}

// The joint-limit term (PostureFitOptions::joint_limit_prior): μ = σ² W, so that a radian
// beyond a limit costs as much as every pair moved by σ.
void add_joint_limits(PointProblem& problem, double sigma, double total_weight) {
  if (!(sigma > 0)) return;
  problem.limit_weight = sigma * sigma * total_weight;
  problem.limit_frames = joint_frames(problem.t.skeleton);
}

void check_hip_bone_prior(const PostureFitOptions& options, const char* where) {
  if (!(options.hip_bone_prior >= 0 && options.hip_bone_prior <= 1))
    throw InvalidInput(std::string(where) + ": hip_bone_prior must be in [0, 1] m");
  if (!(options.joint_limit_prior >= 0 && options.joint_limit_prior <= 1))
    throw InvalidInput(std::string(where) + ": joint_limit_prior must be in [0, 1] m");
}

PostureFitResult fit_posture_to_landmarks(const RiggedTemplate& t, const LandmarkPositions& target,
                                          const Posture& init, const PostureFitOptions& options) {
  const auto t0 = Clock::now();
  if (!(options.rotation_prior >= 0 && options.rotation_prior <= 1))
    throw InvalidInput("fit_posture_to_landmarks: rotation_prior must be in [0, 1] m²/rad²");
  check_hip_bone_prior(options, "fit_posture_to_landmarks");
  std::vector<int> verts(t.landmark_vertex.begin(), t.landmark_vertex.end());
  const Vertices targets = target;
  const std::vector<double> no_weights;
  check_point_problem(t, verts, targets, no_weights);
  PointProblem problem{t, verts, targets, no_weights};
  problem.prior_centre = to_vector(init);
  problem.prior_weight.tail<kNumPostureParams - rotation_param_index(1)>().setConstant(
      options.rotation_prior);
  add_hip_bone_prior(problem, options.hip_bone_prior, static_cast<double>(kNumLandmarks));
  add_joint_limits(problem, options.joint_limit_prior, static_cast<double>(kNumLandmarks));
  return solve_from(problem, init, options, t0);
}

PostureFitResult fit_posture_to_scan(const RiggedTemplate& t, const ScanIndex& scan,
                                     const Posture& init, const PostureFitOptions& options,
                                     const LandmarkPositions* landmarks) {
  const auto t0 = Clock::now();
  if (!(options.clothing_distance >= 0 && options.clothing_distance <= 1))
    throw InvalidInput("fit_posture_to_scan: clothing_distance must be in [0, 1] m");
  if (!(options.landmark_weight >= 0 && options.landmark_weight <= 10))
    throw InvalidInput("fit_posture_to_scan: landmark_weight must be in [0, 10]");
  check_hip_bone_prior(options, "fit_posture_to_scan");
  if (landmarks && !landmarks->allFinite())
    throw InvalidInput("fit_posture_to_scan: non-finite landmark positions");
  const bool with_landmarks = landmarks && options.landmark_weight > 0;
  const double cos_max = std::cos(options.max_normal_angle);
  PostureVector x = to_vector(init);
  PostureFitResult result;
  double prev_mean = -1;
  std::vector<int> nn;
  std::vector<double> d2;
  for (int it = 0; it < options.icp_iterations; ++it) {
    const auto t_corr = Clock::now();
    const Vertices posed = pose_template(t, from_vector(x));
    const Normals N = vertex_normals(posed, t.F);
    scan.nearest(posed, nn, d2);
    // Pairs whose outer normals differ by more than max_normal_angle are dropped (DESIGN §6).
    std::vector<int> verts;
    verts.reserve(nn.size());
    double sum = 0;
    for (Eigen::Index j = 0; j < posed.rows(); ++j) {
      if (N.row(j).dot(scan.N().row(nn[static_cast<size_t>(j)])) >= cos_max) {
        verts.push_back(static_cast<int>(j));
        sum += std::sqrt(d2[static_cast<size_t>(j)]);
      }
    }
    if (verts.empty()) {
      result.status = SolverStatus::kFailed;
      break;
    }
    Vertices targets(static_cast<Eigen::Index>(verts.size()), 3);
    std::vector<double> weights;
    const double tau = options.clothing_distance;
    if (tau > 0) weights.assign(verts.size(), 1.0);
    for (size_t i = 0; i < verts.size(); ++i) {
      const int q = nn[static_cast<size_t>(verts[i])];
      targets.row(static_cast<Eigen::Index>(i)) = scan.V().row(q);
      if (tau <= 0) continue;
      // Signed distance of the template vertex along the scan's outer normal (< 0: inside).
      const double d = (posed.row(verts[i]) - scan.V().row(q)).dot(scan.N().row(q));
      if (d < 0) weights[i] = 1.0 / (1.0 + (d / tau) * (d / tau));
    }
    const double mean = sum / static_cast<double>(verts.size());
    const int pairs = static_cast<int>(verts.size());
    if (with_landmarks) {
      if (weights.empty()) weights.assign(verts.size(), 1.0);
      double total = 0;
      for (double w : weights) total += w;
      const double w_landmark = options.landmark_weight * total / kNumLandmarks;
      const Eigen::Index n = targets.rows();
      targets.conservativeResize(n + kNumLandmarks, 3);
      for (int q = 0; q < kNumLandmarks; ++q) {
        verts.push_back(t.landmark_vertex[static_cast<size_t>(q)]);
        targets.row(n + q) = landmarks->row(q);
        weights.push_back(w_landmark);
      }
    }
    result.correspondence_seconds += std::chrono::duration<double>(Clock::now() - t_corr).count();
    PointProblem problem{t, verts, targets, weights};
    const double total_weight = weights.empty()
                                    ? static_cast<double>(verts.size())
                                    : std::accumulate(weights.begin(), weights.end(), 0.0);
    add_hip_bone_prior(problem, options.hip_bone_prior, total_weight);
    add_joint_limits(problem, options.joint_limit_prior, total_weight);
    if (it == 0) result.initial_energy = energy(problem, x);
    result.mean_distance = mean;
    result.pairs = pairs;
    result.icp_iterations = it + 1;
    if (prev_mean >= 0 && std::abs(prev_mean - mean) <= std::max(options.icp_tolerance * prev_mean,
                                                                 options.icp_absolute_tolerance)) {
      result.final_energy = energy(problem, x);
      result.status = SolverStatus::kConverged;
      break;
    }
    prev_mean = mean;
    solve(problem, x, options, options.inner_iterations, result);
    result.final_energy = energy(problem, x);
    if (result.status == SolverStatus::kFailed) break;
    if (it + 1 == options.icp_iterations)
      result.status = SolverStatus::kMaxIterations;
    else
      result.status = SolverStatus::kConverged;
  }
  result.posture = from_vector(x);
  return finish(result, t0);
}

}  // namespace bodyshape
