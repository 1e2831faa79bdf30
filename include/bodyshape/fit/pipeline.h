// The four fitting steps of paper §5 (DESIGN §6) over a motion sequence or a set of static
// scans of one person:
//   1. landmarks: given on F_1 (sequence) or on every scan (postures); predicted on F_2..F_n by
//      the landmark Markov network (§5.1);
//   2. posture: E_lnd then E_nn over the 17-bone parameters, initialised from frame i−1 (§5.2);
//   3. shape: E_shape per frame (§5.3), giving T_i;
//   4. restriction: one point z of the posture-invariant shape space for all frames, every T_i
//      deformed to it by E_human (§5.4).
// The Fitter keeps what every frame shares (the model's Laplace topology, the template's mean
// edge length); frames are fitted one by one (fit_frame) so that a caller can show progress,
// save each finished frame and resume an interrupted run, and the restriction runs once at the
// end over the frames that did not fail.
#pragma once

#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "bodyshape/fit/posture_fit.h"
#include "bodyshape/fit/scan_index.h"
#include "bodyshape/fit/shape_fit.h"
#include "bodyshape/landmarks/landmark_prediction.h"
#include "bodyshape/measure/measurements.h"
#include "bodyshape/model/model.h"
#include "bodyshape/shape_space/reconstruction.h"

namespace bodyshape {

/// `sequence`: a motion, frames in temporal order, landmarks given for the first frame only.
/// `postures`: static scans of one person in different postures, landmarks given for each.
enum class FitMode { kSequence, kPostures };
FitMode parse_fit_mode(const std::string& name);
const char* to_string(FitMode m);

/// How a sequence's landmarks on frames 2..n are found.
enum class LandmarkTracking {
  /// Paper §5.1: predicted by the landmark Markov network from the previous frame's.
  kMarkovNetwork,
  /// Not predicted: E_lnd is skipped and E_nn starts from the previous frame's posture (ICP
  /// tracking); the reported landmarks are the posed template's, snapped to the scan.
  kPreviousPosture,
};
LandmarkTracking parse_landmark_tracking(const std::string& name);
const char* to_string(LandmarkTracking t);

/// Where the scale s (the average geodesic distance, paper §4.2) of the estimated body comes
/// from in step 4.
enum class ScaleSource {
  /// The paper (§5.4): s reconstructed from z. But s weighs like one Laplace coordinate in the
  /// PCA (ShapeSpaceOptions::scale_weight), so a space of few components reconstructs it poorly
  /// (measured: a held-out subject's height 4.9 cm short, tests/fit/pipeline_test.cpp; the
  /// dressed 5-posture check +20 mm height, +59 mm waist).
  kShapeSpace,
  /// The (confidence-weighted) mean of the fitted frames' own s_i, measured in their postures
  /// (sessions 2–3). s is not posture invariant: on true posed bodies it is 1–4.5 % below the
  /// standard posture's, so the standard-posture body came out short (dressed check: −64 mm).
  kPosedFrames,
  /// The mean s of the fitted frames un-skinned to the standard posture by their fitted
  /// postures (the standard-posture body's s); each frame's body gets that s times the frame's
  /// own posture factor s_i(posed) / s_i(un-skinned).
  kUnposedFrames,
};
ScaleSource parse_scale_source(const std::string& name);
const char* to_string(ScaleSource s);

/// The start of the E_human minimisation that gives the body in the standard posture (step 4).
/// DESIGN §5 leaves it open (the paper measures on the posed results).
enum class StandardBodyStart {
  /// The template (the mean standard-posture body), deformed to ω(z) to convergence. Far from
  /// z, it ends where the few-component ω(z) puts it, which can differ from the frames' bodies
  /// (measured: a held-out bare subject 5.6 cm short while its frame body is 0.8 cm short).
  kTemplate,
  /// The (confidence-weighted) mean of the restricted frame bodies un-skinned to the standard
  /// posture by their fitted postures, deformed to ω(z) like the frames: the standard-posture
  /// body is then the frames' body.
  kUnposedFrames,
};

struct FitOptions {
  FitMode mode = FitMode::kSequence;
  LandmarkTracking tracking = LandmarkTracking::kMarkovNetwork;
  PostureFitOptions posture;  ///< step 2 (E_nn; E_lnd too except its solver)
  /// E_lnd's solver. 14 landmarks leave the 55 posture parameters underdetermined: a
  /// Levenberg–Marquardt solve runs off to bone rotations of up to 2.8 rad that fit the
  /// landmarks and nothing else (measured in the S-SCAPE tests), while the paper's quasi-Newton
  /// method, started from the initialisation, stays near it (an implicit regulariser).
  SolverKind landmark_solver = SolverKind::kLbfgs;
  ShapeFitOptions shape;                 ///< step 3
  LandmarkPredictionOptions prediction;  ///< step 1 on frames 2..n (sequence mode)
  /// Frame i's label sets are centred on frame i−1's fitted landmarks (the landmark vertices of
  /// T_{i−1} after steps 2–3, snapped to the scan) instead of its predicted ones (false, the
  /// paper's §5.1). The fit pools the predictions with the whole scan's evidence, so its
  /// landmarks err less, and an error of one prediction does not carry over to the next
  /// frame's candidates (measured: docs/RESULTS.md, "Landmark tracking, session 3").
  bool track_from_fit = true;
  /// Label sets of frame i are centred on a constant-velocity extrapolation of the last two
  /// frames' landmarks, 2 l_{i−1} − l_{i−2} (when frames i−2, i−1 were both fitted), instead of
  /// l_{i−1} (false, the paper). The paper's 200 nearest vertices of a 5 mm scan reach 3–5 cm,
  /// while the upper body moves up to 8 cm per frame in the middle of the 31-frame squat, so
  /// without a motion model the true position is not among the candidates (docs/RESULTS.md,
  /// "Landmark tracking, session 3").
  bool extrapolate_motion = true;
  RestrictionOptions restriction;  ///< step 4; `confidence` = the --weights
  /// Step 3 can be skipped (then T_i is the posture-fitted template): the ablation of the
  /// shape-fitting step.
  bool fit_shape = true;
  /// E_human minimisations in the restriction: iterations per frame. Fully converged E_human on
  /// a frame far from the shape lets the posture drift (the rotation null space of eq. 8 is
  /// only held by the start), so the paper's quasi-Newton is stopped early (measured).
  int restriction_iterations = 300;
  /// Weight λ of the skeleton anchor in the restriction's E_human minimisations
  /// (ReconstructionOptions::anchor_weight, m² per m², with the model's joint regressor as A):
  /// every restricted body keeps its 18 joints where the posture and shape fits put them while
  /// its surface takes z's shape. E_human (local Laplace coordinates in local frames) is nearly
  /// blind to articulation, and from a T_i far from ω(z) the paper's quasi-Newton run (0 = no
  /// anchor) rotates limbs off the scan (measured on E1 meshes: 42.5 → 12.3 mm; docs/RESULTS.md,
  /// session 4). Anchoring the skinning-weighted centroids of the bone regions instead was
  /// measured weaker (13.9 mm at best).
  double restriction_anchor_weight = 1.0;
  /// Where E_human starts the standard-posture body (ShapeEstimate::body_standard) from.
  StandardBodyStart standard_body_start = StandardBodyStart::kUnposedFrames;
  /// E_human iterations of the standard-posture body from StandardBodyStart::kTemplate, which
  /// starts farther from z than the frames do (measured: 300 iterations leave the height 4 mm
  /// short of 2000's); from kUnposedFrames restriction_iterations are used, like the frames.
  int standard_body_iterations = 2000;
  /// Where the restricted bodies' scale s comes from (see ScaleSource).
  ScaleSource scale_source = ScaleSource::kUnposedFrames;
  /// Average geodesic distance (the scale s, paper §4.2) of a mesh: sources of the estimate.
  int scale_sources = 64;
  /// Scan normals averaged over this radius (metres; ScanIndex) for steps 2–3; 0 = the
  /// scan's own normals (the paper). Measured on `bench fit`'s squat with 4.5 mm Gaussian
  /// noise (docs/RESULTS.md, session 5): 1.5 cm takes the body's error to the truth from 15.2
  /// to 14.4 mm, but from 9.5 to 9.7 mm on the clean scans, so it is off by default.
  double scan_normal_radius = 0;
  /// Taubin λ|μ pairs (mesh/smoothing.h) applied to every scan before steps 1–3; 0 = the raw
  /// scan (the paper). Noise on the scan's vertices reaches every step: the landmarks snap to
  /// noisy vertices, the nearest neighbours and normals of E_nn and E_shape scatter. Measured
  /// on `bench fit`'s squat (docs/RESULTS.md, session 5), the body's error to the truth: with
  /// 4.5 mm Gaussian noise 15.2 mm raw, 10.4 mm with 5 pairs, 10.0 mm with 15; on the clean
  /// scans 9.5 mm raw, 9.9 mm with 5 pairs. The filter is on by default because real scans are
  /// noisy and the cost on clean ones is small.
  int scan_smoothing_iterations = 5;
};

/// Wall seconds of each step for one frame (landmarks includes preparing the scan: its filter
/// and k-d tree).
struct StageSeconds {
  double landmarks = 0, posture = 0, shape = 0, restriction = 0;
  double total() const { return landmarks + posture + shape + restriction; }
};

/// One frame after steps 1–3 (and 4 once restrict() ran).
struct FrameFit {
  int index = 0;
  bool ok = false;
  std::string failure;                                      ///< why the frame failed (empty if ok)
  bool landmarks_given = false;                             ///< given by the user (else predicted)
  LandmarkPositions landmarks = LandmarkPositions::Zero();  ///< step 1: given or predicted
  /// After step 3: the fitted T_i's landmark vertices, snapped to the scan. The next frame's
  /// label sets are centred on these (FitOptions::track_from_fit).
  LandmarkPositions fitted_landmarks = LandmarkPositions::Zero();
  double landmark_snap = 0;  ///< largest move of a given landmark onto the scan, metres
  Posture posture;           ///< step 2
  Vertices fitted;           ///< T_i after step 3 (posed template if step 3 is off)
  Vertices body;             ///< after step 4: the estimated body in this frame's posture
  double mean_distance = 0;  ///< body (or T_i before step 4) to scan, mean, metres
  double p95_distance = 0;   ///< 95th percentile
  StageSeconds seconds;
  std::string posture_summary, shape_summary, restriction_summary;
};

/// The shape estimate of step 4.
struct ShapeEstimate {
  Eigen::VectorXd z;          ///< point of the shape space after the bound
  Eigen::VectorXd mean;       ///< (weighted) mean of the projections before the bound
  bool bounded = false;       ///< whether the bound moved the mean
  double scale = 0;           ///< s of body_standard, metres (FitOptions::scale_source)
  double scale_of_z = 0;      ///< s reconstructed from z (the paper's), metres
  Vertices body_standard;     ///< the estimated body in the standard posture
  Skeleton skeleton;          ///< its joints (the model's joint regressor)
  Measurements measurements;  ///< DESIGN §10, on body_standard
  std::vector<int> frames;    ///< indices of the frames that entered the mean
  double seconds = 0;
};

class Fitter {
 public:
  Fitter(const Model& model, FitOptions options);

  /// Steps 1–3 for one frame. `given` are the user's landmarks (required for the first frame
  /// of a sequence and for every frame in postures mode); `previous` is the last successfully
  /// fitted frame of a sequence (its landmarks and posture start this one). A frame whose
  /// optimisation breaks down is returned with ok = false and the reason; bad input (landmarks
  /// far from the scan, a scan in another topology) throws InvalidInput.
  /// `before` is the successful frame before `previous` (for FitOptions::extrapolate_motion).
  FrameFit fit_frame(const Mesh& scan, int index, const std::optional<LandmarkPositions>& given,
                     const FrameFit* previous, const FrameFit* before = nullptr) const;

  /// Step 4 over the frames with ok = true: sets every such frame's body (and its distances to
  /// its scan, `scans[i]` for frames[i]) and returns the shape estimate. InvalidInput if no frame
  /// succeeded.
  ShapeEstimate restrict(std::vector<FrameFit>& frames, const std::vector<Mesh>& scans) const;

  /// Average geodesic distance of a mesh in the template topology (the scale s).
  double scale_of(const Vertices& V) const;
  const Model& model() const { return model_; }
  const FitOptions& options() const { return options_; }

 private:
  const Model& model_;
  FitOptions options_;
  LaplaceTopology topo_;
};

/// Hooks of fit_scans: `load` returns a frame saved by an earlier run (--resume) or nullopt;
/// `finished` sees every frame after steps 1–3 (to save it, report progress).
struct FitCallbacks {
  std::function<std::optional<FrameFit>(int index)> load;
  std::function<void(const FrameFit& frame, bool resumed)> finished;
};

/// A whole run: every frame and the shape estimate.
struct FitRun {
  std::vector<FrameFit> frames;
  ShapeEstimate shape;
  int failed = 0;
  std::string summary() const;
};

/// Steps 1–4 over all scans. `given`: landmarks of the first scan (sequence mode; more are
/// ignored) or of every scan (postures mode). In a sequence each frame starts from the last
/// frame that succeeded; a failed frame is kept with its reason and left out of the restriction.
FitRun fit_scans(const Fitter& fitter, const std::vector<Mesh>& scans,
                 const std::vector<LandmarkPositions>& given, const FitCallbacks& callbacks = {});

/// Mean and 95th percentile of the distance from every vertex of V to its nearest scan vertex.
void distance_to_scan(const Vertices& V, const ScanIndex& scan, double& mean, double& p95);

}  // namespace bodyshape
