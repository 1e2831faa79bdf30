// E_human (paper §5.4, eq. 8), its exact gradient, and its minimisation.
#include "bodyshape/shape_space/reconstruction.h"

#include <LBFGS.h>
#include <Eigen/SparseCholesky>
#include <chrono>
#include <cmath>
#include <exception>
#include <functional>
#include <limits>
#include <sstream>
#include <stdexcept>

#include "bodyshape/core/enum_names.h"
#include "bodyshape/core/error.h"
#include "bodyshape/mesh/topology.h"
#include "bodyshape/shape_space/shape_space.h"
#include "shape_space/frame_math.h"

namespace bodyshape {

namespace {

using Vec3 = Eigen::Vector3d;

/// Evaluates E_human and its gradient, holding the per-call buffers so that the many evaluations
/// of one minimisation allocate nothing.
///
/// Gradient (reverse mode, per vertex j with residual r_j and g_j = 2 r_j, h = −g_j):
///   linear part  ∂/∂v_j += g_j,  ∂/∂v_k −= g_j/deg j for k ∈ N1(j);
///   f3 = f1 × f2:  b3 = ω³h,  ā_f1 = ω¹h + f2 × b3,  ā_f2 = ω²h + b3 × f1;
///   f2 = t/‖t‖:    ā_t = (I − f2 f2ᵀ) ā_f2 / ‖t‖;
///   t = e − (f1·e) f1, e = v_k − v_j:  ā_e = ā_t − (f1·ā_t) f1,
///                                      ā_f1 −= (f1·ā_t) e + (f1·e) ā_t;
///   f1 = N/‖N‖:    ā_N = (I − f1 f1ᵀ) ā_f1 / ‖N‖;
///   N_j = Σ_{f∋j} c_f, c_f = (p1 − p0) × (p2 − p0):  ∂c_f/∂p_a maps ā to (p_{a+1} − p_{a+2}) × ā.
/// Every scatter is turned into a gather (one-rings are symmetric; the reverse first-neighbour
/// map and the vertex→face map come from LaplaceTopology), so the OpenMP loops write disjoint
/// rows and the result does not depend on the thread count.
class HumanEnergy {
 public:
  HumanEnergy(const LaplaceTopology& topo, const Vertices& omega) : topo_(topo), omega_(omega) {
    const Eigen::Index n = topo.num_vertices();
    g_.resize(n, 3);
    gd_.resize(n, 3);
    ae_.resize(n, 3);
    an_.resize(n, 3);
    af_.resize(topo.faces().rows(), 3);
  }

  double operator()(const Vertices& V, Vertices* grad) {
    const Eigen::Index n = V.rows();
    const Faces& F = topo_.faces();
    detail::face_crosses(V, F, cross_);
    double energy = 0;
#pragma omp parallel for schedule(static) reduction(+ : energy) if (n > detail::kParallelMin)
    for (Eigen::Index j = 0; j < n; ++j) {
      const detail::Frame fr = detail::vertex_frame(V, topo_, cross_, j);
      const double w1 = omega_(j, 0), w2 = omega_(j, 1), w3 = omega_(j, 2);
      const Vec3 r = detail::laplace_offset(V, topo_, j) - (w1 * fr.f1 + w2 * fr.f2 + w3 * fr.f3);
      energy += r.squaredNorm();
      if (!grad) continue;
      const Vec3 g = 2.0 * r;
      const Vec3 h = -g;
      Vec3 an = Vec3::Zero(), ae = Vec3::Zero();
      if (fr.normal_norm > 0) {
        const Vec3 b3 = w3 * h;
        Vec3 a_f1 = w1 * h + fr.f2.cross(b3);
        if (fr.tangent_norm > 0) {
          const Vec3 a_f2 = w2 * h + b3.cross(fr.f1);
          const Vec3 a_t = (a_f2 - fr.f2 * fr.f2.dot(a_f2)) / fr.tangent_norm;
          const double p = fr.f1.dot(a_t);
          ae = a_t - p * fr.f1;
          a_f1 -= p * fr.e + fr.f1.dot(fr.e) * a_t;
        }
        an = (a_f1 - fr.f1 * fr.f1.dot(a_f1)) / fr.normal_norm;
      }
      g_.row(j) = g.transpose();
      gd_.row(j) = g.transpose() / static_cast<double>(topo_.degree(j));
      ae_.row(j) = ae.transpose();
      an_.row(j) = an.transpose();
    }
    if (!grad) return energy;

#pragma omp parallel for schedule(static) if (F.rows() > detail::kParallelMin)
    for (Eigen::Index f = 0; f < F.rows(); ++f)
      af_.row(f) = an_.row(F(f, 0)) + an_.row(F(f, 1)) + an_.row(F(f, 2));

    grad->resize(n, 3);
    const auto& rs = topo_.ring_start();
    const auto& ri = topo_.ring_index();
    const auto& qs = topo_.first_of_start();
    const auto& qi = topo_.first_of_index();
    const auto& fs = topo_.face_start();
    const auto& fi = topo_.face_index();
#pragma omp parallel for schedule(static) if (n > detail::kParallelMin)
    for (Eigen::Index i = 0; i < n; ++i) {
      Vec3 gi = g_.row(i).transpose() - ae_.row(i).transpose();
      for (int a = rs[i]; a < rs[i + 1]; ++a) gi -= gd_.row(ri[a]).transpose();
      for (int a = qs[i]; a < qs[i + 1]; ++a) gi += ae_.row(qi[a]).transpose();
      for (int a = fs[i]; a < fs[i + 1]; ++a) {
        const int f = fi[a];
        const int c = F(f, 0) == i ? 0 : (F(f, 1) == i ? 1 : 2);
        const Vec3 d = V.row(F(f, (c + 1) % 3)).transpose() - V.row(F(f, (c + 2) % 3)).transpose();
        gi += d.cross(af_.row(f).transpose());
      }
      grad->row(i) = gi.transpose();
    }
    return energy;
  }

 private:
  const LaplaceTopology& topo_;
  const Vertices& omega_;
  Vertices cross_, g_, gd_, ae_, an_, af_;
};

void check_inputs(const Vertices& start, const LaplaceTopology& topo, const Vertices& omega,
                  const char* what) {
  if (start.rows() != topo.num_vertices())
    throw InvalidInput(std::string(what) + ": the mesh has " + std::to_string(start.rows()) +
                       " vertices, the topology " + std::to_string(topo.num_vertices()));
  if (omega.rows() != topo.num_vertices())
    throw InvalidInput(std::string(what) + ": omega has " + std::to_string(omega.rows()) +
                       " rows, the topology " + std::to_string(topo.num_vertices()) + " vertices");
  if (!start.allFinite()) throw InvalidInput(std::string(what) + ": the mesh is not finite");
  if (!omega.allFinite()) throw InvalidInput(std::string(what) + ": omega is not finite");
}

/// The L-BFGS objective on normalised coordinates x = (V − c)/ℓ, value E_human(V)/E_human(T_i),
/// so that LBFGS++'s absolute tolerances are relative ones. Remembers the best point, which is
/// the answer if a line search throws with x at a trial point.
struct NormalisedObjective {
  NormalisedObjective(const LaplaceTopology& topo, const Vertices& omega_n)
      : energy(topo, omega_n), n(topo.num_vertices()) {}
  HumanEnergy energy;
  Eigen::Index n;
  double inv_e0 = 1;
  Vertices V, G;
  double best = std::numeric_limits<double>::infinity();
  Eigen::VectorXd best_x;
  int evaluations = 0;

  // Optional anchor λ‖A x − a‖² on the same normalised coordinates (ReconstructionOptions).
  const Eigen::SparseMatrix<double, Eigen::RowMajor>* anchor = nullptr;
  Eigen::Matrix<double, Eigen::Dynamic, 3> anchor_target;
  double anchor_lambda = 0;

  double operator()(const Eigen::VectorXd& x, Eigen::VectorXd& grad) {
    ++evaluations;
    V = Eigen::Map<const Vertices>(x.data(), n, 3);
    double raw = energy(V, &G);
    if (anchor) {
      const Eigen::Matrix<double, Eigen::Dynamic, 3> r = (*anchor) * V - anchor_target;
      raw += anchor_lambda * r.squaredNorm();
      G += 2 * anchor_lambda * (anchor->transpose() * r);
    }
    const double e = raw * inv_e0;
    grad = Eigen::Map<const Eigen::VectorXd>(G.data(), 3 * n) * inv_e0;
    if (e < best) {
      best = e;
      best_x = x;
    }
    return e;
  }
};

}  // namespace

const char* to_string(ReconstructionStatus status) {
  constexpr EnumNames<ReconstructionStatus, 3> names{
      {{ReconstructionStatus::Converged, "converged"},
       {ReconstructionStatus::MaxIterations, "max iterations"},
       {ReconstructionStatus::LineSearchFailed, "line search failed"}}};
  return enum_name(names, status);
}

double human_energy(const Vertices& V, const LaplaceTopology& topo, const Vertices& omega,
                    Vertices* gradient) {
  check_inputs(V, topo, omega, "human_energy");
  HumanEnergy e(topo, omega);
  return e(V, gradient);
}

double scale_about_centroid(Vertices& V, double current_scale, double target_scale) {
  if (!(current_scale > 0) || !(target_scale > 0) || !std::isfinite(current_scale) ||
      !std::isfinite(target_scale))
    throw InvalidInput("scale_about_centroid: scales must be positive and finite (current " +
                       std::to_string(current_scale) + ", target " + std::to_string(target_scale) +
                       ")");
  const double factor = target_scale / current_scale;
  const Eigen::RowVector3d c = V.colwise().mean();
  V = ((V.rowwise() - c) * factor).rowwise() + c;
  return factor;
}

ReconstructionResult reconstruct_from_coordinates(const Vertices& start,
                                                  const LaplaceTopology& topo,
                                                  const Vertices& omega,
                                                  const ReconstructionOptions& opt) {
  check_inputs(start, topo, omega, "reconstruct_from_coordinates");
  if (opt.max_iterations < 0 || opt.history < 1 || !(opt.gradient_tolerance >= 0) ||
      !(opt.energy_tolerance >= 0) || !(opt.anchor_weight >= 0) ||
      !std::isfinite(opt.anchor_weight) || (opt.anchor && opt.anchor->cols() != start.rows()))
    throw InvalidInput(
        "reconstruct_from_coordinates: options out of range (iterations >= 0, history >= 1, "
        "tolerances >= 0, finite anchor_weight >= 0, anchor columns = vertices)");
  if (opt.target_scale > 0 && !opt.average_geodesic_distance)
    throw InvalidInput(
        "reconstruct_from_coordinates: target_scale is set but average_geodesic_distance is not");
  const auto t0 = std::chrono::steady_clock::now();
  ReconstructionResult res;
  res.V = start;
  const Eigen::RowVector3d centroid = start.colwise().mean();
  res.initial_energy = human_energy(start, topo, omega);
  // Rounding floor: a residual below 1e-10 mean edge lengths per vertex is exact in double
  // precision; there is nothing to minimise (and a line search would only fail on noise).
  const double ell = mean_edge_length(start, topo.faces());
  const double floor_energy = 1e-20 * ell * ell * static_cast<double>(start.rows());
  if (res.initial_energy > floor_energy) {
    // Normalise: x = (V − c)/ℓ and ω/ℓ (E_human is homogeneous of degree 2 under scaling), and
    // divide by the start energy, so the tolerances are relative and independent of units.
    // The objective remembers the best point it evaluated (the answer if a line search throws).
    const Eigen::Index n = start.rows();
    const Vertices omega_n = omega / ell;
    NormalisedObjective obj(topo, omega_n);
    // Normalised by the start's energy and gradient, so the tolerances are relative.
    obj.inv_e0 = (ell * ell) / res.initial_energy;
    const Vertices S0 = (start.rowwise() - centroid) / ell;
    obj.energy(S0, &obj.G);
    if (opt.anchor && opt.anchor_weight > 0) {
      obj.anchor = opt.anchor;
      obj.anchor_target = (*opt.anchor) * S0;
      obj.anchor_lambda = opt.anchor_weight;
    }
    const double g_start = obj.G.norm() * obj.inv_e0;
    Eigen::VectorXd x = Eigen::Map<const Eigen::VectorXd>(S0.data(), 3 * n);
    LBFGSpp::LBFGSParam<double> param;
    param.m = opt.history;
    param.epsilon = opt.gradient_tolerance * g_start;
    param.epsilon_rel = 0;
    param.past = opt.energy_tolerance > 0 ? 10 : 0;
    param.delta = opt.energy_tolerance;
    param.linesearch = LBFGSpp::LBFGS_LINESEARCH_BACKTRACKING_STRONG_WOLFE;
    param.max_linesearch = 40;
    // The backtracking strong-Wolfe search, not LBFGS++'s Nocedal–Wright one: in LBFGS++ 0.1.0
    // the latter returns at max_linesearch with x at its last (worse) trial point instead of
    // throwing, and L-BFGS goes on from there. Where E_human is nearly discontinuous (a vertex
    // normal close to zero flips its frame), that spent ~30 evaluations per iteration for no
    // decrease: 8584 evaluations for 300 iterations on a full-resolution frame, against 356
    // here, and a lower energy (docs/RESULTS.md, "Design decisions", "Solvers and stopping").
    // Backtracking throws, and the restart below takes over.
    LBFGSpp::LBFGSSolver<double, LBFGSpp::LineSearchBacktracking> solver(param);
    // L-BFGS in chunks of kChunk iterations, each restarted from the best point so far. LBFGS++
    // has no callback, so this is how the iterations are counted and how a failed line search
    // (E_human is not convex: on a rough start a quasi-Newton direction can fail to descend)
    // becomes a restart with steepest descent instead of the end. The restart drops the
    // curvature history once per chunk, which costs little against kChunk ≫ history.
    constexpr int kChunk = 100;
    res.status = ReconstructionStatus::MaxIterations;
    Eigen::VectorXd g(3 * n);
    int failures = 0;
    // Each L-BFGS iteration costs one to a few evaluations; a hard cap on evaluations also bounds
    // chunks that end in an exception (whose iterations LBFGS++ does not report).
    while (res.iterations < opt.max_iterations && obj.evaluations < 20 * opt.max_iterations) {
      param.max_iterations = std::min(kChunk, opt.max_iterations - res.iterations);
      const double before = obj.best;
      double fx = 0;
      try {
        const int k = solver.minimize(obj, x, fx);
        res.iterations += k;
        obj(x, g);
        if (g.norm() <= param.epsilon || k < param.max_iterations) {
          res.status = ReconstructionStatus::Converged;  // gradient or energy-change test
          break;
        }
      } catch (const std::exception& e) {
        // x is at a trial point; continue from the best point, unless nothing was gained.
        x = obj.best_x;
        res.iterations += 1;
        if (obj.best * res.initial_energy <= floor_energy) {
          res.status = ReconstructionStatus::Converged;  // rounding floor: nothing left to gain
          break;
        }
        if (!(obj.best < before) || ++failures > 20) {
          res.status = ReconstructionStatus::LineSearchFailed;
          res.message = e.what();
          break;
        }
      }
    }
    res.evaluations = obj.evaluations;
    if (obj.best_x.size() == 3 * n) {  // empty when no iteration was allowed: V stays
      const Vertices Vb = Eigen::Map<const Vertices>(obj.best_x.data(), n, 3);
      res.V = (Vb * ell).rowwise() + centroid;
    }
  }
  // Translation null space: put the centroid back exactly where the start mesh had it.
  res.V.rowwise() += centroid - res.V.colwise().mean();
  res.final_energy = human_energy(res.V, topo, omega);

  if (opt.target_scale > 0) {
    const double current = opt.average_geodesic_distance(res.V, topo.faces());
    res.scale_factor = scale_about_centroid(res.V, current, opt.target_scale);
  }
  res.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::ostringstream msg;
  msg << "E_human " << res.initial_energy << " -> " << res.final_energy << " m², " << res.iterations
      << " L-BFGS iterations (" << res.evaluations << " evaluations), " << to_string(res.status);
  if (!res.message.empty()) msg << " (" << res.message << ")";
  res.message = msg.str();
  return res;
}

double RestrictionOptions::bound_for(Eigen::Index components) const {
  return bound > 0 ? bound : mahalanobis_bound(3.0, components);
}

RestrictionResult restrict_to_shape_space(
    const ShapeSpace& space, const LaplaceTopology& topo, const std::vector<Vertices>& frames,
    const std::function<double(const Vertices&, const Faces&)>& average_geodesic_distance,
    const RestrictionOptions& options) {
  if (frames.empty()) throw InvalidInput("restrict_to_shape_space: no frames");
  if (!average_geodesic_distance)
    throw InvalidInput("restrict_to_shape_space: average_geodesic_distance is not set");
  if (space.num_vertices() != topo.num_vertices())
    throw InvalidInput("restrict_to_shape_space: the shape space has " +
                       std::to_string(space.num_vertices()) + " vertices, the topology " +
                       std::to_string(topo.num_vertices()));
  const std::vector<Vertices>& delta = options.posture_offsets;
  if (!delta.empty() && delta.size() != frames.size())
    throw InvalidInput("restrict_to_shape_space: " + std::to_string(delta.size()) +
                       " posture offsets for " + std::to_string(frames.size()) + " frames");
  for (const Vertices& d : delta) {
    if (d.rows() != topo.num_vertices() || !d.allFinite())
      throw InvalidInput("restrict_to_shape_space: a posture offset is not #V finite rows");
  }
  RestrictionResult res;
  const size_t m = frames.size();
  // The frames are independent: with several, each runs on one core (the loops inside then run
  // serially), which uses the cores better than splitting each frame's loops; errors are
  // rethrown after the loop.
  std::vector<std::exception_ptr> errors(m);
  const auto each_frame = [&](const std::function<void(size_t)>& work) {
#pragma omp parallel for schedule(dynamic, 1) if (m > 1)
    for (size_t i = 0; i < m; ++i) {
      try {
        work(i);
      } catch (...) {
        errors[i] = std::current_exception();
      }
    }
    for (const std::exception_ptr& e : errors)
      if (e) std::rethrow_exception(e);
  };
  res.frame_scales.resize(m);
  res.projections.resize(m);
  each_frame([&](size_t i) {
    const Vertices& T = frames[i];
    res.frame_scales[i] = average_geodesic_distance(T, topo.faces());
    Vertices omega = laplace_coordinates(T, topo);
    if (!delta.empty()) omega -= delta[i];
    res.projections[i] = space.project(feature_vector(omega, res.frame_scales[i]));
  });
  res.mean = mean_of_projections(res.projections, options.confidence);
  res.z = bound_to_ellipsoid(res.mean, space.variances, options.bound_for(space.num_components()),
                             &res.bounded);
  Vertices omega;
  space.reconstruct(res.z, omega, res.scale);
  ReconstructionOptions ro = options.reconstruction;
  ro.target_scale = res.scale;
  ro.average_geodesic_distance = average_geodesic_distance;
  res.frames.resize(m);
  each_frame([&](size_t i) {
    res.frames[i] = reconstruct_from_coordinates(
        frames[i], topo, delta.empty() ? omega : Vertices(omega + delta[i]), ro);
  });
  return res;
}

Vertices posture_offsets(const Vertices& posed, const Vertices& rest, double scale,
                         const LaplaceTopology& topo) {
  if (posed.rows() != topo.num_vertices() || rest.rows() != topo.num_vertices())
    throw InvalidInput("posture_offsets: the meshes are not in the topology");
  if (!(scale > 0) || !std::isfinite(scale))
    throw InvalidInput("posture_offsets: the scale must be positive and finite");
  return laplace_coordinates(posed, topo) - scale * laplace_coordinates(rest, topo);
}

}  // namespace bodyshape
