// PCA shape space over localised Laplace coordinates (paper §4.2) and the restriction-step
// operations on it (paper §5.4).
#include "bodyshape/shape_space/shape_space.h"

#include <boost/math/distributions/chi_squared.hpp>

#include <Eigen/Eigenvalues>
#include <cmath>
#include <string>

#include "bodyshape/core/error.h"

namespace bodyshape {

ShapeSpace train_shape_space(Eigen::MatrixXd X, const ShapeSpaceOptions& options) {
  if (!(options.variance_kept > 0 && options.variance_kept <= 1))
    throw InvalidInput("train_shape_space: variance_kept must be in (0, 1], got " +
                       std::to_string(options.variance_kept));
  if (options.max_components < 0)
    throw InvalidInput("train_shape_space: max_components must be >= 0");
  if (options.scale_weight < 0 || !std::isfinite(options.scale_weight))
    throw InvalidInput("train_shape_space: scale_weight must be >= 0 (0 = automatic)");
  const Eigen::Index k = X.rows(), d = X.cols();
  if (k < 2)
    throw InvalidInput("train_shape_space: need at least 2 meshes, got " + std::to_string(k));
  if (d < 4 || (d - 1) % 3 != 0)
    throw InvalidInput("train_shape_space: a feature vector has length " + std::to_string(d) +
                       ", expected 3·#V + 1");
  if (!X.allFinite()) throw InvalidInput("train_shape_space: a feature vector is not finite");

  ShapeSpace S;
  S.num_samples = static_cast<int>(k);
  // Centre in place (the raw s column first, so its variance is known before weighting).
  Eigen::VectorXd mean = X.colwise().mean().transpose();
  X.rowwise() -= mean.transpose();
  const double dof = static_cast<double>(k - 1);
  const double var_s = X.col(d - 1).squaredNorm() / dof;
  const double mean_var_omega = X.leftCols(d - 1).squaredNorm() / dof / static_cast<double>(d - 1);
  double w = options.scale_weight;
  if (w == 0) w = var_s > 0 ? std::sqrt(mean_var_omega / var_s) : 1.0;
  S.scale_weight = w;
  X.col(d - 1) *= w;
  mean(d - 1) *= w;
  S.mean = std::move(mean);

  // Gram matrix trick: with X = U_s Σ V_sᵀ (thin SVD), X Xᵀ = U_s Σ² U_sᵀ is only k by k and
  // the principal directions are V_s = Xᵀ U_s Σ⁻¹. One GEMM (k²d) plus a k×k eigensolve.
  Eigen::MatrixXd G(k, k);
  G.setZero();
  G.selfadjointView<Eigen::Lower>().rankUpdate(X);
  G = G.selfadjointView<Eigen::Lower>();
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(G);
  if (eig.info() != Eigen::Success)
    throw Error("train_shape_space: the eigensolver of the Gram matrix failed");
  const Eigen::VectorXd lambda = eig.eigenvalues().reverse();  // descending
  const double total = G.trace();
  S.total_variance = total / dof;
  // Keep the fewest components whose variance reaches variance_kept of the total; drop the null
  // space (centring leaves at most k−1 non-zero eigenvalues).
  const double tiny = 1e-12 * std::max(lambda(0), 0.0);
  Eigen::Index c = 0;
  double acc = 0;
  while (c < k && lambda(c) > tiny) {
    acc += lambda(c);
    ++c;
    if (acc >= options.variance_kept * total * (1 - 1e-12)) break;
    if (options.max_components > 0 && c >= options.max_components) break;
  }
  if (c == 0) throw InvalidInput("train_shape_space: all meshes have the same feature vector");
  const Eigen::MatrixXd U = eig.eigenvectors().rowwise().reverse().leftCols(c);
  S.components.noalias() = X.transpose() * U;
  for (Eigen::Index i = 0; i < c; ++i) S.components.col(i) /= std::sqrt(lambda(i));
  S.variances = lambda.head(c) / dof;
  return S;
}

ShapeSpace train_shape_space(const std::vector<Vertices>& meshes, const std::vector<double>& scales,
                             const LaplaceTopology& topo, const ShapeSpaceOptions& options) {
  if (meshes.size() != scales.size())
    throw InvalidInput("train_shape_space: " + std::to_string(meshes.size()) + " meshes but " +
                       std::to_string(scales.size()) + " scales");
  const Eigen::Index d = 3 * topo.num_vertices() + 1;
  Eigen::MatrixXd X(static_cast<Eigen::Index>(meshes.size()), d);
  for (std::size_t i = 0; i < meshes.size(); ++i) {
    if (meshes[i].rows() != topo.num_vertices())
      throw InvalidInput("train_shape_space: mesh " + std::to_string(i) + " has " +
                         std::to_string(meshes[i].rows()) + " vertices, the topology " +
                         std::to_string(topo.num_vertices()));
    X.row(static_cast<Eigen::Index>(i)) =
        feature_vector(laplace_coordinates(meshes[i], topo), scales[i]).transpose();
  }
  return train_shape_space(std::move(X), options);
}

Eigen::VectorXd ShapeSpace::project(const Eigen::VectorXd& feature) const {
  if (feature.size() != mean.size())
    throw InvalidInput("ShapeSpace::project: feature vector of length " +
                       std::to_string(feature.size()) + ", the space has dimension " +
                       std::to_string(mean.size()));
  Eigen::VectorXd x = feature - mean;
  x(x.size() - 1) = scale_weight * feature(x.size() - 1) - mean(x.size() - 1);
  return components.transpose() * x;
}

Eigen::VectorXd ShapeSpace::project(const Vertices& V, const LaplaceTopology& topo,
                                    double scale) const {
  return project(feature_vector(laplace_coordinates(V, topo), scale));
}

Eigen::VectorXd ShapeSpace::reconstruct(const Eigen::VectorXd& z) const {
  if (z.size() != components.cols())
    throw InvalidInput("ShapeSpace::reconstruct: " + std::to_string(z.size()) +
                       " coefficients, the space has " + std::to_string(components.cols()));
  Eigen::VectorXd x = mean;
  x.noalias() += components * z;
  x(x.size() - 1) /= scale_weight;
  return x;
}

void ShapeSpace::reconstruct(const Eigen::VectorXd& z, Vertices& omega, double& scale) const {
  split_feature_vector(reconstruct(z), omega, scale);
}

double mahalanobis_squared(const Eigen::VectorXd& z, const Eigen::VectorXd& variances) {
  if (z.size() != variances.size())
    throw InvalidInput("mahalanobis_squared: " + std::to_string(z.size()) + " coefficients but " +
                       std::to_string(variances.size()) + " variances");
  if (variances.size() > 0 && !(variances.minCoeff() > 0))
    throw InvalidInput("mahalanobis_squared: variances must be positive");
  return (z.array().square() / variances.array()).sum();
}

double mahalanobis_bound(double sigmas, Eigen::Index components) {
  if (!(sigmas > 0) || !std::isfinite(sigmas) || components < 1)
    throw InvalidInput("mahalanobis_bound: needs sigmas > 0 and at least one component");
  const double p = std::erf(sigmas / std::sqrt(2.0));
  return boost::math::quantile(boost::math::chi_squared(static_cast<double>(components)), p);
}

Eigen::VectorXd bound_to_ellipsoid(const Eigen::VectorXd& z, const Eigen::VectorXd& variances,
                                   double bound, bool* moved) {
  if (!(bound > 0)) throw InvalidInput("bound_to_ellipsoid: bound must be positive");
  const double m2 = mahalanobis_squared(z, variances);
  const bool outside = m2 > bound;
  if (moved) *moved = outside;
  if (!outside) return z;
  // The ray t·z meets the ellipsoid where t² m2 = bound.
  return z * std::sqrt(bound / m2);
}

Eigen::VectorXd mean_of_projections(const std::vector<Eigen::VectorXd>& projections,
                                    const std::vector<double>& weights) {
  if (projections.empty()) throw InvalidInput("mean_of_projections: no projections");
  if (!weights.empty() && weights.size() != projections.size())
    throw InvalidInput("mean_of_projections: " + std::to_string(projections.size()) +
                       " projections but " + std::to_string(weights.size()) + " weights");
  Eigen::VectorXd z = Eigen::VectorXd::Zero(projections[0].size());
  double wsum = 0;
  for (std::size_t i = 0; i < projections.size(); ++i) {
    if (projections[i].size() != z.size())
      throw InvalidInput("mean_of_projections: projection " + std::to_string(i) +
                         " has a different length");
    const double w = weights.empty() ? 1.0 : weights[i];
    if (!(w >= 0) || !std::isfinite(w))
      throw InvalidInput("mean_of_projections: weight " + std::to_string(i) +
                         " must be finite and >= 0");
    z += w * projections[i];
    wsum += w;
  }
  if (!(wsum > 0)) throw InvalidInput("mean_of_projections: all weights are zero");
  return z / wsum;
}

}  // namespace bodyshape
