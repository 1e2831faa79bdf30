#include "bodyshape/fit/shape_fit.h"

#include <LBFGS.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <functional>
#include <limits>
#include <sstream>

#include "bodyshape/core/error.h"
#include "bodyshape/mesh/topology.h"
#include "fit/vertex_kdtree.h"

namespace bodyshape {

namespace {

using Clock = std::chrono::steady_clock;
using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;
using Mat37 = Eigen::Matrix<double, 3, kShapeParamsPerVertex>;
using Vec7 = Eigen::Matrix<double, kShapeParamsPerVertex, 1>;
using Mat7 = Eigen::Matrix<double, kShapeParamsPerVertex, kShapeParamsPerVertex>;
constexpr int K = kShapeParamsPerVertex;

// Below this norm r/‖r‖ is undefined; the axis is then the paper's initial direction, held
// constant (zero derivative). fit_shape renormalises r to unit length after every solve (E_shape
// does not depend on ‖r‖), so only a pathological line-search trial point can get here.
constexpr double kMinAxisNorm = 1e-12;

Vec3 default_axis() {
  return Vec3::Ones().normalized();
}

Mat3 cross_matrix(const Vec3& a) {
  Mat3 m;
  m << 0, -a.z(), a.y(), a.z(), 0, -a.x(), -a.y(), a.x(), 0;
  return m;
}

// One vertex's map x_j = (t, r, α) ↦ p = v + R(r/‖r‖, α) t (Rodrigues), its Jacobian dp/dx_j
// (3×7) and the derivative P = d(r/‖r‖)/dr = (I − a aᵀ)/‖r‖ of the unit axis a.
struct VertexMap {
  Vec3 a;   // unit axis
  Mat3 P;   // da/dr
  Vec3 p;   // A_j v_j
  Mat37 J;  // dp/d(t, r, α), filled if requested
};

VertexMap vertex_map(const Vec3& v, const double* x, bool jacobian) {
  VertexMap m;
  const Vec3 t(x[0], x[1], x[2]);
  const Vec3 r(x[3], x[4], x[5]);
  const double alpha = x[6];
  const double rn = r.norm();
  const bool singular = !(rn >= kMinAxisNorm);
  m.a = singular ? default_axis() : Vec3(r / rn);
  m.P = singular ? Mat3::Zero() : Mat3((Mat3::Identity() - m.a * m.a.transpose()) / rn);
  const double c = std::cos(alpha), s = std::sin(alpha);
  const Vec3 axt = m.a.cross(t);
  const double at = m.a.dot(t);
  m.p = v + c * t + s * axt + (1 - c) * at * m.a;
  if (jacobian) {
    m.J.leftCols<3>() =
        c * Mat3::Identity() + s * cross_matrix(m.a) + (1 - c) * m.a * m.a.transpose();
    const Mat3 dp_da =
        -s * cross_matrix(t) + (1 - c) * (at * Mat3::Identity() + m.a * t.transpose());
    m.J.block<3, 3>(0, 3) = dp_da * m.P;
    m.J.col(6) = -s * t + c * axt + s * at * m.a;
  }
  return m;
}

Vec3 unit_axis(const double* x) {
  const Vec3 r(x[3], x[4], x[5]);
  const double rn = r.norm();
  return rn >= kMinAxisNorm ? Vec3(r / rn) : default_axis();
}

// r ← r/‖r‖ for every vertex: E_shape is invariant, and it keeps r away from the singularity
// and the solvers' steps well scaled.
void normalise_axes(Eigen::VectorXd& x) {
  const Eigen::Index n = x.size() / K;
  for (Eigen::Index j = 0; j < n; ++j) {
    Eigen::Map<Vec3> r(x.data() + K * j + 3);
    const double rn = r.norm();
    r = rn >= kMinAxisNorm ? Vec3(r / rn) : default_axis();
  }
}

// Per-vertex data + clothing energy of the vertex map m, with the residual e = p − q.
struct Fidelity {
  double data = 0, clothing = 0;
  Vec3 grad_p = Vec3::Zero();  // dE/dp
};

Fidelity fidelity(const Vec3& p, const ShapeCorrespondences& c, Eigen::Index j,
                  const ShapeWeights& w) {
  Fidelity f;
  if (!c.active[static_cast<size_t>(j)]) return f;
  const Vec3 e = p - c.target.row(j).transpose();
  const Vec3 n = c.normal.row(j).transpose();
  f.data = w.data * e.squaredNorm();
  f.grad_p = 2 * w.data * e;
  // ρ (paper §5.3): the distance along the scan's outer normal n(NN) to the tangent plane at NN,
  // counted only outside (nᵀe > 0). It penalises template vertices outside the scan, i.e. it
  // "encourages the template to stay within the volume of the observed scan" – the body is
  // under the clothes. Linear as in the paper.
  const double s = n.dot(e);
  if (s > 0) {
    f.clothing = w.clothing * s;
    f.grad_p += w.clothing * n;
  }
  return f;
}

double percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  const auto k = static_cast<size_t>(std::min<double>(double(v.size() - 1), q * double(v.size())));
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
  return v[k];
}

using fit_detail::VerticesAdaptor;
using Tree = fit_detail::VertexTree;

// ---------------------------------------------------------------------------------------------
// The solver of one ICP step (fixed correspondences, minimise_shape_energy).

// E_shape with every angle α_j = 0 (so A_j v_j = v_j + t_j) as a function of the translations t
// (3 #V) alone, and its gradient; the rotations' smoothness terms, constant then, are left out.
// Equal to shape_energy at x = (t, the start rotations), where they are 0.
double translation_energy(const Vertices& V, const ShapeNeighbourhoods& D,
                          const ShapeCorrespondences& c, const ShapeWeights& w,
                          const Eigen::VectorXd& t, Eigen::VectorXd& gradient) {
  const Eigen::Index n = V.rows();
  gradient.resize(3 * n);
  double e_fid = 0, e_smooth = 0;
#pragma omp parallel for schedule(static) reduction(+ : e_fid, e_smooth)
  for (Eigen::Index j = 0; j < n; ++j) {
    const size_t js = static_cast<size_t>(j);
    const Vec3 tj = t.segment<3>(3 * j);
    const Fidelity f = fidelity(V.row(j).transpose() + tj, c, j, w);
    e_fid += f.data + f.clothing;
    Vec3 gt = Vec3::Zero();
    double es = 0;
    for (int q = D.offset[js]; q < D.offset[js + 1]; ++q) {
      const Vec3 dt = tj - t.segment<3>(3 * D.index[size_t(q)]);
      const double wk = D.weight[size_t(q)];
      es += wk * dt.squaredNorm();
      gt += wk * dt;
    }
    e_smooth += w.smooth * es;
    gradient.segment<3>(3 * j) = f.grad_p + 4 * w.smooth * gt;
  }
  return e_fid + e_smooth;
}

// L-BFGS on `energy` (value and gradient at a point) from y, in the diagonal (Jacobi) change of
// variables y' = sc ⊙ y, with sc² ≈ the diagonal of the Hessian: the smoothness stiffness 4 ω_s
// Σ_k w_jk varies with the local mesh density, which leaves plain L-BFGS badly conditioned. Same
// energy, same minimiser; only the metric of the quasi-Newton steps changes. The clothing term
// is piecewise linear: a line search can fail at its kink, in which case the solve restarts from
// the best point (steepest descent), at most three times. y ends at the best point found.
int minimise_lbfgs(const std::function<double(const Eigen::VectorXd&, Eigen::VectorXd&)>& energy,
                   const Eigen::VectorXd& sc, Eigen::VectorXd& y, int max_iterations,
                   double tolerance) {
  int iterations = 0;
  Eigen::VectorXd x = y.cwiseProduct(sc);
  double best = std::numeric_limits<double>::infinity();
  Eigen::VectorXd best_x = x;
  Eigen::VectorXd xs(x.size());
  // LBFGS++'s energy test |f_prev − f| ≤ δ max(|f|, 1) is absolute below 1, and E_shape in m²
  // is far below 1: the objective is divided by the start energy, so δ is relative to it.
  Eigen::VectorXd g0;
  const double e0 = energy(y, g0);
  const double scale = e0 > 0 ? 1 / e0 : 1;
  auto f = [&](const Eigen::VectorXd& xv, Eigen::VectorXd& grad) {
    xs = xv.cwiseQuotient(sc);
    const double e = scale * energy(xs, grad);
    grad = grad.cwiseQuotient(sc) * scale;
    if (e < best) {
      best = e;
      best_x = xv;
    }
    return e;
  };
  LBFGSpp::LBFGSParam<double> param;
  // History 5, not 10: LBFGS++'s two-loop recursion is serial vector work over all
  // parameters, a third of an iteration at 10 (perf, full resolution); with the short solves
  // of an ICP step (max_solver_iterations) 5 pairs lose nothing (docs/RESULTS.md, "Design
  // decisions").
  param.m = 5;
  param.epsilon = 1e-10;
  param.epsilon_rel = 1e-7;
  param.past = 1;
  param.delta = tolerance;
  param.linesearch = LBFGSpp::LBFGS_LINESEARCH_BACKTRACKING_STRONG_WOLFE;
  param.max_linesearch = 30;
  // Backtracking strong Wolfe, as in reconstruct_from_coordinates (see there why not LBFGS++'s
  // Nocedal–Wright search).
  LBFGSpp::LBFGSSolver<double, LBFGSpp::LineSearchBacktracking> solver(param);
  int failures = 0;
  while (iterations < max_iterations) {
    param.max_iterations = max_iterations - iterations;
    const double before = best;
    double fx = 0;
    try {
      iterations += solver.minimize(f, x, fx);
      break;
    } catch (const std::exception&) {
      iterations += 1;
      x = best_x;
      if (!(best < before) || ++failures > 3) break;
    }
  }
  y = best_x.cwiseQuotient(sc);
  return iterations;
}

void validate(const Vertices& V, const Faces& F, const ShapeFitOptions& o) {
  if (V.rows() == 0) throw InvalidInput("shape fit: the template has no vertices");
  if (!V.allFinite()) throw InvalidInput("shape fit: the template has non-finite vertices");
  if (F.rows() == 0) throw InvalidInput("shape fit: the template has no faces");
  if (F.minCoeff() < 0 || F.maxCoeff() >= V.rows())
    throw InvalidInput("shape fit: a face index is outside the template's vertices");
  auto positive = [](double v, const char* name) {
    if (!(v > 0) || !std::isfinite(v))
      throw InvalidInput(std::string("shape fit: option ") + name + " must be positive");
  };
  auto non_negative = [](double v, const char* name) {
    if (!(v >= 0) || !std::isfinite(v))
      throw InvalidInput(std::string("shape fit: option ") + name + " must be non-negative");
  };
  non_negative(o.data_weight, "data_weight");
  non_negative(o.clothing_weight, "clothing_weight");
  positive(o.smooth_weight_start, "smooth_weight_start");
  non_negative(o.smooth_weight_min, "smooth_weight_min");
  positive(o.neighbourhood_factor, "neighbourhood_factor");
  non_negative(o.relative_tolerance, "relative_tolerance");
  non_negative(o.stage_tolerance, "stage_tolerance");
  if (!(o.smooth_weight_factor > 0 && o.smooth_weight_factor < 1))
    throw InvalidInput("shape fit: option smooth_weight_factor must be in (0, 1)");
  if (o.max_icp_iterations_per_stage < 1 || o.max_solver_iterations < 1)
    throw InvalidInput("shape fit: iteration limits must be at least 1");
}

}  // namespace

std::string ShapeFitResult::summary() const {
  std::ostringstream s;
  s << to_string(status) << " (" << stop_reason << "), " << stages.size() << " stages, "
    << icp_iterations << " ICP steps, " << iterations << " iterations, energy " << initial_energy
    << " -> " << final_energy << ", omega_smooth " << final_smooth_weight << ", distance mean "
    << mean_distance * 1000 << " mm p95 " << p95_distance * 1000 << " mm, " << seconds << " s";
  return s.str();
}

int minimise_shape_energy(const Vertices& V, const ShapeNeighbourhoods& D,
                          const ShapeCorrespondences& c, const ShapeWeights& w, Eigen::VectorXd& x,
                          bool rotations, int max_iterations, double tolerance) {
  const Eigen::Index n = V.rows();
  if (x.size() != K * n || c.target.rows() != n ||
      static_cast<Eigen::Index>(D.offset.size()) != n + 1)
    throw InvalidInput("minimise_shape_energy: sizes of template, parameters and pairs differ");
  for (Eigen::Index j = 0; !rotations && j < n; ++j)
    if (x[K * j + 6] != 0)
      throw InvalidInput("minimise_shape_energy: translations alone need every angle at 0");
  const int P = rotations ? K : 3;  // parameters per vertex in the solve
  Eigen::VectorXd sc(P * n);
  for (Eigen::Index j = 0; j < n; ++j) {
    const size_t js = static_cast<size_t>(j);
    double wsum = 0;
    for (int q = D.offset[js]; q < D.offset[js + 1]; ++q) wsum += D.weight[size_t(q)];
    const double smooth = 4 * w.smooth * wsum;
    const double data = c.active[js] ? 2 * w.data : 0;
    sc.segment<3>(P * j).setConstant(std::sqrt(smooth + data + 1e-12));
    if (rotations) sc.segment<4>(P * j + 3).setConstant(std::sqrt(smooth + 1e-12));
  }
  if (rotations) {
    return minimise_lbfgs(
        [&](const Eigen::VectorXd& y, Eigen::VectorXd& g) {
          return shape_energy(V, D, c, w, y, &g).total();
        },
        sc, x, max_iterations, tolerance);
  }
  Eigen::VectorXd t(3 * n);
  for (Eigen::Index j = 0; j < n; ++j) t.segment<3>(3 * j) = x.segment<3>(K * j);
  const int iterations =
      minimise_lbfgs([&](const Eigen::VectorXd& y,
                         Eigen::VectorXd& g) { return translation_energy(V, D, c, w, y, g); },
                     sc, t, max_iterations, tolerance);
  for (Eigen::Index j = 0; j < n; ++j) x.segment<3>(K * j) = t.segment<3>(3 * j);
  return iterations;
}

ShapeNeighbourhoods shape_neighbourhoods(const Vertices& V, double radius) {
  if (!(radius > 0)) throw InvalidInput("shape neighbourhoods: radius must be positive");
  VerticesAdaptor adaptor{&V};
  Tree tree(3, adaptor, nanoflann::KDTreeSingleIndexAdaptorParams(16));
  tree.buildIndex();
  const Eigen::Index n = V.rows();
  std::vector<std::vector<std::pair<int, double>>> found(static_cast<size_t>(n));
  const double r2 = radius * radius;
#pragma omp parallel for schedule(dynamic, 256)
  for (Eigen::Index j = 0; j < n; ++j) {
    const Vec3 p = V.row(j).transpose();
    nanoflann::SearchParams sp;
    sp.sorted = false;
    auto& f = found[static_cast<size_t>(j)];
    tree.radiusSearch(p.data(), r2, f, sp);
    std::sort(f.begin(), f.end());
  }
  ShapeNeighbourhoods D;
  D.radius = radius;
  D.offset.assign(static_cast<size_t>(n) + 1, 0);
  for (Eigen::Index j = 0; j < n; ++j) {
    for (const auto& [k, d2] : found[static_cast<size_t>(j)]) {
      // Strictly inside the sphere and not j itself (the weight 1 − d²/r² is 0 on the sphere).
      if (k == j || d2 >= r2) continue;
      D.index.push_back(k);
      D.weight.push_back(1 - d2 / r2);
    }
    D.offset[static_cast<size_t>(j) + 1] = static_cast<int>(D.index.size());
  }
  return D;
}

ShapeNeighbourhoods shape_neighbourhoods_local(const Vertices& V, const Faces& F, double factor) {
  if (!(factor > 0)) throw InvalidInput("shape neighbourhoods: factor must be positive");
  const Eigen::Index n = V.rows();
  // d_j = factor × the mean length of the edges at v_j.
  Eigen::VectorXd sum = Eigen::VectorXd::Zero(n), cnt = Eigen::VectorXd::Zero(n);
  const auto E = edges(F);
  for (Eigen::Index e = 0; e < E.rows(); ++e) {
    const double len = (V.row(E(e, 0)) - V.row(E(e, 1))).norm();
    for (int i = 0; i < 2; ++i) {
      sum[E(e, i)] += len;
      cnt[E(e, i)] += 1;
    }
  }
  Eigen::VectorXd dj(n);
  for (Eigen::Index j = 0; j < n; ++j) dj[j] = cnt[j] > 0 ? factor * sum[j] / cnt[j] : 0;
  VerticesAdaptor adaptor{&V};
  Tree tree(3, adaptor, nanoflann::KDTreeSingleIndexAdaptorParams(16));
  tree.buildIndex();
  std::vector<std::vector<std::pair<int, double>>> found(static_cast<size_t>(n));
#pragma omp parallel for schedule(dynamic, 256)
  for (Eigen::Index j = 0; j < n; ++j) {
    if (!(dj[j] > 0)) continue;
    const Vec3 p = V.row(j).transpose();
    nanoflann::SearchParams sp;
    sp.sorted = false;
    auto& f = found[static_cast<size_t>(j)];
    tree.radiusSearch(p.data(), dj[j] * dj[j], f, sp);
    std::sort(f.begin(), f.end());
  }
  ShapeNeighbourhoods D;
  D.radius = factor * mean_edge_length(V, F);
  D.offset.assign(static_cast<size_t>(n) + 1, 0);
  for (Eigen::Index j = 0; j < n; ++j) {
    for (const auto& [k, d2] : found[static_cast<size_t>(j)]) {
      // Pair radius min(d_j, d_k): symmetric, so D stays a symmetric graph.
      const double r = std::min(dj[j], dj[k]);
      if (k == j || d2 >= r * r) continue;
      D.index.push_back(k);
      D.weight.push_back(1 - d2 / (r * r));
    }
    D.offset[static_cast<size_t>(j) + 1] = static_cast<int>(D.index.size());
  }
  return D;
}

ShapeCorrespondences shape_correspondences(const Vertices& deformed, const Faces& F,
                                           const ScanIndex& scan, double max_normal_angle) {
  const Eigen::Index n = deformed.rows();
  ShapeCorrespondences c;
  c.target.resize(n, 3);
  c.normal.resize(n, 3);
  c.active.assign(static_cast<size_t>(n), 0);
  const Normals N = vertex_normals(deformed, F);
  const double cos_max = std::cos(max_normal_angle);
#pragma omp parallel for schedule(static)
  for (Eigen::Index j = 0; j < n; ++j) {
    const int k = scan.nearest(deformed.row(j).transpose());
    c.target.row(j) = scan.V().row(k);
    c.normal.row(j) = scan.N().row(k);
    // The normal-compatibility test of paper §5.3 (isolated template vertices, which have no
    // normal, are never matched).
    const double nn = N.row(j).squaredNorm();
    c.active[static_cast<size_t>(j)] = nn > 0 && N.row(j).dot(scan.N().row(k)) >= cos_max - 1e-12;
  }
  return c;
}

Eigen::VectorXd initial_shape_parameters(Eigen::Index num_vertices) {
  Eigen::VectorXd x = Eigen::VectorXd::Zero(K * num_vertices);
  const Vec3 a = default_axis();
  for (Eigen::Index j = 0; j < num_vertices; ++j) x.segment<3>(K * j + 3) = a;
  return x;
}

Vertices deformed_vertices(const Vertices& V, const Eigen::VectorXd& x) {
  if (x.size() != K * V.rows()) throw InvalidInput("deformed_vertices: parameter size mismatch");
  Vertices out(V.rows(), 3);
#pragma omp parallel for schedule(static)
  for (Eigen::Index j = 0; j < V.rows(); ++j) {
    out.row(j) = vertex_map(V.row(j).transpose(), x.data() + K * j, false).p.transpose();
  }
  return out;
}

ShapeEnergy shape_energy(const Vertices& V, const ShapeNeighbourhoods& D,
                         const ShapeCorrespondences& c, const ShapeWeights& w,
                         const Eigen::VectorXd& x, Eigen::VectorXd* gradient) {
  const Eigen::Index n = V.rows();
  if (x.size() != K * n || c.target.rows() != n || c.normal.rows() != n ||
      static_cast<Eigen::Index>(c.active.size()) != n ||
      static_cast<Eigen::Index>(D.offset.size()) != n + 1) {
    throw InvalidInput("shape_energy: sizes of template, parameters and correspondences differ");
  }
  std::vector<Vec3> axis(static_cast<size_t>(n));
#pragma omp parallel for schedule(static)
  for (Eigen::Index j = 0; j < n; ++j) axis[static_cast<size_t>(j)] = unit_axis(x.data() + K * j);
  if (gradient) gradient->resize(x.size());
  double e_data = 0, e_cloth = 0, e_smooth = 0;
  // E_smooth = ω_s Σ_j Σ_{k∈D_j} w_jk (‖t_j − t_k‖² + ‖a_j − a_k‖² + (α_j − α_k)²), a_j =
  // r_j/‖r_j‖. D is symmetric, so each pair appears twice and ∂/∂x_j = 2 ω_s Σ_{k∈D_j} w_jk
  // ∂f_jk/∂x_j: the loop over j gathers without write conflicts.
#pragma omp parallel for schedule(static) reduction(+ : e_data, e_cloth, e_smooth)
  for (Eigen::Index j = 0; j < n; ++j) {
    const size_t js = static_cast<size_t>(j);
    const double* xj = x.data() + K * j;
    const VertexMap m = vertex_map(V.row(j).transpose(), xj, gradient != nullptr);
    const Fidelity f = fidelity(m.p, c, j, w);
    e_data += f.data;
    e_cloth += f.clothing;
    const Vec3 tj(xj[0], xj[1], xj[2]);
    Vec3 gt = Vec3::Zero(), ga = Vec3::Zero();
    double galpha = 0, es = 0;
    for (int q = D.offset[js]; q < D.offset[js + 1]; ++q) {
      const int k = D.index[size_t(q)];
      const double wk = D.weight[size_t(q)];
      const double* xk = x.data() + K * k;
      const Vec3 dt = tj - Vec3(xk[0], xk[1], xk[2]);
      const Vec3 da = m.a - axis[size_t(k)];
      const double dalpha = xj[6] - xk[6];
      es += wk * (dt.squaredNorm() + da.squaredNorm() + dalpha * dalpha);
      gt += wk * dt;
      ga += wk * da;
      galpha += wk * dalpha;
    }
    e_smooth += w.smooth * es;
    if (gradient) {
      Vec7 g = m.J.transpose() * f.grad_p;
      g.head<3>() += 4 * w.smooth * gt;
      g.segment<3>(3) += 4 * w.smooth * m.P.transpose() * ga;
      g[6] += 4 * w.smooth * galpha;
      gradient->segment<K>(K * j) = g;
    }
  }
  return {e_data, e_cloth, e_smooth};
}

ShapeFitResult fit_shape(const Vertices& posed_template, const Faces& F, const ScanIndex& scan,
                         const ShapeFitOptions& options) {
  const auto t0 = Clock::now();
  validate(posed_template, F, options);
  const Vertices& V = posed_template;
  const Eigen::Index n = V.rows();
  // d = twice the mean edge length of T; D_j on the posed template (paper §5.3).
  const ShapeNeighbourhoods D =
      options.local_neighbourhoods
          ? shape_neighbourhoods_local(V, F, options.neighbourhood_factor)
          : shape_neighbourhoods(V, options.neighbourhood_factor * mean_edge_length(V, F));

  Eigen::VectorXd x = initial_shape_parameters(n);
  ShapeWeights w;
  w.data = options.data_weight;
  w.clothing = options.clothing_weight;
  w.smooth = options.smooth_weight_start;

  ShapeFitResult result;
  result.status = SolverStatus::kConverged;
  const double tol = 1e-6;  // relative energy decrease that ends one solve
  auto rel_change = [](double before, double after) {
    return before > 0 ? std::abs(before - after) / before : 0.0;
  };
  // The schedule (paper §5.3). "Whenever the energy does not change much" is read as: at fixed
  // ω_smooth, ICP steps (re-find NN, solve) run until one changes E_shape by less than
  // stage_tolerance; then ω_smooth is halved. The paper's stop test compares E^(t−1) and E^(t)
  // of successive stages (each at the end of its stage, with its own ω_smooth): when relaxing
  // the smoothness no longer changes the energy, or ω_smooth < 0.1, the fit stops.
  double previous_stage_energy = -1;
  for (int stage = 0;; ++stage) {
    ShapeFitStage st;
    st.smooth_weight = w.smooth;
    double previous = -1;
    bool failed = false;
    for (int icp = 0; icp < options.max_icp_iterations_per_stage; ++icp) {
      const ShapeCorrespondences c =
          shape_correspondences(deformed_vertices(V, x), F, scan, options.max_normal_angle);
      const double before = shape_energy(V, D, c, w, x).total();
      if (icp == 0) st.start_energy = before;
      if (stage == 0 && icp == 0) result.initial_energy = before;
      const int iterations = minimise_shape_energy(V, D, c, w, x, options.rotations,
                                                   options.max_solver_iterations, tol);
      normalise_axes(x);
      const double after = shape_energy(V, D, c, w, x).total();
      ++st.icp_iterations;
      st.solver_iterations += iterations;
      st.end_energy = after;
      if (!std::isfinite(after)) {
        failed = true;
        break;
      }
      if (previous >= 0 && rel_change(previous, after) < options.stage_tolerance) break;
      previous = after;
    }
    result.stages.push_back(st);
    result.iterations += st.solver_iterations;
    result.icp_iterations += st.icp_iterations;
    result.final_energy = st.end_energy;
    result.final_smooth_weight = w.smooth;
    if (options.progress) options.progress(stage, st.end_energy);
    if (failed) {
      result.status = SolverStatus::kFailed;
      result.stop_reason = "non-finite energy";
      break;
    }
    if (previous_stage_energy >= 0 &&
        rel_change(previous_stage_energy, st.end_energy) < options.relative_tolerance) {
      result.stop_reason = "relative energy change below tolerance";
      break;
    }
    previous_stage_energy = st.end_energy;
    w.smooth *= options.smooth_weight_factor;
    if (w.smooth < options.smooth_weight_min) {
      result.stop_reason = "omega_smooth below minimum";
      break;
    }
  }

  result.V = deformed_vertices(V, x);
  result.translation.resize(n, 3);
  result.axis.resize(n, 3);
  result.angle.resize(n);
  for (Eigen::Index j = 0; j < n; ++j) {
    result.translation.row(j) = x.segment<3>(K * j).transpose();
    result.axis.row(j) = x.segment<3>(K * j + 3).transpose();
    result.angle[j] = x[K * j + 6];
  }
  std::vector<double> dist(static_cast<size_t>(n));
#pragma omp parallel for schedule(static)
  for (Eigen::Index j = 0; j < n; ++j) {
    double d2 = 0;
    scan.nearest(result.V.row(j).transpose(), &d2);
    dist[static_cast<size_t>(j)] = std::sqrt(d2);
  }
  double sum = 0;
  for (double v : dist) sum += v;
  result.mean_distance = sum / static_cast<double>(n);
  result.p95_distance = percentile(dist, 0.95);
  result.seconds = std::chrono::duration<double>(Clock::now() - t0).count();
  return result;
}

}  // namespace bodyshape
