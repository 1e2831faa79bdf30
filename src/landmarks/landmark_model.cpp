#include "bodyshape/landmarks/landmark_model.h"

#include <Eigen/Cholesky>
#include <Eigen/SVD>
#include <cmath>
#include <numbers>
#include <numeric>
#include <optional>
#include <span>

#include "bodyshape/core/error.h"
#include "bodyshape/geodesic/canonical_form.h"
#include "bodyshape/geodesic/disk_area.h"
#include "bodyshape/geodesic/fast_marching.h"
#include "bodyshape/mesh/subdivision.h"
#include "bodyshape/mesh/topology.h"

namespace bodyshape {

double Gaussian::log_density(const Eigen::VectorXd& x) const {
  const Eigen::VectorXd d = x - mean;
  return -0.5 * (d.dot(precision * d) + log_det +
                 static_cast<double>(mean.size()) * std::log(2 * std::numbers::pi));
}

Gaussian fit_gaussian(const Eigen::MatrixXd& samples, double ridge) {
  if (samples.rows() < 1 || samples.cols() < 1) throw InvalidInput("fit_gaussian: no samples");
  if (!samples.allFinite()) throw InvalidInput("fit_gaussian: non-finite samples");
  Gaussian g;
  g.mean = samples.colwise().mean().transpose();
  const Eigen::MatrixXd c = samples.rowwise() - g.mean.transpose();
  g.covariance = samples.rows() > 1
                     ? Eigen::MatrixXd(c.transpose() * c / double(samples.rows() - 1))
                     : Eigen::MatrixXd::Zero(samples.cols(), samples.cols());
  double scale = g.covariance.diagonal().mean();
  if (!(scale > 0)) scale = 1e-6;
  g.covariance.diagonal().array() += ridge * scale;
  const Eigen::LLT<Eigen::MatrixXd> llt(g.covariance);
  if (llt.info() != Eigen::Success)
    throw InvalidInput("fit_gaussian: covariance not positive definite");
  g.precision = llt.solve(Eigen::MatrixXd::Identity(samples.cols(), samples.cols()));
  g.log_det = 2 * llt.matrixL().toDenseMatrix().diagonal().array().log().sum();
  return g;
}

Eigen::Affine3d align_landmarks(const LandmarkPositions& from, const LandmarkPositions& to,
                                bool allow_reflection) {
  const Eigen::RowVector3d ma = from.colwise().mean(), mb = to.colwise().mean();
  const Eigen::Matrix<double, kNumLandmarks, 3> A = from.rowwise() - ma, B = to.rowwise() - mb;
  const Eigen::Matrix3d S = B.transpose() * A;
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(S, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d R = svd.matrixU() * svd.matrixV().transpose();
  if (!allow_reflection && R.determinant() < 0) {
    Eigen::Matrix3d D = Eigen::Matrix3d::Identity();
    D(2, 2) = -1;
    R = svd.matrixU() * D * svd.matrixV().transpose();
  }
  Eigen::Affine3d T = Eigen::Affine3d::Identity();
  T.linear() = R;
  T.translation() = mb.transpose() - R * ma.transpose();
  return T;
}

Eigen::Vector4d edge_feature(const LandmarkPositions& p, int e) {
  const auto [a, b] = kLandmarkTree[static_cast<size_t>(e)];
  const Eigen::Vector3d d = (p.row(b) - p.row(a)).transpose();
  const double len = d.norm();
  Eigen::Vector4d f;
  f << len, len > 0 ? Eigen::Vector3d(d / len) : Eigen::Vector3d::Zero();
  return f;
}

LandmarkModel train_landmark_model(const std::vector<Mesh>& meshes,
                                   const std::array<int, kNumLandmarks>& lv,
                                   const LandmarkModelOptions& options) {
  if (meshes.empty()) throw InvalidInput("landmark model: no training meshes");
  for (int v : lv) {
    if (v < 0 || v >= meshes[0].V.rows())
      throw InvalidInput("landmark model: landmark vertex out of range");
  }
  LandmarkModel model;
  model.radii = descriptor_radii();
  const auto n = static_cast<Eigen::Index>(meshes.size());
  std::vector<Eigen::MatrixXd> desc(kNumLandmarks, Eigen::MatrixXd(n, model.radii.size()));
  std::vector<LandmarkPositions> canon(meshes.size());
  for (Eigen::Index i = 0; i < n; ++i) {
    const Mesh& m = meshes[static_cast<size_t>(i)];
    if (m.V.rows() != meshes[0].V.rows() || m.F.rows() != meshes[0].F.rows()) {
      throw InvalidInput("landmark model: training mesh " + std::to_string(i) +
                         " is not in the common topology");
    }
    const FastMarching fm(m.V, m.F);
    // Node potentials (paper §4.1): area of the geodesic disk / π a² at the 20 radii, measured
    // on the smooth (subdivided) surface; subdivision keeps the landmark vertices' indices.
    std::optional<FastMarching> fine;
    if (options.descriptor_max_edge > 0)
      fine.emplace(loop_subdivide_to(m, options.descriptor_max_edge));
    const Eigen::MatrixXd D = disk_area_descriptors(
        fine ? *fine : fm, std::span<const int>(lv.data(), lv.size()), model.radii);
    for (int k = 0; k < kNumLandmarks; ++k) desc[static_cast<size_t>(k)].row(i) = D.row(k);
    // Edge potentials: canonical form (Elad & Kimmel) by landmark MDS, of the component that
    // holds the landmarks (proxy meshes have separate parts such as eyes).
    int count = 0;
    const Eigen::VectorXi comp = connected_components(m.F, m.V.rows(), &count);
    const int body = comp(lv[0]);
    std::vector<int> keep;
    for (Eigen::Index f = 0; f < m.F.rows(); ++f) {
      if (comp(m.F(f, 0)) == body) keep.push_back(static_cast<int>(f));
    }
    std::vector<int> old_index;
    const Mesh part = count > 1 ? submesh(m, keep, &old_index) : m;
    std::vector<int> new_index(static_cast<size_t>(m.V.rows()), -1);
    if (count > 1) {
      for (size_t v = 0; v < old_index.size(); ++v)
        new_index[static_cast<size_t>(old_index[v])] = static_cast<int>(v);
    } else {
      std::iota(new_index.begin(), new_index.end(), 0);
    }
    CanonicalFormOptions co;
    co.num_landmarks = std::min<int>(options.canonical_landmarks, static_cast<int>(part.V.rows()));
    co.seed = options.seed;
    const CanonicalFormResult cf =
        canonical_form(count > 1 ? FastMarching(part.V, part.F) : fm, co);
    for (int k = 0; k < kNumLandmarks; ++k) {
      const int v = new_index[static_cast<size_t>(lv[static_cast<size_t>(k)])];
      if (v < 0)
        throw InvalidInput("landmark model: landmark " +
                           std::string(kLandmarkNames[static_cast<size_t>(k)]) +
                           " is not on the body's component");
      canon[static_cast<size_t>(i)].row(k) = cf.V.row(v);
    }
    if (options.progress) options.progress(static_cast<int>(i + 1), static_cast<int>(n));
  }
  for (int k = 0; k < kNumLandmarks; ++k)
    model.node[static_cast<size_t>(k)] = fit_gaussian(desc[static_cast<size_t>(k)], options.ridge);
  // Align every canonical form rigidly to the first by the known landmarks, allowing the
  // reflection MDS may introduce (the labels keep left/right), then fit the edge Gaussians.
  model.reference = canon[0];
  std::vector<Eigen::MatrixXd> feats(kNumLandmarks - 1, Eigen::MatrixXd(n, 4));
  for (Eigen::Index i = 0; i < n; ++i) {
    const Eigen::Affine3d T = align_landmarks(canon[static_cast<size_t>(i)], model.reference, true);
    LandmarkPositions p;
    for (int k = 0; k < kNumLandmarks; ++k)
      p.row(k) = (T * canon[static_cast<size_t>(i)].row(k).transpose()).transpose();
    for (int e = 0; e < kNumLandmarks - 1; ++e)
      feats[static_cast<size_t>(e)].row(i) = edge_feature(p, e).transpose();
  }
  for (int e = 0; e < kNumLandmarks - 1; ++e)
    model.edge[static_cast<size_t>(e)] = fit_gaussian(feats[static_cast<size_t>(e)], options.ridge);
  return model;
}

}  // namespace bodyshape
