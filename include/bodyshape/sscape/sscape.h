// The S-SCAPE baseline (DESIGN §7): the paper's "SCAPE variant" of Jain et al. 2010 (§6), the
// method the paper compares against. A PCA of vertex positions of rigidly aligned training
// meshes in the standard posture only, posed by linear blend skinning on the same 17-bone
// skeleton, the joints regressed from the body so that they follow the shape. Fitting: the
// landmarks fix a first posture (as the main method, paper §5.2), then posture (E_nn) and shape
// (the PCA coefficients, bounded to ±3 standard deviations) alternate against nearest
// neighbours on the frames until the mean distance stops changing. One shape, one posture per
// frame: a single scan or several postures of one person jointly.
#pragma once

#include <Eigen/Core>
#include <array>
#include <functional>
#include <string>
#include <vector>

#include "bodyshape/core/status.h"
#include "bodyshape/fit/posture_fit.h"
#include "bodyshape/landmarks/landmarks.h"
#include "bodyshape/mesh/mesh.h"
#include "bodyshape/model/sscape_model.h"
#include "bodyshape/skeleton/joint_regressor.h"
#include "bodyshape/skeleton/rigged_template.h"

namespace bodyshape {

struct SscapeTrainOptions {
  /// Keep the fewest principal components whose variances sum to at least this fraction of the
  /// total (DESIGN §7: 97 %).
  double variance_kept = 0.97;
  /// Generalised Procrustes: at most this many rounds of "align every mesh to the mean,
  /// recompute the mean" ...
  int procrustes_iterations = 20;
  /// ... stopping when the mean moves by less than this (RMS over vertices, metres).
  double procrustes_tolerance = 1e-7;
};

/// Rotation + translation taking `source` to `target` in the least-squares sense (Umeyama; both
/// #V × 3, same vertex order); no scale, no reflection.
Eigen::Affine3d rigid_alignment(const Vertices& source, const Vertices& target);

/// Trains the model from standard-posture meshes of one topology. The meshes are first aligned
/// rigidly (rotation + translation, generalised Procrustes to their mean). No scale: a person's
/// size is part of the shape the PCA must carry (height is one of the measurements the
/// evaluation compares, and the ±3σ bound is meant to keep the fitted body a plausible person
/// — a scale-normalised model would leave size to an unbounded factor). `weights`,
/// `landmark_vertex` and `regressor` are given by the caller, who trains the regressor the
/// same way as for the main method, so both methods share them exactly. InvalidInput for fewer
/// than 2 meshes, meshes of different sizes, or parts that do not match the meshes.
SscapeModel train_sscape(const std::vector<Vertices>& standard_meshes, const Faces& F,
                         const SkinWeights& weights,
                         const std::array<int, kNumLandmarks>& landmark_vertex,
                         const JointRegressor& regressor, const SscapeTrainOptions& options = {});

/// The landmark stage's solver settings: the paper's L-BFGS (§6). E_lnd has 14 landmarks for 55
/// posture parameters, so it is underdetermined (twists about bone axes, bones without
/// landmarks); Levenberg–Marquardt with Ceres' diagonal scaling takes large steps along the
/// nearly flat directions there (bone rotations of up to 2.8 rad on a subject standing in the
/// standard posture), while L-BFGS started at the similarity stays near it along them
/// (docs/RESULTS.md, S-SCAPE baseline). The hip bones stay free in both posture stages: the
/// alternation fits the subject's proportions with the shape, and held near rest they stalled it
/// (an exaggerated body's coefficients reached 0.5 of its 5 standard deviations;
/// Sscape.CoefficientsStayWithinTheBound). The joint limits are off too: the joint shape and
/// posture steps of the alternation do not know them, and the two pulled against each other
/// (the same body's coefficients stayed below 0.2 of their 5 standard deviations).
inline PostureFitOptions default_posture_options() {
  PostureFitOptions o;
  o.hip_bone_prior = 0;
  o.joint_limit_prior = 0;
  return o;
}
inline PostureFitOptions default_landmark_posture_options() {
  PostureFitOptions o = default_posture_options();
  o.solver = SolverKind::kLbfgs;
  o.max_iterations = 500;
  return o;
}

struct SscapeFitOptions {
  /// Box constraint on every coefficient: |c_i| ≤ bound · σ_i (DESIGN §7: 3 standard deviations).
  double bound = 3.0;
  /// Posture/shape alternations at most.
  int max_alternations = 20;
  /// Stop when the mean model-to-scan distance changes by less than this fraction ...
  double tolerance = 1e-3;
  /// ... or by less than this many metres (an exact fit drives the mean to 0).
  double absolute_tolerance = 1e-5;
  /// Nearest neighbours re-found this many times within one shape step (ICP).
  int shape_icp_iterations = 2;
  /// Pairs whose normals differ by more than this angle (radians) are dropped (DESIGN §6: 90°,
  /// as the main method).
  double max_normal_angle = 1.5707963267948966;
  /// Options of the landmark stage (E_lnd, once per frame before the alternation).
  PostureFitOptions landmark_posture = default_landmark_posture_options();
  /// Options of the posture steps of the alternation (E_nn).
  PostureFitOptions posture = default_posture_options();
  /// Called after each alternation with the mean distance (metres) over all frames.
  std::function<void(int alternation, double mean_error)> progress;
};

struct SscapeFitResult {
  Eigen::VectorXd coefficients;   ///< c, one shape for all frames
  std::vector<Posture> postures;  ///< per frame, for `body_standard` and `skeleton`
  std::vector<Vertices> posed;    ///< per frame: body_standard posed by postures[i] (LBS)
  /// The estimated body in the standard posture: shape(c) scaled about the hips by the mean
  /// root scale of the postures (the root scale of paper §5.2 is part of the posture, so it is
  /// folded into the body to give it its fitted size; postures[i].scale is relative to it).
  Vertices body_standard;
  Skeleton skeleton;  ///< joints regressed from body_standard
  SolverStatus status = SolverStatus::kConverged;
  int alternations = 0;
  std::vector<double> mean_distance;  ///< per frame, model-to-scan, kept pairs, metres
  int coefficients_at_bound = 0;      ///< |c_i| = bound · σ_i
  double seconds = 0;
  std::string summary() const;
};

/// Fits the model to one or more frames of one person (one coefficient vector, one posture per
/// frame), given the 14 landmarks of each frame. Frames need faces or normals (the normal test).
/// InvalidInput if the frame and landmark counts differ or there are no frames.
SscapeFitResult fit_sscape(const SscapeModel& model, const std::vector<Mesh>& frames,
                           const std::vector<LandmarkPositions>& landmarks,
                           const SscapeFitOptions& options = {});

// --- building blocks, exposed for tests ---

/// Minimises ½ xᵀ H x − bᵀ x subject to lo ≤ x ≤ hi exactly (primal active set, as Lawson and
/// Hanson's bounded least squares), H symmetric positive definite, from the start point x
/// (clamped into the box). Returns the number of active-set changes.
int solve_box_qp(const Eigen::MatrixXd& H, const Eigen::VectorXd& b, const Eigen::VectorXd& lo,
                 const Eigen::VectorXd& hi, Eigen::VectorXd& x);

/// The posed model with fixed posture parameters as an exact affine function of the
/// coefficients: vec(posed(c)) = offset + jacobian · c for the listed vertices (3 rows per
/// vertex). Exact although the bones depend on c through the regressed joints: with the
/// rotations fixed, every bone translation is affine in the joint positions (skeleton.h's
/// composition), the joints are linear in the vertices and the vertices in c.
struct SscapeLinearization {
  Eigen::VectorXd offset;    ///< 3n
  Eigen::MatrixXd jacobian;  ///< 3n × c
};
SscapeLinearization linearize_posed(const SscapeModel& model, const Posture& posture,
                                    const std::vector<int>& vertices);

}  // namespace bodyshape
