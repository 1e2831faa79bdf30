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
#include "bodyshape/fit/scan_input.h"
#include "bodyshape/fit/scan_term.h"
#include "bodyshape/fit/shape_fit.h"
#include "bodyshape/fit/unpose.h"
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

/// Where the label sets of a sequence frame's landmarks (step 1) are centred.
enum class LabelSetCentre {
  /// Paper §5.1: on frame i−1's predicted landmarks.
  kPreviousPrediction,
  /// On the constant-velocity extrapolation 2 l_{i−1} − l_{i−2} of the two previous frames'
  /// fitted landmarks (the landmark vertices of T_{i−1}, T_{i−2} after steps 2–3, snapped to the
  /// scan). The fit pools the prediction with the whole scan, and the 200 nearest vertices of a
  /// 5 mm scan reach less far than a body part moves per frame in a squat (DESIGN §6;
  /// docs/RESULTS.md, "Design decisions").
  kExtrapolatedFit,
};
const char* to_string(LabelSetCentre c);

/// Where the scale s (the average geodesic distance, paper §4.2) of the estimate comes from.
enum class ScaleSource {
  /// Paper §5.4: s reconstructed from the shape-space point z.
  kShapeSpace,
  /// s of the (confidence-weighted) mean of the fitted frames un-skinned to the standard posture
  /// by their fitted postures (each with its posture's scale); each frame's body gets that s
  /// times its own posture factor s_i(posed) / s_i(un-skinned). In the PCA s weighs like one
  /// Laplace coordinate, so a space of few components reconstructs it poorly (DESIGN §5).
  kUnposedFrames,
};
const char* to_string(ScaleSource s);

/// What the person wears (FitOptions::clothing).
enum class Clothing {
  kDressed,  ///< clothes over the body: the body lies under the scanned surface (paper §5)
  kMinimal,  ///< minimal clothing (underwear, swimwear): the scan is the body's surface
};
/// "dressed" or "minimal"; InvalidInput naming both otherwise.
Clothing parse_clothing(const std::string& name);
const char* to_string(Clothing c);

struct FitOptions {
  FitMode mode = FitMode::kSequence;
  /// Step 1 on frames 2..n of a sequence.
  LandmarkPredictionOptions prediction;
  LabelSetCentre label_centre = LabelSetCentre::kExtrapolatedFit;
  /// Given landmarks are snapped to the nearest scan vertex; one farther than
  /// snap.max_distance (metres) is an error naming it.
  LandmarkSnapOptions snap;
  /// Step 2, E_lnd. 14 landmarks leave the 55 posture parameters underdetermined: a
  /// Levenberg–Marquardt solve runs off along the nearly flat directions (bone twists, bones
  /// without landmarks), while the paper's quasi-Newton method started from the initialisation
  /// stays near it, so E_lnd keeps L-BFGS.
  PostureFitOptions landmark_posture = lbfgs_posture_options();
  /// Step 2, E_nn, with pairs inside the scan down-weighted beyond 2 cm (clothing_distance):
  /// on dressed scans the symmetric E_nn put 3–4 cm on the height (docs/RESULTS.md, "Design
  /// decisions"); off for minimal clothing (`clothing`). Given landmarks weigh in E_nn too
  /// (landmark_weight 0.1: together a tenth of the pairs' weight).
  PostureFitOptions posture = clothing_posture_options();
  ShapeFitOptions shape;  ///< step 3
  /// false: step 3 is skipped and T_i is the posture-fitted template (posture-only tracking).
  bool fit_shape = true;
  /// Step 4. `restriction.reconstruction` holds the E_human minimisations of every frame and of
  /// the standard-posture body: at most 300 L-BFGS iterations (a fully converged E_human lets a
  /// frame's posture drift through the rotation null space of eq. 8) and the skeleton anchor
  /// λ Σ_k ‖J_k(V) − J_k(T_i)‖² over the model's 18 regressed joints, λ = anchor_weight = 1
  /// (0 = the paper's E_human alone; DESIGN §5).
  RestrictionOptions restriction = default_restriction();
  ScaleSource scale_source = ScaleSource::kUnposedFrames;
  /// What the person wears, in every preset. dressed: E_shape's clothing term ρ keeps T_i inside
  /// the scan (paper §5.3) and E_nn down-weights the pairs inside it (`posture`). minimal: the
  /// scan is the body's surface, so both are off (the Fitter reads `shape.clothing_weight` and
  /// `posture.clothing_distance` as 0): on bare bodies ρ, which outweighs the data term within
  /// the scan's noise, held T_i inside it and took 2–3 cm off the chest and hip girths
  /// (docs/RESULTS.md, "Design decisions").
  Clothing clothing = Clothing::kDressed;
  /// Step 4 un-skins the frames to the standard posture on the subject's own skeleton, its
  /// postures read from the frames' regressed joints (fit/unpose.h, fit_subject_rig); false =
  /// on the template's skeleton by the step-2 postures, as the paper.
  bool subject_skeleton = true;
  /// Sources of the average geodesic distance s of a mesh (farthest-point samples).
  int scale_sources = 64;
  /// Taubin λ|μ pairs (mesh/smoothing.h) applied to every scan before steps 1–3; 0 = the raw
  /// scan (the paper). Scanner noise reaches every step (landmark snapping, nearest neighbours,
  /// normals); the cost on clean scans is small (docs/RESULTS.md, "Design decisions", "Scan
  /// filter").
  int scan_smoothing_iterations = 5;
  /// Step 4's scan term (fit/scan_term.h, DESIGN §5), `--clothing dressed`: the restricted
  /// bodies kept inside the scans (one-sided, ω_scan 1); weight 0 = the paper.
  ScanTermOptions scan_term;
  /// ω_scan under `--clothing minimal` (0–10⁶; 0 = off, the paper), where the term is two-sided:
  /// the body hugs its scan. 0.3 keeps the body nearer its true vertices than 1 (which follows
  /// the scan's noise) and nearer the scan than 0.1 (docs/RESULTS.md, "Design decisions").
  double minimal_scan_weight = 0.3;
  /// Step 4 removes from every frame's coordinates what its posture alone changes, Δ_i of the
  /// template posed by the frame's step-2 posture, before projecting, and puts it back on the
  /// frame's target ω(z) + Δ_i (RestrictionOptions::posture_offsets, DESIGN §5); false = the
  /// paper.
  bool posture_offsets = true;

  /// The paper's algorithm (§5) for comparison: its landmark potentials (node and edge weight
  /// 1, no motion prior) with label sets centred on the previous predictions, raw scans, E_nn
  /// with every pair weighing 1 and no landmark pairs, E_shape with one global neighbourhood
  /// radius, E_human without the anchor, s from z, no scan term in step 4.
  static FitOptions paper();
  /// "default" or "paper"; InvalidInput naming both otherwise.
  static FitOptions preset(const std::string& name);
  static RestrictionOptions default_restriction();
  static PostureFitOptions lbfgs_posture_options();
  static PostureFitOptions clothing_posture_options();
  /// InvalidInput naming the option that is out of range.
  void validate() const;
};

/// Wall seconds of each step for one frame (landmarks includes preparing the scan: its filter
/// and k-d tree).
struct StageSeconds {
  double landmarks = 0, posture = 0, shape = 0, restriction = 0;
  double total() const { return landmarks + posture + shape + restriction; }
};

/// One solver's run on one frame in numbers (result.json frames[i].posture_fit and shape_fit;
/// docs/FIT.md). Fields that a solver does not have stay 0 (or empty).
struct SolverRun {
  SolverStatus status = SolverStatus::kConverged;
  std::string stop_reason;    ///< E_shape: why it stopped
  int iterations = 0;         ///< solver iterations, summed over ICP steps
  int icp_iterations = 0;     ///< E_nn, E_shape: correspondence updates
  int stages = 0;             ///< E_shape: ω_smooth stages
  double initial_energy = 0;  ///< E_lnd, E_nn: m²; E_shape: its three terms summed
  double final_energy = 0;
  double smooth_weight = 0;  ///< E_shape: ω_smooth of the last stage
  double mean_distance = 0;  ///< E_nn: of its kept pairs; E_shape: T_i to the scan (metres)
  double p95_distance = 0;   ///< E_shape: 95th percentile of the same distances, metres
  int pairs = 0;             ///< E_nn: pairs kept by the normal test
  double seconds = 0;
};
SolverRun solver_run(const PostureFitResult& r);
SolverRun solver_run(const ShapeFitResult& r);

/// One frame after steps 1–3 (and 4 once restrict() ran).
struct FrameFit {
  int index = 0;
  bool ok = false;
  std::string failure;                                      ///< why the frame failed (empty if ok)
  bool landmarks_given = false;                             ///< given by the user (else predicted)
  LandmarkPositions landmarks = LandmarkPositions::Zero();  ///< step 1: given or predicted
  /// After step 3: the fitted T_i's landmark vertices, snapped to the scan. The next frame's
  /// label sets are centred on these (LabelSetCentre::kExtrapolatedFit).
  LandmarkPositions fitted_landmarks = LandmarkPositions::Zero();
  double landmark_snap = 0;  ///< largest move of a given landmark onto the scan, metres
  Posture posture;           ///< step 2
  Vertices fitted;           ///< T_i after step 3 (posed template if step 3 is off)
  Vertices body;             ///< after step 4: the estimated body in this frame's posture
  double mean_distance = 0;  ///< body (or T_i before step 4) to scan, mean, metres
  double p95_distance = 0;   ///< 95th percentile
  /// The restricted body before step 4's scan term (the shape space's own body in this
  /// posture) to the scan, mean and 95th percentile, metres; 0 before step 4.
  double space_mean_distance = 0, space_p95_distance = 0;
  StageSeconds seconds;
  std::string posture_summary, shape_summary, restriction_summary;  ///< one line each, for people
  /// Steps 2 (E_lnd, then E_nn) and 3 in numbers; empty where the step did not run (posture
  /// given, step 3 skipped, S-SCAPE).
  std::optional<SolverRun> landmark_fit, scan_fit, shape_fit;
};

/// The shape estimate of step 4.
struct ShapeEstimate {
  Eigen::VectorXd z;     ///< point of the shape space after the bound
  Eigen::VectorXd mean;  ///< (weighted) mean of the projections before the bound
  bool bounded = false;  ///< whether the bound moved the mean (or z_standard)
  /// Point of the standard-posture body: the projection of the fitted frames un-skinned to the
  /// standard posture, bounded (DESIGN §5).
  Eigen::VectorXd z_standard;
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
  /// `before` is the successful frame before `previous` (LabelSetCentre::kExtrapolatedFit).
  FrameFit fit_frame(const Mesh& scan, int index, const std::optional<LandmarkPositions>& given,
                     const FrameFit* previous, const FrameFit* before = nullptr) const;

  /// Step 3 alone, from a given posture (the landmarks are recorded as given): what the error
  /// budget (eval/budget) runs with the truth in place of steps 1–2. Failures as fit_frame.
  FrameFit fit_frame_from_posture(const Mesh& scan, int index, const Posture& posture,
                                  const LandmarkPositions& landmarks) const;

  /// Step 4 over the frames with ok = true: sets every such frame's body (and its distances to
  /// its scan, `scans[i]` for frames[i]) and returns the shape estimate. InvalidInput if no frame
  /// succeeded.
  ShapeEstimate restrict(std::vector<FrameFit>& frames, const std::vector<Mesh>& scans) const;
  /// As above with scan_of(i) giving frames[i]'s scan when step 4 needs it (called once per
  /// fitted frame, from several threads at once).
  ShapeEstimate restrict(std::vector<FrameFit>& frames,
                         const std::function<Mesh(size_t)>& scan_of) const;

  /// The rig step 4 un-skins posed bodies (template topology) with: fit_subject_rig on the
  /// model's template and joint regressor, or the template itself with `postures` when
  /// FitOptions::subject_skeleton is off.
  SubjectRig subject_rig(const std::vector<Vertices>& posed, const std::vector<Posture>& postures,
                         const std::vector<double>& weights) const;

  /// Average geodesic distance of a mesh in the template topology (the scale s).
  double scale_of(const Vertices& V) const;
  const Model& model() const { return model_; }
  const FitOptions& options() const { return options_; }

 private:
  Mesh filter(const Mesh& scan) const;  ///< the scan filter of steps 1–3 (empty when off)
  void shape_step(const ScanIndex& tree, FrameFit& f) const;  ///< step 3 from f.posture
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
/// The fit runs in the template's frame (fit/canonical_frame.h; DESIGN §6, "Frame"), so it is
/// equivariant to a rigid motion of the scans and landmarks: the frames (also as `callbacks`
/// see and load them) are in the input's frame, the standard-posture body in the template's.
FitRun fit_scans(const Fitter& fitter, const std::vector<Mesh>& scans,
                 const std::vector<LandmarkPositions>& given, const FitCallbacks& callbacks = {});

/// Mean and 95th percentile of the distance from every vertex of V to its nearest scan vertex.
void distance_to_scan(const Vertices& V, const ScanIndex& scan, double& mean, double& p95);

}  // namespace bodyshape
