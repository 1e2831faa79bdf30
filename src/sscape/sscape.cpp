#include "bodyshape/sscape/sscape.h"

#include <Eigen/Cholesky>
#include <Eigen/Geometry>
#include <Eigen/SVD>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <sstream>

#include "bodyshape/core/error.h"
#include "bodyshape/fit/scan_index.h"
#include "bodyshape/mesh/topology.h"

namespace bodyshape {

namespace {

using Clock = std::chrono::steady_clock;

Eigen::VectorXd flatten(const Vertices& V) {
  return Eigen::Map<const Eigen::VectorXd>(V.data(), V.size());
}

Vertices transformed(const Vertices& V, const Eigen::Affine3d& T) {
  return (V * T.linear().transpose()).rowwise() + T.translation().transpose();
}

// Scaling about a point: the folding of the root scale into the body (SscapeFitResult).
Vertices scaled_about(const Vertices& V, const Eigen::RowVector3d& center, double s) {
  return (s * (V.rowwise() - center)).rowwise() + center;
}

// Model-to-scan nearest-neighbour pairs of one frame (E_nn's correspondences, paper §5.2):
// every model vertex to its nearest scan vertex, pairs whose normals differ by more than the
// maximum angle dropped, as the main method does (DESIGN §6).
struct Pairs {
  std::vector<int> vertices;
  Vertices targets;
  double sum_distance = 0;
  double mean() const {
    return vertices.empty() ? 0.0 : sum_distance / static_cast<double>(vertices.size());
  }
};

Pairs find_pairs(const Vertices& posed, const Faces& F, const ScanIndex& scan, double cos_max) {
  const Normals N = vertex_normals(posed, F);
  std::vector<int> nn(static_cast<size_t>(posed.rows()));
  std::vector<double> d2(nn.size());
#pragma omp parallel for schedule(static)
  for (Eigen::Index j = 0; j < posed.rows(); ++j) {
    nn[static_cast<size_t>(j)] =
        scan.nearest(posed.row(j).transpose(), &d2[static_cast<size_t>(j)]);
  }
  Pairs p;
  p.vertices.reserve(nn.size());
  for (Eigen::Index j = 0; j < posed.rows(); ++j) {
    if (N.row(j).dot(scan.N().row(nn[static_cast<size_t>(j)])) >= cos_max) {
      p.vertices.push_back(static_cast<int>(j));
      p.sum_distance += std::sqrt(d2[static_cast<size_t>(j)]);
    }
  }
  p.targets.resize(static_cast<Eigen::Index>(p.vertices.size()), 3);
  for (size_t i = 0; i < p.vertices.size(); ++i) {
    p.targets.row(static_cast<Eigen::Index>(i)) =
        scan.V().row(nn[static_cast<size_t>(p.vertices[i])]);
  }
  return p;
}

}  // namespace

// --- training ---

Eigen::Affine3d rigid_alignment(const Vertices& source, const Vertices& target) {
  if (source.rows() != target.rows() || source.rows() == 0) {
    throw InvalidInput("rigid alignment: " + std::to_string(source.rows()) + " and " +
                       std::to_string(target.rows()) + " points");
  }
  Eigen::Affine3d T;
  T.matrix() = Eigen::umeyama(source.transpose(), target.transpose(), false);
  return T;
}

SscapeModel train_sscape(const std::vector<Vertices>& meshes, const Faces& F,
                         const SkinWeights& weights,
                         const std::array<int, kNumLandmarks>& landmark_vertex,
                         const JointRegressor& regressor, const SscapeTrainOptions& o) {
  if (meshes.size() < 2) {
    throw InvalidInput("S-SCAPE training: need at least 2 standard-posture meshes, got " +
                       std::to_string(meshes.size()));
  }
  if (!(o.variance_kept > 0 && o.variance_kept <= 1)) {
    throw InvalidInput("S-SCAPE training: variance_kept must be in (0, 1]");
  }
  const Eigen::Index nv = meshes[0].rows();
  for (size_t i = 0; i < meshes.size(); ++i) {
    if (meshes[i].rows() != nv) {
      throw InvalidInput("S-SCAPE training: mesh " + std::to_string(i) + " has " +
                         std::to_string(meshes[i].rows()) + " vertices, mesh 0 has " +
                         std::to_string(nv));
    }
    if (!meshes[i].allFinite()) {
      throw InvalidInput("S-SCAPE training: mesh " + std::to_string(i) +
                         " has non-finite vertices");
    }
  }

  // Generalised Procrustes (rotation + translation, see the header for why no scale): the
  // reference starts as the plain mean, so the model keeps the frame of the training data.
  std::vector<Vertices> aligned = meshes;
  Vertices mean_V = Vertices::Zero(nv, 3);
  for (const auto& m : meshes) mean_V += m;
  mean_V /= static_cast<double>(meshes.size());
  for (int it = 0; it < o.procrustes_iterations; ++it) {
    Vertices next = Vertices::Zero(nv, 3);
    for (size_t i = 0; i < meshes.size(); ++i) {
      aligned[i] = transformed(meshes[i], rigid_alignment(meshes[i], mean_V));
      next += aligned[i];
    }
    next /= static_cast<double>(meshes.size());
    const double moved = std::sqrt((next - mean_V).squaredNorm() / static_cast<double>(nv));
    mean_V = next;
    if (moved < o.procrustes_tolerance) break;
  }

  SscapeModel m;
  m.num_samples = static_cast<int>(meshes.size());
  m.mean = flatten(mean_V);
  Eigen::MatrixXd X(3 * nv, static_cast<Eigen::Index>(meshes.size()));
  for (size_t i = 0; i < meshes.size(); ++i) {
    X.col(static_cast<Eigen::Index>(i)) = flatten(aligned[i]) - m.mean;
  }
  // Thin SVD of the centred data: X = U S Vᵀ, sample variances S²/(n − 1).
  Eigen::BDCSVD<Eigen::MatrixXd> svd(X, Eigen::ComputeThinU);
  const Eigen::VectorXd var =
      svd.singularValues().array().square() / static_cast<double>(meshes.size() - 1);
  m.total_variance = var.sum();
  Eigen::Index keep = 0;
  double acc = 0;
  while (keep < var.size() && acc < o.variance_kept * m.total_variance) acc += var(keep++);
  // Components of (numerically) zero variance carry no shape and would make the ±3σ box empty.
  while (keep > 0 && var(keep - 1) <= 1e-14 * m.total_variance) --keep;
  m.components = svd.matrixU().leftCols(keep);
  m.variances = var.head(keep);

  m.rigged.V = mean_V;
  m.rigged.F = F;
  m.rigged.weights = weights;
  m.rigged.landmark_vertex = landmark_vertex;
  m.joint_regressor = regressor;
  if (regressor.weights.cols() != nv || regressor.weights.rows() != kNumJoints) {
    throw InvalidInput("S-SCAPE training: the joint regressor is " +
                       std::to_string(regressor.weights.rows()) + " × " +
                       std::to_string(regressor.weights.cols()) + ", meshes have " +
                       std::to_string(nv) + " vertices");
  }
  m.rigged.skeleton = regressor.apply(mean_V);
  m.validate();
  return m;
}

// --- the shape step's building blocks ---

int solve_box_qp(const Eigen::MatrixXd& H, const Eigen::VectorXd& b, const Eigen::VectorXd& lo,
                 const Eigen::VectorXd& hi, Eigen::VectorXd& x) {
  const Eigen::Index n = b.size();
  if (H.rows() != n || H.cols() != n || lo.size() != n || hi.size() != n || x.size() != n) {
    throw InvalidInput("box QP: inconsistent sizes");
  }
  if ((lo.array() > hi.array()).any()) throw InvalidInput("box QP: empty box");
  x = x.cwiseMax(lo).cwiseMin(hi);
  // 0 = free, −1 at the lower bound, +1 at the upper bound.
  std::vector<int> state(static_cast<size_t>(n), 0);
  for (Eigen::Index i = 0; i < n; ++i) {
    if (x(i) <= lo(i)) state[static_cast<size_t>(i)] = -1;
    if (x(i) >= hi(i)) state[static_cast<size_t>(i)] = lo(i) == hi(i) ? -1 : 1;
  }
  const double scale = std::max({1.0, b.cwiseAbs().maxCoeff(), H.cwiseAbs().maxCoeff()});
  const double kkt_tol = 1e-12 * scale;
  int changes = 0;
  // Each pass either reaches the minimiser on the current free set or fixes one more variable;
  // the objective decreases strictly between releases, so no active set repeats (finite).
  const int max_passes = 100 + 10 * static_cast<int>(n);
  for (int pass = 0; pass < max_passes; ++pass) {
    std::vector<Eigen::Index> fr;
    for (Eigen::Index i = 0; i < n; ++i) {
      if (state[static_cast<size_t>(i)] == 0) fr.push_back(i);
    }
    const auto nf = static_cast<Eigen::Index>(fr.size());
    bool moved_to_minimiser = true;
    if (nf > 0) {
      // Minimiser over the free variables with the bound ones fixed:
      // H_FF y = b_F − H_FB x_B, i.e. y = x_F − H_FF⁻¹ g_F with g = H x − b.
      const Eigen::VectorXd g = H * x - b;
      Eigen::MatrixXd Hf(nf, nf);
      Eigen::VectorXd gf(nf), xf(nf);
      for (Eigen::Index a = 0; a < nf; ++a) {
        gf(a) = g(fr[static_cast<size_t>(a)]);
        xf(a) = x(fr[static_cast<size_t>(a)]);
        for (Eigen::Index c = 0; c < nf; ++c) {
          Hf(a, c) = H(fr[static_cast<size_t>(a)], fr[static_cast<size_t>(c)]);
        }
      }
      const Eigen::VectorXd y = xf - Hf.ldlt().solve(gf);
      // Longest step towards y that stays in the box; the first variable to hit a bound is fixed.
      double alpha = 1.0;
      Eigen::Index block = -1;
      int block_side = 0;
      for (Eigen::Index a = 0; a < nf; ++a) {
        const Eigen::Index i = fr[static_cast<size_t>(a)];
        const double d = y(a) - xf(a);
        if (d < 0 && y(a) < lo(i)) {
          const double t = (lo(i) - xf(a)) / d;
          if (t < alpha) alpha = t, block = i, block_side = -1;
        } else if (d > 0 && y(a) > hi(i)) {
          const double t = (hi(i) - xf(a)) / d;
          if (t < alpha) alpha = t, block = i, block_side = 1;
        }
      }
      alpha = std::max(alpha, 0.0);
      for (Eigen::Index a = 0; a < nf; ++a) {
        const Eigen::Index i = fr[static_cast<size_t>(a)];
        x(i) = std::clamp(xf(a) + alpha * (y(a) - xf(a)), lo(i), hi(i));
      }
      if (block >= 0) {
        x(block) = block_side < 0 ? lo(block) : hi(block);
        state[static_cast<size_t>(block)] = block_side;
        ++changes;
        moved_to_minimiser = false;
      }
    }
    if (!moved_to_minimiser) continue;
    // KKT on the bound variables: at the lower bound the gradient must be ≥ 0, at the upper
    // ≤ 0; release the one that violates most.
    const Eigen::VectorXd g = H * x - b;
    Eigen::Index worst = -1;
    double violation = kkt_tol;
    for (Eigen::Index i = 0; i < n; ++i) {
      const int s = state[static_cast<size_t>(i)];
      if (lo(i) == hi(i)) continue;
      const double v = s < 0 ? -g(i) : s > 0 ? g(i) : 0.0;
      if (v > violation) violation = v, worst = i;
    }
    if (worst < 0) return changes;
    state[static_cast<size_t>(worst)] = 0;
    ++changes;
  }
  return changes;
}

SscapeLinearization linearize_posed(const SscapeModel& model, const Posture& posture,
                                    const std::vector<int>& vertices) {
  const Eigen::Index nc = model.components.cols();
  const Eigen::Index nv = model.rigged.V.rows();
  const Skeleton J0 = model.joint_regressor.apply(model.rigged.V);  // joints of μ
  const BoneTransforms B0 = bone_transforms(J0, posture);
  // G_k = ∂τ_k/∂vec(J): bone translations are affine in the joints for fixed rotations
  // (B_root = T(hips + t) s R_0 T(−hips), B_k = B_parent T(h_k) R_k T(−h_k)), so a unit step
  // per joint coordinate gives the derivative exactly (up to rounding).
  constexpr int kJ = 3 * kNumJoints;
  std::array<Eigen::Matrix<double, 3, kJ>, kNumBones> G;
  for (int q = 0; q < kJ; ++q) {
    Skeleton Jq = J0;
    Jq.joints(q / 3, q % 3) += 1.0;
    const BoneTransforms Bq = bone_transforms(Jq, posture);
    for (int k = 0; k < kNumBones; ++k) {
      G[static_cast<size_t>(k)].col(q) =
          Bq[static_cast<size_t>(k)].translation() - B0[static_cast<size_t>(k)].translation();
    }
  }
  // ∂vec(J)/∂c = R U: row 3·joint + d of it is Σ_v R(joint, v) U(3v + d, :).
  Eigen::MatrixXd RU = Eigen::MatrixXd::Zero(kJ, nc);
  const auto& R = model.joint_regressor.weights;
  for (int j = 0; j < kNumJoints; ++j) {
    for (Eigen::SparseMatrix<double, Eigen::RowMajor>::InnerIterator it(R, j); it; ++it) {
      for (int d = 0; d < 3; ++d) {
        RU.row(3 * j + d) += it.value() * model.components.row(3 * it.col() + d);
      }
    }
  }
  std::array<Eigen::Matrix<double, 3, Eigen::Dynamic>, kNumBones> GRU;
  for (int k = 0; k < kNumBones; ++k) GRU[static_cast<size_t>(k)] = G[static_cast<size_t>(k)] * RU;

  SscapeLinearization lin;
  const auto n = static_cast<Eigen::Index>(vertices.size());
  lin.offset.resize(3 * n);
  lin.jacobian.resize(3 * n, nc);
#pragma omp parallel for schedule(static) if (n > 2000)
  for (Eigen::Index i = 0; i < n; ++i) {
    const int v = vertices[static_cast<size_t>(i)];
    if (v < 0 || v >= nv) continue;  // checked below (no throwing inside the parallel loop)
    const Eigen::Vector3d mu = model.rigged.V.row(v).transpose();
    Eigen::Matrix3d M = Eigen::Matrix3d::Zero();
    Eigen::Vector3d off = Eigen::Vector3d::Zero();
    Eigen::Matrix<double, 3, Eigen::Dynamic> A = Eigen::MatrixXd::Zero(3, nc);
    for (SkinWeights::InnerIterator it(model.rigged.weights, v); it; ++it) {
      const auto k = static_cast<size_t>(it.col());
      M += it.value() * B0[k].linear();
      off += it.value() * (B0[k] * mu);
      A += it.value() * GRU[k];
    }
    A += M * model.components.middleRows(3 * v, 3);
    lin.offset.segment<3>(3 * i) = off;
    lin.jacobian.middleRows(3 * i, 3) = A;
  }
  for (int v : vertices) {
    if (v < 0 || v >= nv) throw InvalidInput("S-SCAPE linearisation: vertex index out of range");
  }
  return lin;
}

// --- fitting ---

namespace {

struct FramePairs {
  Pairs pairs;
  SscapeLinearization lin;                                      // ∂posed/∂c at the pairs
  Eigen::Matrix<double, Eigen::Dynamic, kNumPostureParams> jp;  // ∂posed/∂posture
  Eigen::VectorXd target;
};

double pair_energy(const SscapeModel& model, const std::vector<FramePairs>& fp,
                   const std::vector<Posture>& postures, const Eigen::VectorXd& c) {
  const RiggedTemplate T = model.rigged_shape(c);
  double e = 0;
  for (size_t i = 0; i < fp.size(); ++i) {
    const Vertices P = pose_template(T, postures[i]);
    const auto& v = fp[i].pairs.vertices;
    for (size_t k = 0; k < v.size(); ++k) {
      e += (P.row(v[k]) - fp[i].pairs.targets.row(static_cast<Eigen::Index>(k))).squaredNorm();
    }
  }
  return e;
}

// One shape step (see fit_sscape): returns false if no frame has correspondences.
bool shape_step(const SscapeModel& model, const std::vector<ScanIndex>& scans,
                const SscapeFitOptions& o, const Eigen::VectorXd& sigma, const Eigen::VectorXd& lo,
                const Eigen::VectorXd& hi, const RiggedTemplate& T, std::vector<Posture>& postures,
                Eigen::VectorXd& z) {
  const size_t nf = scans.size();
  const Eigen::Index nc = z.size();
  const double cos_max = std::cos(o.max_normal_angle);
  std::vector<FramePairs> fp(nf);
  Eigen::Index total = 0;
  for (size_t i = 0; i < nf; ++i) {
    fp[i].pairs = find_pairs(pose_template(T, postures[i]), T.F, scans[i], cos_max);
    const auto& v = fp[i].pairs.vertices;
    const auto n = static_cast<Eigen::Index>(v.size());
    total += n;
    if (n == 0) continue;
    fp[i].lin = linearize_posed(model, postures[i], v);
    fp[i].target = Eigen::Map<const Eigen::VectorXd>(fp[i].pairs.targets.data(), 3 * n);
    const PostureDerivatives d = bone_transforms_with_jacobian(T.skeleton, postures[i]);
    fp[i].jp.resize(3 * n, kNumPostureParams);
#pragma omp parallel for schedule(static) if (n > 2000)
    for (Eigen::Index k = 0; k < n; ++k) {
      PointJacobian J;
      const int j = v[static_cast<size_t>(k)];
      skinned_point_jacobian(d, T.weights, j, T.V.row(j).transpose(), J);
      fp[i].jp.middleRows(3 * k, 3) = J;
    }
  }
  if (total == 0) return false;
  const Eigen::VectorXd c = sigma.cwiseProduct(z);
  // Unknowns: [z (whitened coefficients, absolute), δp_1 .. δp_nf (posture corrections)].
  const Eigen::Index np = kNumPostureParams * static_cast<Eigen::Index>(nf);
  const Eigen::Index nx = nc + np;
  Eigen::MatrixXd H = Eigen::MatrixXd::Zero(nx, nx);
  Eigen::VectorXd b = Eigen::VectorXd::Zero(nx);
  for (size_t i = 0; i < nf; ++i) {
    if (fp[i].pairs.vertices.empty()) continue;
    // posed ≈ offset + A z + Jp δp, offset + A z at the current z is the current posed body.
    const Eigen::MatrixXd A = fp[i].lin.jacobian * sigma.asDiagonal();
    const Eigen::VectorXd rhs = fp[i].target - fp[i].lin.offset;
    const Eigen::Index off = nc + kNumPostureParams * static_cast<Eigen::Index>(i);
    H.topLeftCorner(nc, nc) += A.transpose() * A;
    const Eigen::MatrixXd AtJ = A.transpose() * fp[i].jp;
    H.block(0, off, nc, kNumPostureParams) += AtJ;
    H.block(off, 0, kNumPostureParams, nc) += AtJ.transpose();
    H.block(off, off, kNumPostureParams, kNumPostureParams) += fp[i].jp.transpose() * fp[i].jp;
    b.head(nc) += A.transpose() * rhs;
    b.segment(off, kNumPostureParams) += fp[i].jp.transpose() * rhs;
  }
  // Damping of the posture corrections (Levenberg's, relative to their diagonal), and a tiny
  // ridge on z in case a component is unseen by the correspondences.
  for (Eigen::Index k = nc; k < nx; ++k) H(k, k) += 1e-3 * H(k, k) + 1e-12;
  const double ridge = 1e-12 * std::max(H.topLeftCorner(nc, nc).trace() / double(nc), 1e-30);
  for (Eigen::Index k = 0; k < nc; ++k) H(k, k) += ridge;
  Eigen::VectorXd x = Eigen::VectorXd::Zero(nx);
  x.head(nc) = z;
  Eigen::VectorXd xlo = Eigen::VectorXd::Constant(nx, -std::numeric_limits<double>::infinity());
  Eigen::VectorXd xhi = Eigen::VectorXd::Constant(nx, std::numeric_limits<double>::infinity());
  xlo.head(nc) = lo;
  xhi.head(nc) = hi;
  solve_box_qp(H, b, xlo, xhi, x);
  std::vector<Posture> joint_postures(nf);
  for (size_t i = 0; i < nf; ++i) {
    joint_postures[i] = from_vector(
        to_vector(postures[i]) +
        x.segment(nc + kNumPostureParams * static_cast<Eigen::Index>(i), kNumPostureParams));
  }
  const double e0 = pair_energy(model, fp, postures, c);
  const Eigen::VectorXd zj = x.head(nc);
  const double ej = pair_energy(model, fp, joint_postures, sigma.cwiseProduct(zj));
  if (ej < e0) {
    postures = joint_postures;
    z = zj;
    return true;
  }
  // Fallback: the shape alone, exact for the fixed postures (cannot raise the energy).
  Eigen::VectorXd zs = z;
  const Eigen::MatrixXd Hs = H.topLeftCorner(nc, nc);
  solve_box_qp(Hs, b.head(nc), lo, hi, zs);
  z = zs;
  return true;
}

}  // namespace

std::string SscapeFitResult::summary() const {
  std::ostringstream s;
  s << to_string(status) << ", " << alternations << " alternations, " << coefficients.size()
    << " coefficients (" << coefficients_at_bound << " at the bound), mean distance";
  for (double d : mean_distance) s << " " << d * 1000;
  s << " mm, " << seconds << " s";
  return s.str();
}

SscapeFitResult fit_sscape(const SscapeModel& model, const std::vector<Mesh>& frames,
                           const std::vector<LandmarkPositions>& landmarks,
                           const SscapeFitOptions& o) {
  const auto t0 = Clock::now();
  if (frames.empty()) throw InvalidInput("S-SCAPE fit: no frames");
  if (frames.size() != landmarks.size()) {
    throw InvalidInput("S-SCAPE fit: " + std::to_string(frames.size()) + " frames but " +
                       std::to_string(landmarks.size()) + " landmark sets");
  }
  if (!(o.bound > 0)) throw InvalidInput("S-SCAPE fit: bound must be positive");
  model.validate();
  const size_t nf = frames.size();
  const Eigen::Index nc = model.num_components();
  const double cos_max = std::cos(o.max_normal_angle);
  std::vector<ScanIndex> scans;
  scans.reserve(nf);
  for (const Mesh& f : frames) scans.emplace_back(f);

  SscapeFitResult r;
  r.coefficients = Eigen::VectorXd::Zero(nc);
  r.postures.resize(nf);
  r.mean_distance.assign(nf, 0.0);
  // Landmarks first (paper §5.2, DESIGN §6): closed-form similarity, then E_lnd, on the mean.
  RiggedTemplate T = model.rigged_shape(r.coefficients);
  for (size_t i = 0; i < nf; ++i) {
    const Posture init = initial_posture_from_landmarks(T, landmarks[i]);
    r.postures[i] = fit_posture_to_landmarks(T, landmarks[i], init, o.landmark_posture).posture;
  }

  // The shape step works in whitened coordinates z = c / σ, where the box is ±bound.
  const Eigen::VectorXd sigma = model.variances.cwiseSqrt();
  const Eigen::VectorXd lo = Eigen::VectorXd::Constant(nc, -o.bound);
  const Eigen::VectorXd hi = Eigen::VectorXd::Constant(nc, o.bound);
  Eigen::VectorXd z = Eigen::VectorXd::Zero(nc);
  double prev = -1;
  r.status = SolverStatus::kMaxIterations;
  for (int a = 0; a < o.max_alternations; ++a) {
    r.alternations = a + 1;
    // Posture: E_nn per frame with the shape fixed.
    for (size_t i = 0; i < nf; ++i) {
      const PostureFitResult pr = fit_posture_to_scan(T, scans[i], r.postures[i], o.posture);
      if (pr.status != SolverStatus::kFailed) r.postures[i] = pr.posture;
    }
    // Shape: with the postures' parameters fixed the posed vertices are exactly affine in c,
    // joints included (linearize_posed: no inner alternation between the coefficients and the
    // regressed joints is needed). Shape and posture trade off against each other (a limb's
    // rotation or the root scale mimics part of a shape change), so alternating exact steps
    // zig-zags slowly along that valley (many alternations, ending at a wrong shape). Each shape
    // step therefore solves for c jointly with a Gauss–Newton correction of every frame's
    // posture (box on c only, a small damping on the posture correction), and falls back to the
    // shape alone with the postures fixed when the joint step does not lower the energy of the
    // current correspondences. Correspondences are re-found shape_icp_iterations times.
    if (nc > 0) {
      for (int s = 0; s < o.shape_icp_iterations; ++s) {
        if (!shape_step(model, scans, o, sigma, lo, hi, T, r.postures, z)) break;
        r.coefficients = sigma.cwiseProduct(z);
        T = model.rigged_shape(r.coefficients);
      }
    }
    // Mean distance over all frames with fresh correspondences: the convergence measure.
    double sum = 0;
    size_t count = 0;
    for (size_t i = 0; i < nf; ++i) {
      const Pairs p = find_pairs(pose_template(T, r.postures[i]), T.F, scans[i], cos_max);
      r.mean_distance[i] = p.mean();
      sum += p.sum_distance;
      count += p.vertices.size();
    }
    if (count == 0) {
      r.status = SolverStatus::kFailed;
      break;
    }
    const double mean = sum / static_cast<double>(count);
    if (o.progress) o.progress(a, mean);
    if (prev >= 0 && std::abs(prev - mean) <= std::max(o.tolerance * prev, o.absolute_tolerance)) {
      r.status = SolverStatus::kConverged;
      break;
    }
    prev = mean;
  }

  // Fold the mean root scale into the body (see SscapeFitResult::body_standard); posing the
  // scaled body with the relative scales gives the same posed vertices exactly.
  double log_s = 0;
  for (const Posture& p : r.postures) log_s += std::log(p.scale);
  const double s = std::exp(log_s / static_cast<double>(nf));
  const Eigen::RowVector3d hips = T.skeleton.joints.row(joint::kHips);
  r.body_standard = scaled_about(T.V, hips, s);
  r.skeleton = model.joint_regressor.apply(r.body_standard);
  for (Posture& p : r.postures) p.scale /= s;
  RiggedTemplate out = T;
  out.V = r.body_standard;
  out.skeleton = r.skeleton;
  r.posed.resize(nf);
  for (size_t i = 0; i < nf; ++i) r.posed[i] = pose_template(out, r.postures[i]);
  r.coefficients_at_bound = static_cast<int>((z.array().abs() >= o.bound * (1 - 1e-12)).count());
  r.seconds = std::chrono::duration<double>(Clock::now() - t0).count();
  return r;
}

}  // namespace bodyshape
