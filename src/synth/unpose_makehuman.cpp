// Un-posing with the MakeHuman rig: bone motions and rest shape fitted together (see the comment
// in unpose_makehuman.h for why the shape prior is what makes the problem well posed).
#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/SVD>
#include <cmath>
#include <sstream>

#include "bodyshape/core/error.h"
#include "bodyshape/synth/population.h"
#include "bodyshape/synth/subject.h"
#include "bodyshape/synth/unpose_makehuman.h"

namespace bodyshape {

namespace {

struct Rigid {
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  Eigen::Vector3d t = Eigen::Vector3d::Zero();
};

Eigen::Matrix3d skew(const Eigen::Vector3d& v) {
  Eigen::Matrix3d s;
  s << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return s;
}

// Weighted Kabsch (Umeyama without scale): the rigid motion minimising Σ w‖R a + t − b‖².
// False when the points do not fix a rotation (fewer than three, or collinear).
bool kabsch(const std::vector<Eigen::Vector3d>& a, const std::vector<Eigen::Vector3d>& b,
            const std::vector<double>& w, Rigid* out) {
  double sw = 0;
  Eigen::Vector3d ma = Eigen::Vector3d::Zero(), mb = Eigen::Vector3d::Zero();
  for (size_t j = 0; j < a.size(); ++j) {
    sw += w[j];
    ma += w[j] * a[j];
    mb += w[j] * b[j];
  }
  if (a.size() < 3 || sw <= 0) return false;
  ma /= sw;
  mb /= sw;
  Eigen::Matrix3d C = Eigen::Matrix3d::Zero();
  for (size_t j = 0; j < a.size(); ++j) C += w[j] * (b[j] - mb) * (a[j] - ma).transpose();
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(C, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Eigen::Vector3d s = svd.singularValues();
  if (s(1) <= 1e-9 * std::max(s(0), 1e-300)) return false;
  Eigen::Matrix3d D = Eigen::Matrix3d::Identity();
  if ((svd.matrixU() * svd.matrixV().transpose()).determinant() < 0) D(2, 2) = -1;
  out->R = svd.matrixU() * D * svd.matrixV().transpose();
  out->t = mb - out->R * ma;
  return true;
}

Eigen::Matrix3d rotation_of(const Eigen::Vector3d& w) {
  const double a = w.norm();
  if (a < 1e-300) return Eigen::Matrix3d::Identity();
  return Eigen::AngleAxisd(a, w / a).toRotationMatrix();
}

}  // namespace

MakeHumanUnposeModel make_makehuman_unpose_model(const BodyFactory& factory,
                                                 const MakeHumanUnposeOptions& o) {
  if (o.training_subjects < 2) throw InvalidInput("unpose model: training_subjects must be ≥ 2");
  if (o.components < 1 || o.components > o.training_subjects - 1) {
    throw InvalidInput("unpose model: components must be in [1, training_subjects − 1], not " +
                       std::to_string(o.components));
  }
  if (!(o.noise > 0) || o.max_iterations < 1 || !(o.tolerance >= 0) || o.stride < 1 ||
      !(o.joint_weight >= 0)) {
    throw InvalidInput(
        "unpose model: noise must be > 0, max_iterations and stride ≥ 1, tolerance and "
        "joint_weight ≥ 0");
  }
  const MakeHumanRig& rig = factory.rig();
  const Eigen::Index nv = kMakeHumanBodyVertexCount;
  MakeHumanUnposeModel m;
  m.options = o;
  // Optionally (merge_extremities) every bone below wrist, foot and head moves with that bone
  // (its weights are added to it), which makes the normal equations ~20× cheaper but the
  // measurements worse (hip girth and height off by centimetres over CC0 poses, against
  // millimetres with all bones; docs/RESULTS.md): an unrepresented finger curl or toe bend is
  // absorbed by the shape and the neighbouring bones, and leaving those vertices out leaves head
  // and feet poorly fixed. So it is off by default.
  std::vector<int> group(static_cast<size_t>(rig.num_bones()));
  for (int b = 0; b < rig.num_bones(); ++b) group[static_cast<size_t>(b)] = b;
  for (const char* name : {"wrist.L", "wrist.R", "foot.L", "foot.R", "head"}) {
    if (!o.merge_extremities) break;
    const int g = rig.find_bone(name);
    if (g < 0) throw InvalidInput(std::string("unpose model: the rig has no bone ") + name);
    for (int b = 0; b < rig.num_bones(); ++b) {
      for (int a = rig.parent[static_cast<size_t>(b)]; a >= 0;
           a = rig.parent[static_cast<size_t>(a)]) {
        if (a == g) group[static_cast<size_t>(b)] = g;
      }
    }
  }
  // Bones with weight on the body (the rig also weighs helper geometry: eyes, teeth, joints).
  std::vector<double> total(static_cast<size_t>(rig.num_bones()), 0.0);
  for (Eigen::Index v = 0; v < nv; ++v)
    for (SkinWeights::InnerIterator it(rig.weights, v); it; ++it)
      total[static_cast<size_t>(group[static_cast<size_t>(it.col())])] += it.value();
  std::vector<int> column(static_cast<size_t>(rig.num_bones()), -1);
  for (int b = 0; b < rig.num_bones(); ++b) {
    if (total[static_cast<size_t>(b)] > 0) {
      column[static_cast<size_t>(b)] = static_cast<int>(m.bones.size());
      m.bones.push_back(b);
    }
  }
  for (int b : m.bones) {
    int p = rig.parent[static_cast<size_t>(b)];
    while (p >= 0 && column[static_cast<size_t>(p)] < 0) p = rig.parent[static_cast<size_t>(p)];
    m.parent.push_back(p < 0 ? -1 : column[static_cast<size_t>(p)]);
    const int direct = rig.parent[static_cast<size_t>(b)];
    m.joint_parent.push_back(direct < 0 ? -1 : column[static_cast<size_t>(direct)]);
  }
  std::vector<Eigen::Triplet<double>> trip;
  m.fitted.assign(static_cast<size_t>(nv), 1);
  for (Eigen::Index v = 0; v < nv; ++v) {
    // A vertex that a merged bone moves is left out of the fit: its local pose (a curled
    // finger) cannot be represented, and fitting it would bend the rest of the body instead.
    for (SkinWeights::InnerIterator it(rig.weights, v); it; ++it)
      if (group[static_cast<size_t>(it.col())] != it.col()) m.fitted[static_cast<size_t>(v)] = 0;
    double sum = 0;
    for (SkinWeights::InnerIterator it(rig.weights, v); it; ++it) sum += it.value();
    for (SkinWeights::InnerIterator it(rig.weights, v); it; ++it) {
      trip.emplace_back(static_cast<int>(v),
                        column[static_cast<size_t>(group[static_cast<size_t>(it.col())])],
                        it.value() / sum);
    }
  }
  m.weights.resize(nv, static_cast<Eigen::Index>(m.bones.size()));
  m.weights.setFromTriplets(trip.begin(), trip.end());
  m.weights.makeCompressed();

  // Shape space: PCA of generated standard-posture bodies (the Gram-matrix route: n ≪ 3·#V).
  const std::vector<ShapeParameters> people =
      sample_population(o.training_subjects, o.seed, factory.model());
  const Eigen::Index n = o.training_subjects;
  const auto nb = static_cast<Eigen::Index>(m.bones.size());
  Eigen::MatrixXd Y(3 * nv, n), Yh(3 * nb, n);
  for (Eigen::Index s = 0; s < n; ++s) {
    const Vertices all = factory.model().shape(people[static_cast<size_t>(s)]);
    const Vertices V = all.topRows(nv);
    Y.col(s) = Eigen::Map<const Eigen::VectorXd>(V.data(), 3 * nv);
    // The rest joints (bone heads) of the same body: means of rig vertex lists, some of them
    // on the helper geometry, so they are carried along as a linear function of the shape.
    const PointRows J = makehuman_joint_positions(rig, all);
    for (Eigen::Index k = 0; k < nb; ++k)
      Yh.col(s).segment<3>(3 * k) =
          J.row(rig.head[static_cast<size_t>(m.bones[static_cast<size_t>(k)])]).transpose();
  }
  const Eigen::VectorXd mean = Y.rowwise().mean(), head_mean = Yh.rowwise().mean();
  Y.colwise() -= mean;
  Yh.colwise() -= head_mean;
  m.head_mean = Eigen::Map<const Vertices>(head_mean.data(), nb, 3);
  m.head_basis.resize(3 * nb, o.components);
  m.mean = Eigen::Map<const Vertices>(mean.data(), nv, 3);
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(Y.transpose() * Y);
  const int K = o.components;
  m.basis.resize(3 * nv, K);
  m.sd.resize(K);
  for (int j = 0; j < K; ++j) {
    const Eigen::Index e = n - 1 - j;  // eigenvalues ascending
    const double lambda = std::max(es.eigenvalues()(e), 0.0);
    if (lambda <= 1e-18) {
      throw InvalidInput("unpose model: the training bodies span fewer than " + std::to_string(K) +
                         " dimensions");
    }
    m.basis.col(j) = Y * es.eigenvectors().col(e) / std::sqrt(lambda);
    m.head_basis.col(j) = Yh * es.eigenvectors().col(e) / std::sqrt(lambda);
    m.sd(j) = std::sqrt(lambda / static_cast<double>(n - 1));
  }
  return m;
}

UnposeResult unpose(const Vertices& P, const MakeHumanUnposeModel& m) {
  const Eigen::Index nv = m.mean.rows();
  if (P.rows() != nv) {
    throw InvalidInput("unpose: the body has " + std::to_string(P.rows()) +
                       " vertices, the hm08 body topology " + std::to_string(nv));
  }
  if (!P.allFinite()) throw InvalidInput("unpose: non-finite vertex positions");
  const int nb = static_cast<int>(m.bones.size());
  const int K = static_cast<int>(m.basis.cols());
  const int N = 6 * nb + K;
  const double tau2 = m.options.noise * m.options.noise;
  const Eigen::ArrayXd inv_var = m.sd.array().square().inverse();

  // Start: each bone's rigid motion taking the mean body to the posed one on the vertices it
  // moves (weight w², so the vertices it dominates count most); a bone whose vertices do not
  // fix a rotation takes its parent's motion (the root the whole body's).
  std::vector<std::vector<Eigen::Vector3d>> a(static_cast<size_t>(nb)), b(a);
  std::vector<std::vector<double>> w(static_cast<size_t>(nb));
  std::vector<Eigen::Vector3d> all_a, all_b;
  for (Eigen::Index i = 0; i < nv; ++i) {
    all_a.emplace_back(m.mean.row(i).transpose());
    all_b.emplace_back(P.row(i).transpose());
    for (SkinWeights::InnerIterator it(m.weights, i); it; ++it) {
      const auto k = static_cast<size_t>(it.col());
      a[k].push_back(all_a.back());
      b[k].push_back(all_b.back());
      w[k].push_back(it.value() * it.value());
    }
  }
  Rigid whole;
  kabsch(all_a, all_b, std::vector<double>(all_a.size(), 1.0), &whole);
  std::vector<Rigid> B(static_cast<size_t>(nb));
  for (int k = 0; k < nb; ++k) {
    const auto kk = static_cast<size_t>(k);
    if (!kabsch(a[kk], b[kk], w[kk], &B[kk]))
      B[kk] = m.parent[kk] < 0 ? whole : B[static_cast<size_t>(m.parent[kk])];
  }
  Eigen::VectorXd c = Eigen::VectorXd::Zero(K);

  // Energy over every stride-th vertex; the prior and the joint term are scaled alike so that
  // their weights relative to the full residual do not depend on the stride.
  const int stride = m.options.stride;
  const double prior = tau2 / stride;
  const double mu = m.options.joint_weight / stride;
  std::vector<int> fit_vertices;
  for (Eigen::Index i = 0, n = 0; i < nv; ++i)
    if (m.fitted[static_cast<size_t>(i)] && n++ % stride == 0)
      fit_vertices.push_back(static_cast<int>(i));
  auto rest_of = [&](const Eigen::VectorXd& coef) {
    const Eigen::VectorXd flat = m.basis * coef;
    return Vertices(m.mean + Eigen::Map<const Vertices>(flat.data(), nv, 3));
  };
  auto head_of = [&](const Eigen::VectorXd& coef, int k) -> Eigen::Vector3d {
    return m.head_mean.row(k).transpose() + m.head_basis.middleRows(3 * k, 3) * coef;
  };
  auto energy = [&](const std::vector<Rigid>& bones, const Eigen::VectorXd& coef,
                    double* residual) {
    const Vertices X = rest_of(coef);
    double e = 0;
    for (const int i : fit_vertices) {
      Eigen::Vector3d y = -P.row(i).transpose();
      for (SkinWeights::InnerIterator it(m.weights, i); it; ++it) {
        const Rigid& r = bones[static_cast<size_t>(it.col())];
        y += it.value() * (r.R * X.row(i).transpose() + r.t);
      }
      e += y.squaredNorm();
    }
    if (residual) *residual = e;
    for (int k = 0; k < nb; ++k) {
      const int p = m.joint_parent[static_cast<size_t>(k)];
      if (p < 0) continue;
      const Eigen::Vector3d h = head_of(coef, k);
      const Rigid &bk = bones[static_cast<size_t>(k)], &bp = bones[static_cast<size_t>(p)];
      e += mu * ((bk.R * h + bk.t) - (bp.R * h + bp.t)).squaredNorm();
    }
    return e + prior * (coef.array().square() * inv_var).sum();
  };

  double residual = 0;
  double E = energy(B, c, &residual);
  double lambda = 1e-4;
  int iterations = 0;
  bool converged = false;
  Eigen::MatrixXd H(N, N);
  Eigen::VectorXd g(N);
  std::vector<int> ks;
  std::vector<Eigen::Matrix<double, 3, 6>> Js;
  Eigen::Matrix<double, 3, Eigen::Dynamic> Jc(3, K);
  Eigen::MatrixXd Hcc(K, K);
  Eigen::Matrix<double, 6, Eigen::Dynamic> hc(6, K);
  for (; iterations < m.options.max_iterations && !converged; ++iterations) {
    // Gauss-Newton normal equations. Unknowns: per bone a left increment B ← (exp ω, τ) ∘ B,
    // ∂(B x)/∂(ω, τ) = [−[B x]×, I]; and the shape coefficients, ∂(Σ w B x)/∂c = A U_i with
    // A = Σ w R. The coefficient block Σ U_iᵀ AᵀA U_i is exact: approximating it by UᵀU/stride
    // = I/stride keeps the minimum but makes the nearly flat direction (rest shape and all bones
    // moving together) converge so slowly that 40 iterations leave heights up to 12 mm off,
    // differently per posture (docs/RESULTS.md, posture-invariant measurements). It is summed
    // vertex by vertex (small lazy products): as one large product of the stacked A U_i it would
    // go to Eigen's OpenMP GEMM, several times slower in wall time on a loaded 2-core machine.
    const Vertices X = rest_of(c);
    H.setZero();
    g.setZero();
    Hcc.setZero();
    for (const int i : fit_vertices) {
      const Eigen::Vector3d x = X.row(i).transpose();
      ks.clear();
      Js.clear();
      Eigen::Vector3d r = -P.row(i).transpose();
      Eigen::Matrix3d A = Eigen::Matrix3d::Zero();
      for (SkinWeights::InnerIterator it(m.weights, i); it; ++it) {
        const Rigid& bk = B[static_cast<size_t>(it.col())];
        const Eigen::Vector3d y = bk.R * x + bk.t;
        r += it.value() * y;
        A += it.value() * bk.R;
        Eigen::Matrix<double, 3, 6> J;
        J << -it.value() * skew(y), it.value() * Eigen::Matrix3d::Identity();
        ks.push_back(static_cast<int>(it.col()));
        Js.push_back(J);
      }
      Jc.noalias() = A * m.basis.middleRows(3 * i, 3);
      Hcc.noalias() += Jc.transpose().lazyProduct(Jc);
      for (size_t p = 0; p < ks.size(); ++p) {
        const int op = 6 * ks[p];
        g.segment<6>(op) += Js[p].transpose() * r;
        for (size_t q = p; q < ks.size(); ++q) {
          const int oq = 6 * ks[q];
          const Eigen::Matrix<double, 6, 6> h = Js[p].transpose() * Js[q];
          H.block<6, 6>(op, oq) += h;
          if (q != p) H.block<6, 6>(oq, op) += h.transpose();
        }
        hc.noalias() = Js[p].transpose() * Jc;
        H.block(op, 6 * nb, 6, K) += hc;
      }
      g.tail(K).noalias() += Jc.transpose() * r;
    }
    H.bottomRightCorner(K, K) += Hcc;
    H.bottomRightCorner(K, K).diagonal().array() += prior * inv_var;
    g.tail(K) += prior * (c.array() * inv_var).matrix();
    // Joint constraint q = B_k h − B_p h, h = h̄ + G c (exact Gauss-Newton terms).
    for (int k = 0; k < nb; ++k) {
      const int p = m.joint_parent[static_cast<size_t>(k)];
      if (p < 0) continue;
      const Eigen::Vector3d h = head_of(c, k);
      const Rigid &bk = B[static_cast<size_t>(k)], &bp = B[static_cast<size_t>(p)];
      const Eigen::Vector3d yk = bk.R * h + bk.t, yp = bp.R * h + bp.t;
      const Eigen::Vector3d q = yk - yp;
      Eigen::Matrix<double, 3, 6> Jk, Jp;
      Jk << -skew(yk), Eigen::Matrix3d::Identity();
      Jp << skew(yp), -Eigen::Matrix3d::Identity();
      const Eigen::MatrixXd Jq = (bk.R - bp.R) * m.head_basis.middleRows(3 * k, 3);
      const int ok = 6 * k, op = 6 * p;
      H.block<6, 6>(ok, ok) += mu * Jk.transpose() * Jk;
      H.block<6, 6>(op, op) += mu * Jp.transpose() * Jp;
      H.block<6, 6>(ok, op) += mu * Jk.transpose() * Jp;
      H.block<6, 6>(op, ok) += mu * Jp.transpose() * Jk;
      H.block(ok, 6 * nb, 6, K) += mu * Jk.transpose() * Jq;
      H.block(op, 6 * nb, 6, K) += mu * Jp.transpose() * Jq;
      H.bottomRightCorner(K, K) += mu * Jq.transpose() * Jq;
      g.segment<6>(ok) += mu * Jk.transpose() * q;
      g.segment<6>(op) += mu * Jp.transpose() * q;
      g.tail(K) += mu * Jq.transpose() * q;
    }
    H.bottomLeftCorner(K, 6 * nb) = H.topRightCorner(6 * nb, K).transpose();
    const Eigen::VectorXd diag = H.diagonal();
    // Levenberg-Marquardt: raise the damping until the step lowers the energy.
    bool accepted = false;
    for (int tries = 0; tries < 12 && !accepted; ++tries) {
      Eigen::MatrixXd Hd = H;
      Hd.diagonal() += lambda * diag + Eigen::VectorXd::Constant(N, 1e-12);
      const Eigen::VectorXd delta = -Hd.llt().solve(g);
      std::vector<Rigid> B2 = B;
      for (int k = 0; k < nb; ++k) {
        const Eigen::Matrix3d dR = rotation_of(delta.segment<3>(6 * k));
        B2[static_cast<size_t>(k)].R = dR * B[static_cast<size_t>(k)].R;
        B2[static_cast<size_t>(k)].t =
            dR * B[static_cast<size_t>(k)].t + delta.segment<3>(6 * k + 3);
      }
      const Eigen::VectorXd c2 = c + delta.tail(K);
      double res2 = 0;
      const double E2 = energy(B2, c2, &res2);
      if (E2 < E) {
        converged = (E - E2) <= m.options.tolerance * E;
        B = std::move(B2);
        c = c2;
        E = E2;
        residual = res2;
        lambda = std::max(lambda / 3, 1e-9);
        accepted = true;
      } else {
        lambda *= 4;
      }
    }
    if (!accepted) converged = true;  // no descent left at any damping: a (local) minimum
  }

  // The body's own rest geometry: invert each vertex's blended skinning matrix.
  UnposeResult out;
  out.V.resize(nv, 3);
  for (Eigen::Index i = 0; i < nv; ++i) {
    Eigen::Matrix3d M = Eigen::Matrix3d::Zero();
    Eigen::Vector3d t = Eigen::Vector3d::Zero();
    for (SkinWeights::InnerIterator it(m.weights, i); it; ++it) {
      M += it.value() * B[static_cast<size_t>(it.col())].R;
      t += it.value() * B[static_cast<size_t>(it.col())].t;
    }
    out.V.row(i) = (M.inverse() * (P.row(i).transpose() - t)).transpose();
  }
  out.fit_rms = std::sqrt(residual / static_cast<double>(fit_vertices.size()));
  std::ostringstream s;
  s << "un-posed with the MakeHuman rig: rigid motions of " << nb << " bones and the rest shape ("
    << K << " PCA components of " << m.options.training_subjects
    << " generated standard-posture bodies) fitted by Levenberg-Marquardt to "
    << fit_vertices.size() << " corresponding vertices (1 in " << stride
    << "), bones held together at their rest joints (" << iterations << " iterations, "
    << (converged ? "converged" : "iteration limit") << "), skinning RMS " << out.fit_rms * 1000
    << " mm; rest body = inverse of the blended skinning of the fitted motions";
  out.summary = s.str();
  return out;
}

}  // namespace bodyshape
