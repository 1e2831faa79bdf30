#include "bodyshape/skeleton/joint_regressor.h"

#include <Eigen/Dense>
#include <algorithm>
#include <numeric>

#include "bodyshape/core/error.h"

namespace bodyshape {

Skeleton JointRegressor::apply(const Vertices& V) const {
  if (V.rows() != weights.cols()) {
    throw InvalidInput("joint regressor: " + std::to_string(V.rows()) + " vertices, trained for " +
                       std::to_string(weights.cols()));
  }
  Skeleton s;
  s.joints = weights * V;
  return s;
}

JointRegressor train_joint_regressor(const std::vector<Vertices>& meshes,
                                     const std::vector<Skeleton>& joints,
                                     const Vertices& template_V, const Skeleton& template_joints,
                                     const JointRegressorOptions& o) {
  if (meshes.empty() || meshes.size() != joints.size()) {
    throw InvalidInput("joint regressor: need as many joint sets as meshes, and at least one");
  }
  for (const auto& m : meshes) {
    if (m.rows() != template_V.rows())
      throw InvalidInput("joint regressor: meshes are not in the template topology");
  }
  const int K = std::min<int>(o.support, static_cast<int>(template_V.rows()));
  std::vector<Eigen::Triplet<double>> trip;
  for (int j = 0; j < kNumJoints; ++j) {
    // Support: the K template vertices nearest to the template's joint.
    const Eigen::VectorXd d2 =
        (template_V.rowwise() - template_joints.joints.row(j)).rowwise().squaredNorm();
    std::vector<int> idx(static_cast<size_t>(template_V.rows()));
    std::iota(idx.begin(), idx.end(), 0);
    std::partial_sort(idx.begin(), idx.begin() + K, idx.end(),
                      [&](int a, int b) { return d2(a) < d2(b); });
    idx.resize(static_cast<size_t>(K));
    // min Σ_m ‖Σ_k w_k v_k^(m) − J^(m)‖² + λ‖w‖²  s.t. Σ_k w_k = 1 (KKT system).
    Eigen::MatrixXd AtA = Eigen::MatrixXd::Zero(K, K);
    Eigen::VectorXd Atb = Eigen::VectorXd::Zero(K);
    for (size_t m = 0; m < meshes.size(); ++m) {
      Eigen::MatrixXd A(3, K);
      for (int k = 0; k < K; ++k) A.col(k) = meshes[m].row(idx[static_cast<size_t>(k)]).transpose();
      AtA += A.transpose() * A;
      Atb += A.transpose() * joints[m].joints.row(j).transpose();
    }
    const double lambda = o.ridge * AtA.diagonal().mean();
    Eigen::MatrixXd kkt = Eigen::MatrixXd::Zero(K + 1, K + 1);
    kkt.topLeftCorner(K, K) = AtA + lambda * Eigen::MatrixXd::Identity(K, K);
    kkt.block(0, K, K, 1).setOnes();
    kkt.block(K, 0, 1, K).setOnes();
    Eigen::VectorXd rhs(K + 1);
    rhs << Atb, 1.0;
    const Eigen::VectorXd w = kkt.fullPivLu().solve(rhs);
    if (!w.allFinite())
      throw InvalidInput("joint regressor: singular system for joint " +
                         std::string(kJointNames[static_cast<size_t>(j)]));
    for (int k = 0; k < K; ++k) trip.emplace_back(j, idx[static_cast<size_t>(k)], w(k));
  }
  JointRegressor r;
  r.weights.resize(kNumJoints, template_V.rows());
  r.weights.setFromTriplets(trip.begin(), trip.end());
  r.weights.makeCompressed();
  return r;
}

}  // namespace bodyshape
