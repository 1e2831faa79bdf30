// The posture-invariant shape space S (paper §4.2): PCA of the feature vectors [ω, s] of every
// mesh of a training database (all subjects, all postures), and the operations of the restriction
// step (paper §5.4): projection, reconstruction, the three-standard-deviation bound and the
// (confidence-weighted) mean of projections.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "bodyshape/mesh/mesh.h"
#include "bodyshape/shape_space/laplace_coordinates.h"

namespace bodyshape {

struct ShapeSpaceOptions {
  /// Fraction of the total variance the kept components explain (paper §4.2: "we keep only about
  /// 70% of the shape variability ... to avoid over-fitting"). In (0, 1].
  double variance_kept = 0.7;
  /// Cap on the number of components (0 = no cap).
  int max_components = 0;
  /// Factor the scale s is multiplied by in the PCA feature vector (paper §4.2 leaves it open;
  /// DESIGN §5: "weight s so that it neither dominates nor vanishes"). 0 (default) = automatic:
  /// w² var(s) = mean over the 3#V coordinates of var(ω), i.e. s weighs like one typical Laplace
  /// coordinate. Unweighted, s (≈ 0.5 m, spread ≈ 5 cm) would carry more variance than all ω
  /// (≈ 1 mm each) together and the first component would be the scale alone; with the
  /// automatic weight s enters the components through its correlation with ω (size changes all
  /// offsets), and it is still recovered in full from a point of S because reconstruction divides
  /// by w. If var(s) = 0 (one scale in the database) the weight is 1 (s is then a constant).
  double scale_weight = 0.0;
};

/// A learned shape space. Plain data (the model file stores these fields); d = 3#V + 1.
struct ShapeSpace {
  Eigen::VectorXd mean;        ///< d weighted mean feature vector (last entry: w·mean s)
  Eigen::MatrixXd components;  ///< d by c orthonormal principal directions (weighted space)
  Eigen::VectorXd variances;   ///< c variances σ² of the coefficients (descending), = diag Σ
  double scale_weight = 1.0;   ///< w applied to s in the feature vector
  double total_variance = 0;   ///< sum of all variances of the training data (weighted space)
  int num_samples = 0;         ///< k training meshes

  Eigen::Index dimension() const { return mean.size(); }
  Eigen::Index num_components() const { return components.cols(); }
  Eigen::Index num_vertices() const { return (mean.size() - 1) / 3; }
  /// Fraction of the total variance explained by the kept components.
  double explained_variance() const {
    return total_variance > 0 ? variances.sum() / total_variance : 1.0;
  }

  /// Coefficients z (length c) of a raw feature vector (feature_vector(ω, s)): z = Uᵀ(Wx − μ).
  Eigen::VectorXd project(const Eigen::VectorXd& feature) const;
  /// Coefficients of a mesh: its Laplace coordinates in `topo` and its scale s (metres).
  Eigen::VectorXd project(const Vertices& V, const LaplaceTopology& topo, double scale) const;
  /// Raw feature vector [ω, s] of the point z: W⁻¹(μ + U z).
  Eigen::VectorXd reconstruct(const Eigen::VectorXd& z) const;
  /// As reconstruct(), split into ω (#V by 3, metres) and s (metres).
  void reconstruct(const Eigen::VectorXd& z, Vertices& omega, double& scale) const;
};

/// PCA of the raw feature vectors, one per row (k by 3#V+1, k ≥ 2; taken by value so a caller
/// can move its matrix in and the centring happens in place). Uses the k by k Gram matrix
/// (k ≈ 520 ≪ d ≈ 40 000): eigenvectors of X Xᵀ give the components Xᵀu/√λ. Throws InvalidInput
/// for bad options, fewer than 2 rows or non-finite entries.
ShapeSpace train_shape_space(Eigen::MatrixXd features, const ShapeSpaceOptions& options = {});

/// Convenience: encodes every mesh (all #V by 3 in `topo`) with its scale and trains.
ShapeSpace train_shape_space(const std::vector<Vertices>& meshes, const std::vector<double>& scales,
                             const LaplaceTopology& topo, const ShapeSpaceOptions& options = {});

/// Squared Mahalanobis norm zᵀ Σ⁻¹ z = Σ_i z_i²/σ_i² (Σ diagonal in PCA coordinates).
double mahalanobis_squared(const Eigen::VectorXd& z, const Eigen::VectorXd& variances);

/// The bound of paper §5.4 / DESIGN §5: if zᵀΣ⁻¹z > bound, move z along the line to the origin
/// onto the ellipsoid zᵀΣ⁻¹z = bound; otherwise return z unchanged. The fit's bound is
/// mahalanobis_bound(3, c) (three standard deviations in c dimensions); 9, the default here, is
/// the paper's text read in one dimension. `moved` (if given) is set to whether z was moved.
Eigen::VectorXd bound_to_ellipsoid(const Eigen::VectorXd& z, const Eigen::VectorXd& variances,
                                   double bound = 9.0, bool* moved = nullptr);

/// The squared Mahalanobis bound that holds, in c dimensions, the probability mass of ±`sigmas`
/// standard deviations in one (3σ: 99.73 %): the χ²_c quantile of erf(sigmas/√2). For c = 1 it
/// is sigmas²; for c = 10 and 3σ it is 26.9. A held-out body of the population has zᵀΣ⁻¹z ≈ c,
/// so a fixed bound of 9 would pull almost every body of a space with more than ten components
/// towards the mean (DESIGN §5). Throws InvalidInput for c < 1 or sigmas ≤ 0.
double mahalanobis_bound(double sigmas, Eigen::Index components);

/// Mean of the projections (each length c), weighted by the per-frame confidence weights of
/// paper §5.4 if `weights` is non-empty (non-negative, not all zero), plain mean otherwise.
Eigen::VectorXd mean_of_projections(const std::vector<Eigen::VectorXd>& projections,
                                    const std::vector<double>& weights = {});

}  // namespace bodyshape
