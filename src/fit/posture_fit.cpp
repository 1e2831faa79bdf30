#include "bodyshape/fit/posture_fit.h"

#include <ceres/ceres.h>

#include <LBFGS.h>
#include <chrono>
#include <cmath>
#include <sstream>

#include "bodyshape/core/error.h"
#include "bodyshape/mesh/topology.h"

namespace bodyshape {

namespace {

using Clock = std::chrono::steady_clock;

// The residuals r_j = √c_j (Σ_k w_jk B_k v_j − u_j) of fit_posture_to_points and their Jacobian
// with respect to the 55 posture parameters (skeleton.h's analytic derivatives).
struct PointProblem {
  const RiggedTemplate& t;
  const std::vector<int>& vertices;
  const Vertices& targets;
  const std::vector<double>& weights;

  int num_residuals() const { return 3 * static_cast<int>(vertices.size()); }

  // r: 3n residuals; J (optional): 3n × 55 row-major.
  void evaluate(const double* params, double* r, double* J) const {
    const Posture p = from_vector(Eigen::Map<const PostureVector>(params));
    const PostureDerivatives d = bone_transforms_with_jacobian(t.skeleton, p);
    const auto n = static_cast<Eigen::Index>(vertices.size());
#pragma omp parallel for schedule(static) if (n > 2000)
    for (Eigen::Index i = 0; i < n; ++i) {
      const int j = vertices[static_cast<size_t>(i)];
      const double c = weights.empty() ? 1.0 : std::sqrt(weights[static_cast<size_t>(i)]);
      const Eigen::Vector3d v = t.V.row(j).transpose();
      Eigen::Vector3d posed = Eigen::Vector3d::Zero();
      for (SkinWeights::InnerIterator it(t.weights, j); it; ++it) {
        posed += it.value() * (d.bones[static_cast<size_t>(it.col())] * v);
      }
      const Eigen::Vector3d res = c * (posed - targets.row(i).transpose());
      r[3 * i] = res.x();
      r[3 * i + 1] = res.y();
      r[3 * i + 2] = res.z();
      if (J) {
        PointJacobian Jp;
        skinned_point_jacobian(d, t.weights, j, v, Jp);
        Eigen::Map<Eigen::Matrix<double, 3, kNumPostureParams, Eigen::RowMajor>>(
            J + 3 * i * kNumPostureParams) = c * Jp;
      }
    }
  }
};

class PostureCost final : public ceres::CostFunction {
 public:
  explicit PostureCost(const PointProblem& p) : p_(p) {
    set_num_residuals(p.num_residuals());
    mutable_parameter_block_sizes()->push_back(kNumPostureParams);
  }
  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override {
    p_.evaluate(parameters[0], residuals, jacobians ? jacobians[0] : nullptr);
    for (int i = 0; i < num_residuals(); ++i) {
      if (!std::isfinite(residuals[i])) return false;
    }
    return true;
  }

 private:
  const PointProblem& p_;
};

double energy(const PointProblem& p, const PostureVector& x) {
  std::vector<double> r(static_cast<size_t>(p.num_residuals()));
  p.evaluate(x.data(), r.data(), nullptr);
  double e = 0;
  for (double v : r) e += v * v;
  return e;
}

// Solves the fixed-correspondence problem from x (updated in place).
void solve(const PointProblem& problem, PostureVector& x, const PostureFitOptions& o,
           int max_iterations, PostureFitResult& result) {
  if (problem.num_residuals() == 0) {
    result.status = SolverStatus::kFailed;
    return;
  }
  if (o.solver == SolverKind::kLevenbergMarquardt) {
    ceres::Problem cp;
    cp.AddResidualBlock(new PostureCost(problem), nullptr, x.data());
    ceres::Solver::Options so;
    so.linear_solver_type = ceres::DENSE_NORMAL_CHOLESKY;
    so.max_num_iterations = max_iterations;
    so.function_tolerance = o.function_tolerance;
    so.gradient_tolerance = 1e-12;
    so.parameter_tolerance = 1e-10;
    so.logging_type = ceres::SILENT;
    so.minimizer_progress_to_stdout = false;
    so.num_threads = 1;  // the cost function parallelises itself
    ceres::Solver::Summary summary;
    ceres::Solve(so, &cp, &summary);
    result.iterations += static_cast<int>(summary.iterations.size());
    result.status = summary.termination_type == ceres::CONVERGENCE ? SolverStatus::kConverged
                    : summary.termination_type == ceres::NO_CONVERGENCE
                        ? SolverStatus::kMaxIterations
                        : SolverStatus::kFailed;
    return;
  }
  // The paper's variant: quasi-Newton (L-BFGS) on E = ‖r‖², ∇E = 2 Jᵀ r.
  LBFGSpp::LBFGSParam<double> param;
  param.max_iterations = max_iterations;
  param.epsilon = 1e-8;
  param.epsilon_rel = 1e-8;
  param.past = 1;
  param.delta = o.function_tolerance;
  LBFGSpp::LBFGSSolver<double> solver(param);
  std::vector<double> r(static_cast<size_t>(problem.num_residuals()));
  std::vector<double> J(r.size() * kNumPostureParams);
  auto f = [&](const Eigen::VectorXd& xv, Eigen::VectorXd& grad) {
    problem.evaluate(xv.data(), r.data(), J.data());
    const Eigen::Map<const Eigen::VectorXd> rv(r.data(), static_cast<Eigen::Index>(r.size()));
    const Eigen::Map<
        const Eigen::Matrix<double, Eigen::Dynamic, kNumPostureParams, Eigen::RowMajor>>
        Jm(J.data(), static_cast<Eigen::Index>(r.size()), kNumPostureParams);
    grad = 2.0 * Jm.transpose() * rv;
    return rv.squaredNorm();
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

}  // namespace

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
  // Umeyama: similarity x ↦ s R x + τ minimising Σ‖s R a_j + τ − b_j‖².
  Eigen::Matrix<double, 3, kNumLandmarks> A, B;
  for (int k = 0; k < kNumLandmarks; ++k) {
    A.col(k) = t.V.row(t.landmark_vertex[static_cast<size_t>(k)]).transpose();
    B.col(k) = target.row(k).transpose();
  }
  const Eigen::Vector3d ma = A.rowwise().mean(), mb = B.rowwise().mean();
  const Eigen::Matrix<double, 3, kNumLandmarks> A0 = A.colwise() - ma, B0 = B.colwise() - mb;
  const Eigen::Matrix3d S = B0 * A0.transpose() / kNumLandmarks;
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(S, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d D = Eigen::Matrix3d::Identity();
  if ((svd.matrixU() * svd.matrixV().transpose()).determinant() < 0) D(2, 2) = -1;
  const Eigen::Matrix3d R = svd.matrixU() * D * svd.matrixV().transpose();
  const double var_a = A0.squaredNorm() / kNumLandmarks;
  if (var_a <= 0) throw InvalidInput("initial posture: template landmarks coincide");
  const double s = (svd.singularValues().asDiagonal() * D).trace() / var_a;
  // The root transform is x ↦ T(hips + τ') s R (x − hips): τ' = s R hips + τ − hips.
  const Eigen::Vector3d hips = t.skeleton.joints.row(0).transpose();
  const Eigen::Vector3d tau = mb - s * R * ma;
  Posture p = identity_posture();
  p.root_rotation = matrix_to_axis_angle(R);
  p.scale = s;
  p.translation = s * R * hips + tau - hips;
  return p;
}

PostureFitResult fit_posture_to_points(const RiggedTemplate& t, const std::vector<int>& vertices,
                                       const Vertices& targets, const Posture& init,
                                       const PostureFitOptions& options,
                                       const std::vector<double>& weights) {
  const auto t0 = Clock::now();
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
  PointProblem problem{t, vertices, targets, weights};
  PostureVector x = to_vector(init);
  PostureFitResult result;
  result.initial_energy = energy(problem, x);
  solve(problem, x, options, options.max_iterations, result);
  result.posture = from_vector(x);
  result.final_energy = energy(problem, x);
  return finish(result, t0);
}

PostureFitResult fit_posture_to_landmarks(const RiggedTemplate& t, const LandmarkPositions& target,
                                          const Posture& init, const PostureFitOptions& options) {
  std::vector<int> verts(t.landmark_vertex.begin(), t.landmark_vertex.end());
  Vertices targets = target;
  return fit_posture_to_points(t, verts, targets, init, options);
}

PostureFitResult fit_posture_to_scan(const RiggedTemplate& t, const ScanIndex& scan,
                                     const Posture& init, const PostureFitOptions& options) {
  const auto t0 = Clock::now();
  const double cos_max = std::cos(options.max_normal_angle);
  PostureVector x = to_vector(init);
  PostureFitResult result;
  double prev_mean = -1;
  std::vector<int> nn(static_cast<size_t>(t.V.rows()));
  std::vector<double> d2(nn.size());
  for (int it = 0; it < options.icp_iterations; ++it) {
    const Vertices posed = pose_template(t, from_vector(x));
    const Normals N = vertex_normals(posed, t.F);
#pragma omp parallel for schedule(static)
    for (Eigen::Index j = 0; j < posed.rows(); ++j) {
      nn[static_cast<size_t>(j)] =
          scan.nearest(posed.row(j).transpose(), &d2[static_cast<size_t>(j)]);
    }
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
    for (size_t i = 0; i < verts.size(); ++i) {
      targets.row(static_cast<Eigen::Index>(i)) = scan.V().row(nn[static_cast<size_t>(verts[i])]);
    }
    const double mean = sum / static_cast<double>(verts.size());
    PointProblem problem{t, verts, targets, {}};
    if (it == 0) result.initial_energy = energy(problem, x);
    result.mean_distance = mean;
    result.pairs = static_cast<int>(verts.size());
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
