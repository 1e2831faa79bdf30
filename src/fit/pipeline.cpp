#include "bodyshape/fit/pipeline.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <exception>
#include <numeric>
#include <sstream>

#include "bodyshape/core/clock.h"
#include "bodyshape/core/enum_names.h"
#include "bodyshape/core/error.h"
#include "bodyshape/fit/canonical_frame.h"
#include "bodyshape/fit/scan_input.h"
#include "bodyshape/geodesic/fast_marching.h"
#include "bodyshape/geodesic/sampling.h"
#include "bodyshape/mesh/smoothing.h"
#include "bodyshape/skeleton/rigged_template.h"
#include "bodyshape/skeleton/skinning.h"

namespace bodyshape {

namespace {

bool finite(const Posture& p) {
  return to_vector(p).allFinite();
}

// Runs a frame's steps: bad input throws on; a numerical breakdown inside a solver fails the
// frame with its reason (the sequence goes on).
template <typename Steps>
void guarded(FrameFit& f, Steps&& steps) {
  try {
    steps();
  } catch (const InvalidInput&) {
    throw;
  } catch (const std::exception& e) {
    f.failure = e.what();
  }
}

// A frame's results moved by m: everything with a place that the frame holds (a frame that
// failed before step 1 or 2 ran has zero landmarks and no posture summary); distances and times
// stay.
FrameFit moved(FrameFit f, const RigidMotion& m, const Skeleton& s) {
  if (!f.landmarks.isZero(0)) f.landmarks = m.apply(f.landmarks);
  if (!f.fitted_landmarks.isZero(0)) f.fitted_landmarks = m.apply(f.fitted_landmarks);
  if (!f.posture_summary.empty()) f.posture = apply(m, s, f.posture);
  if (f.fitted.rows() > 0) f.fitted = m.apply(f.fitted);
  if (f.body.rows() > 0) f.body = m.apply(f.body);
  return f;
}

// A frame's results in the fit's frame rounded to kFrameGrid (fit/canonical_frame.h). A frame
// handed out (and saved for --resume) in the input's frame and moved back differs from it by
// rounding, and a sequence's later frames start from it; on the grid the two are the same bit
// for bit, so a resumed run goes on exactly as the uninterrupted one.
FrameFit frame_on_grid(FrameFit f) {
  f.landmarks = on_frame_grid(f.landmarks);
  f.fitted_landmarks = on_frame_grid(f.fitted_landmarks);
  const PostureVector x = to_vector(f.posture);
  f.posture = from_vector((x / kFrameGrid).array().round().matrix() * kFrameGrid);
  if (f.fitted.rows() > 0) f.fitted = on_frame_grid(f.fitted);
  return f;
}

}  // namespace

constexpr EnumNames<FitMode, 2> kFitModeNames{
    {{FitMode::kSequence, "sequence"}, {FitMode::kPostures, "postures"}}};

FitMode parse_fit_mode(const std::string& name) {
  return parse_enum(kFitModeNames, name, "fit mode");
}
const char* to_string(FitMode m) {
  return enum_name(kFitModeNames, m);
}

constexpr EnumNames<Clothing, 2> kClothingNames{
    {{Clothing::kDressed, "dressed"}, {Clothing::kMinimal, "minimal"}}};

Clothing parse_clothing(const std::string& name) {
  return parse_enum(kClothingNames, name, "clothing");
}
const char* to_string(Clothing c) {
  return enum_name(kClothingNames, c);
}

const char* to_string(LabelSetCentre c) {
  constexpr EnumNames<LabelSetCentre, 2> names{
      {{LabelSetCentre::kPreviousPrediction, "previous-prediction"},
       {LabelSetCentre::kExtrapolatedFit, "extrapolated-fit"}}};
  return enum_name(names, c);
}

const char* to_string(ScaleSource s) {
  constexpr EnumNames<ScaleSource, 2> names{
      {{ScaleSource::kShapeSpace, "shape-space"}, {ScaleSource::kUnposedFrames, "unposed-frames"}}};
  return enum_name(names, s);
}

SolverRun solver_run(const PostureFitResult& r) {
  SolverRun s;
  s.status = r.status;
  s.iterations = r.iterations;
  s.icp_iterations = r.icp_iterations;
  s.initial_energy = r.initial_energy;
  s.final_energy = r.final_energy;
  s.mean_distance = r.mean_distance;
  s.pairs = r.pairs;
  s.seconds = r.seconds;
  return s;
}

SolverRun solver_run(const ShapeFitResult& r) {
  SolverRun s;
  s.status = r.status;
  s.stop_reason = r.stop_reason;
  s.iterations = r.iterations;
  s.icp_iterations = r.icp_iterations;
  s.stages = static_cast<int>(r.stages.size());
  s.initial_energy = r.initial_energy;
  s.final_energy = r.final_energy;
  s.smooth_weight = r.final_smooth_weight;
  s.mean_distance = r.mean_distance;
  s.p95_distance = r.p95_distance;
  s.seconds = r.seconds;
  return s;
}

PostureFitOptions FitOptions::lbfgs_posture_options() {
  PostureFitOptions o;
  o.solver = SolverKind::kLbfgs;
  // E_lnd's rotation prior holds the bones its landmarks leave free at their start; the joint
  // limits act in E_nn, where the surface lets a limb twist.
  o.joint_limit_prior = 0;
  return o;
}

PostureFitOptions FitOptions::clothing_posture_options() {
  PostureFitOptions o;
  o.clothing_distance = 0.02;
  o.landmark_weight = 0.1;
  return o;
}

RestrictionOptions FitOptions::default_restriction() {
  RestrictionOptions r;
  r.reconstruction.max_iterations = 300;
  r.reconstruction.anchor_weight = 1;
  return r;
}

FitOptions FitOptions::paper() {
  FitOptions o;
  o.prediction.use_paper_potentials();
  o.prediction.max_frame_vertices = 0;
  o.label_centre = LabelSetCentre::kPreviousPrediction;
  o.posture.clothing_distance = 0;
  o.posture.landmark_weight = 0;
  o.landmark_posture.rotation_prior = 0;
  o.landmark_posture.hip_bone_prior = 0;
  o.posture.hip_bone_prior = 0;
  o.posture.joint_limit_prior = 0;
  o.shape.local_neighbourhoods = false;
  o.shape.max_icp_iterations_per_stage = 10;
  o.shape.rotations = true;
  o.restriction.reconstruction.anchor_weight = 0;
  o.scale_source = ScaleSource::kShapeSpace;
  o.scan_smoothing_iterations = 0;
  o.restriction.bound = 9;
  o.subject_skeleton = false;
  o.scan_term.weight = 0;
  o.minimal_scan_weight = 0;
  o.posture_offsets = false;
  return o;
}

FitOptions FitOptions::preset(const std::string& name) {
  if (name == "default") return FitOptions{};
  if (name == "paper") return paper();
  throw InvalidInput("unknown preset '" + name + "' (expected default or paper)");
}

void FitOptions::validate() const {
  const auto check = [](bool ok, const std::string& what) {
    if (!ok) throw InvalidInput("fit options: " + what);
  };
  check(std::isfinite(snap.max_distance) && snap.max_distance > 0,
        "the maximum landmark distance must be a positive number of metres");
  check(prediction.labels >= 1, "landmark label sets need at least 1 label");
  check(std::isfinite(prediction.node_weight) && prediction.node_weight >= 0 &&
            std::isfinite(prediction.edge_weight) && prediction.edge_weight >= 0,
        "the landmark potential weights must be finite and non-negative");
  check(std::isfinite(prediction.motion_sigma) && prediction.motion_sigma >= 0,
        "the landmark motion prior must be finite and non-negative (metres)");
  check(std::isfinite(restriction.bound) && restriction.bound >= 0,
        "the shape bound must be a non-negative squared Mahalanobis distance (0: 3 sigma)");
  double sum = 0;
  for (double w : restriction.confidence) {
    check(std::isfinite(w) && w >= 0, "confidence weights must be finite and non-negative");
    sum += w;
  }
  check(restriction.confidence.empty() || sum > 0, "the confidence weights are all zero");
  const ReconstructionOptions& r = restriction.reconstruction;
  check(r.max_iterations >= 0, "the restriction's iterations must be non-negative");
  check(std::isfinite(r.anchor_weight) && r.anchor_weight >= 0 && r.anchor_weight <= 1e6,
        "the restriction anchor weight must be in [0, 1e6]");
  check(posture.clothing_distance >= 0 && posture.clothing_distance <= 1,
        "the posture fit's clothing distance must be in [0, 1] metres");
  check(posture.landmark_weight >= 0 && posture.landmark_weight <= 10,
        "the posture fit's landmark weight must be in [0, 10]");
  for (const PostureFitOptions* p : {&landmark_posture, &posture})
    check(p->hip_bone_prior >= 0 && p->hip_bone_prior <= 1,
          "the posture fit's hip-bone prior must be in [0, 1] metres");
  check(scale_sources >= 1, "the scale needs at least 1 geodesic source");
  check(scan_smoothing_iterations >= 0 && scan_smoothing_iterations <= 100,
        "scan smoothing must be 0 to 100 Taubin pairs");
  check(std::isfinite(scan_term.weight) && scan_term.weight >= 0 && scan_term.weight <= 1e6 &&
            scan_term.max_distance > 0 && scan_term.rounds >= 1 &&
            std::isfinite(minimal_scan_weight) && minimal_scan_weight >= 0 &&
            minimal_scan_weight <= 1e6,
        "the scan term of step 4 needs weights in [0, 1e6], a positive distance and rounds");
}

void distance_to_scan(const Vertices& V, const ScanIndex& scan, double& mean, double& p95) {
  std::vector<double> d(static_cast<size_t>(V.rows()));
#pragma omp parallel for schedule(static)
  for (Eigen::Index i = 0; i < V.rows(); ++i) {
    double d2 = 0;
    scan.nearest(V.row(i).transpose(), &d2);
    d[static_cast<size_t>(i)] = std::sqrt(d2);
  }
  mean = d.empty() ? 0 : std::accumulate(d.begin(), d.end(), 0.0) / static_cast<double>(d.size());
  if (d.empty()) {
    p95 = 0;
    return;
  }
  const auto k = static_cast<size_t>(0.95 * static_cast<double>(d.size() - 1));
  std::nth_element(d.begin(), d.begin() + static_cast<std::ptrdiff_t>(k), d.end());
  p95 = d[k];
}

Fitter::Fitter(const Model& model, FitOptions options)
    : model_(model), options_(std::move(options)), topo_(model.laplace_topology()) {
  options_.validate();
  model_.rigged.validate();
  if (options_.clothing == Clothing::kMinimal) {
    options_.posture.clothing_distance = 0;
    options_.shape.clothing_weight = 0;
    // The scan is the body: a one-sided term only shrinks it (bare chest −20 mm), a two-sided
    // one makes it hug the scan.
    options_.scan_term.weight = options_.minimal_scan_weight;
    options_.scan_term.two_sided = true;
  }
}

double Fitter::scale_of(const Vertices& V) const {
  FastMarching fm(V, model_.rigged.F);
  AverageGeodesicOptions o;
  o.num_sources = options_.scale_sources;
  return average_geodesic_distance(fm, o).mean;
}

Mesh Fitter::filter(const Mesh& scan) const {
  TaubinOptions taubin;
  taubin.iterations = options_.scan_smoothing_iterations;
  return taubin.iterations > 0 ? taubin_smooth(scan, taubin) : Mesh{};
}

void Fitter::shape_step(const ScanIndex& tree, FrameFit& f) const {
  // Step 3 (paper §5.3): E_shape from the posed template.
  const Vertices posed = pose_template(model_.rigged, f.posture);
  if (options_.fit_shape) {
    const auto t0 = Clock::now();
    const ShapeFitResult sh = fit_shape(posed, model_.rigged.F, tree, options_.shape);
    f.seconds.shape = seconds_since(t0);
    f.shape_summary = sh.summary();
    f.shape_fit = solver_run(sh);
    if (sh.status == SolverStatus::kFailed || !sh.V.allFinite()) {
      f.failure = "shape fitting failed (" + f.shape_summary + ")";
      return;
    }
    f.fitted = sh.V;
  } else {
    f.fitted = posed;
    f.shape_summary = "skipped";
  }
  f.fitted_landmarks = landmarks_on_scan(f.fitted, model_.rigged.landmark_vertex, tree);
  distance_to_scan(f.fitted, tree, f.mean_distance, f.p95_distance);
  f.ok = true;
}

FrameFit Fitter::fit_frame_from_posture(const Mesh& scan, int index, const Posture& posture,
                                        const LandmarkPositions& landmarks) const {
  FrameFit f;
  f.index = index;
  f.landmarks_given = true;
  f.landmarks = landmarks;
  f.posture = posture;
  f.posture_summary = "given";
  const Mesh filtered = filter(scan);
  const ScanIndex tree(options_.scan_smoothing_iterations > 0 ? filtered : scan);
  guarded(f, [&] { shape_step(tree, f); });
  return f;
}

FrameFit Fitter::fit_frame(const Mesh& scan, int index,
                           const std::optional<LandmarkPositions>& given, const FrameFit* previous,
                           const FrameFit* before) const {
  FrameFit f;
  f.index = index;
  const std::string source = "frame " + std::to_string(index);
  // Steps 1–3 see the scan low-pass filtered, if asked (FitOptions::scan_smoothing_iterations).
  // Preparing the scan (filter, k-d tree) counts to step 1's time.
  auto t0 = Clock::now();
  const Mesh filtered = filter(scan);
  const Mesh& input = options_.scan_smoothing_iterations > 0 ? filtered : scan;
  const ScanIndex tree(input);

  // Step 1 (paper §5.1): landmarks, given or predicted from the previous frames'.
  if (given) {
    f.landmarks_given = true;
    f.landmarks = snap_landmarks(*given, tree, source, options_.snap, &f.landmark_snap);
  } else {
    if (!previous) throw InvalidInput(source + ": no landmarks given and no previous frame");
    LandmarkPositions centre = previous->landmarks;
    if (options_.label_centre == LabelSetCentre::kExtrapolatedFit) {
      centre = previous->fitted_landmarks;
      if (before && previous->index == index - 1 && before->index == index - 2)
        centre = 2 * centre - before->fitted_landmarks;
    }
    f.landmarks =
        predict_landmarks(model_.landmark_model, input, centre, options_.prediction).landmarks;
  }
  f.seconds.landmarks = seconds_since(t0);

  guarded(f, [&] {
    // Step 2 (paper §5.2): E_lnd from the previous frame's posture (frame 1 and static scans:
    // the closed-form similarity of DESIGN §6), then E_nn.
    t0 = Clock::now();
    const Posture init = previous && options_.mode == FitMode::kSequence
                             ? previous->posture
                             : initial_posture_from_landmarks(model_.rigged, f.landmarks);
    const PostureFitResult lnd =
        fit_posture_to_landmarks(model_.rigged, f.landmarks, init, options_.landmark_posture);
    const PostureFitResult nn =
        fit_posture_to_scan(model_.rigged, tree, lnd.posture, options_.posture,
                            f.landmarks_given ? &f.landmarks : nullptr);
    f.seconds.posture = seconds_since(t0);
    f.posture = nn.posture;
    f.posture_summary = "E_lnd: " + lnd.summary() + "; E_nn: " + nn.summary();
    f.landmark_fit = solver_run(lnd);
    f.scan_fit = solver_run(nn);
    if (lnd.status == SolverStatus::kFailed || nn.status == SolverStatus::kFailed ||
        !finite(f.posture)) {
      f.failure = "posture fitting failed (" + f.posture_summary + ")";
      return;
    }

    shape_step(tree, f);
  });
  return f;
}

SubjectRig Fitter::subject_rig(const std::vector<Vertices>& posed,
                               const std::vector<Posture>& postures,
                               const std::vector<double>& weights) const {
  if (!options_.subject_skeleton) return SubjectRig{model_.rigged, postures};
  return fit_subject_rig(model_.rigged, model_.joint_regressor, posed, postures, weights);
}

ShapeEstimate Fitter::restrict(std::vector<FrameFit>& frames,
                               const std::vector<Mesh>& scans) const {
  if (scans.size() != frames.size())
    throw InvalidInput("restrict: " + std::to_string(frames.size()) + " frames but " +
                       std::to_string(scans.size()) + " scans");
  return restrict(frames, [&](size_t i) { return scans[i]; });
}

ShapeEstimate Fitter::restrict(std::vector<FrameFit>& frames,
                               const std::function<Mesh(size_t)>& scan_of) const {
  const auto t0 = Clock::now();
  ShapeEstimate est;
  std::vector<Vertices> fitted;
  std::vector<double> confidence;
  const std::vector<double>& given = options_.restriction.confidence;
  if (!given.empty() && given.size() != frames.size())
    throw InvalidInput("--weights: " + std::to_string(given.size()) + " weights for " +
                       std::to_string(frames.size()) + " frames");
  for (size_t i = 0; i < frames.size(); ++i) {
    if (!frames[i].ok) continue;
    est.frames.push_back(static_cast<int>(i));
    fitted.push_back(frames[i].fitted);
    if (!given.empty()) confidence.push_back(given[i]);
  }
  if (fitted.empty()) throw InvalidInput("no frame was fitted successfully; nothing to restrict");

  RestrictionOptions ro = options_.restriction;
  ro.confidence = confidence;
  if (options_.posture_offsets) {
    for (int i : est.frames) {
      const Posture& p = frames[static_cast<size_t>(i)].posture;
      ro.posture_offsets.push_back(
          posture_offsets(pose_template(model_.rigged, p), model_.rigged.V, p.scale, topo_));
    }
  }
  // The skeleton anchor holds the model's regressed joints (DESIGN §5).
  ro.reconstruction.anchor =
      ro.reconstruction.anchor_weight > 0 ? &model_.joint_regressor.weights : nullptr;
  const auto scale = [this](const Vertices& V, const Faces&) { return scale_of(V); };
  const RestrictionResult r = restrict_to_shape_space(model_.shape_space, topo_, fitted, scale, ro);
  est.z = r.z;
  est.mean = r.mean;
  est.bounded = r.bounded;
  est.scale_of_z = est.scale = r.scale;
  // Frame k of `fitted`: its posture on the subject's rig, its confidence weight, a mesh of it
  // un-skinned to the standard posture (which also removes the root transform, scale included).
  std::vector<Posture> postures;
  for (int i : est.frames) postures.push_back(frames[static_cast<size_t>(i)].posture);
  const SubjectRig rig = subject_rig(fitted, postures, confidence);
  const auto posture = [&](size_t k) -> const Posture& { return rig.postures[k]; };
  const auto weight = [&](size_t k) { return confidence.empty() ? 1.0 : confidence[k]; };
  const auto unskinned = [&](const Vertices& V, size_t k) {
    return unskin_vertices(V, rig.rig.weights, bone_transforms(rig.rig.skeleton, posture(k)));
  };
  // The fitted frames un-skinned: the scale source and the standard body's point use them.
  std::vector<Vertices> fitted_unskinned;
  for (size_t k = 0; k < fitted.size(); ++k) fitted_unskinned.push_back(unskinned(fitted[k], k));
  // Target s of every frame's body; r.frames[k] has s = r.scale.
  std::vector<double> frame_target(fitted.size(), r.scale);
  if (options_.scale_source == ScaleSource::kUnposedFrames) {
    // s of the weighted mean of the un-skinned frames, each with its posture's scale put back
    // (DESIGN §5): a frame's own s also measures its skinning creases (the mean's is 1–1.5 %
    // shorter), and the body it sizes is as smooth as the mean.
    Vertices mean = Vertices::Zero(fitted_unskinned.front().rows(), 3);
    double wsum = 0;
    for (size_t k = 0; k < fitted.size(); ++k) {
      mean += weight(k) * unskin_at_size(rig.rig, posture(k), fitted[k]);
      wsum += weight(k);
    }
    if (wsum > 0) est.scale = scale_of(mean / wsum);
    for (size_t k = 0; k < fitted.size(); ++k) {
      const double unposed = scale_of(fitted_unskinned[k]) * posture(k).scale;
      frame_target[k] = est.scale * r.frame_scales[k] / unposed;
    }
  }

  const double per_frame = seconds_since(t0) / static_cast<double>(fitted.size());
  // The scan term: inside its scan (dressed) or onto it (minimal), the scan as steps 1–3 see it
  // (filtered; fit/scan_term.h, DESIGN §5). The frames are independent and each factorisation
  // runs on one core, so the frames share the cores; the time is reported per frame on average.
  const auto t_inside = Clock::now();
  std::vector<std::exception_ptr> errors(est.frames.size());
#pragma omp parallel for schedule(dynamic, 1)
  for (size_t k = 0; k < est.frames.size(); ++k) {
    try {
      FrameFit& f = frames[static_cast<size_t>(est.frames[k])];
      f.body = r.frames[k].V;
      if (frame_target[k] != r.scale) {
        const Eigen::RowVector3d c = f.body.colwise().mean();
        f.body = ((f.body.rowwise() - c) * (frame_target[k] / r.scale)).rowwise() + c;
      }
      const Mesh scan = scan_of(static_cast<size_t>(est.frames[k]));
      const ScanIndex index(scan);
      distance_to_scan(f.body, index, f.space_mean_distance, f.space_p95_distance);
      if (options_.scan_term.weight > 0) {
        const Mesh filtered = filter(scan);
        f.body = apply_scan_term(f.body, topo_, ScanIndex(filtered.V.rows() ? filtered : scan),
                                 options_.scan_term);
      }
      f.restriction_summary = r.frames[k].message;
      distance_to_scan(f.body, index, f.mean_distance, f.p95_distance);
    } catch (...) {
      errors[k] = std::current_exception();
    }
  }
  for (const std::exception_ptr& e : errors)
    if (e) std::rethrow_exception(e);
  const double inside_per_frame = seconds_since(t_inside) / static_cast<double>(fitted.size());
  for (int i : est.frames)
    frames[static_cast<size_t>(i)].seconds.restriction = per_frame + inside_per_frame;

  // The body in the standard posture (DESIGN §5). Its point of the space is the projection of
  // the fitted frames un-skinned to the standard posture (bounded like z): projected in their
  // postures, the localised coordinates of bent hips read as wider hips, which deformed in the
  // standard posture added 4 cm to the hip girth (docs/RESULTS.md, "Design decisions"). E_human
  // deforms the weighted mean of the restricted frame bodies, un-skinned, to that point (the
  // E_human of the frames, without their skeleton anchor: the un-skinned joints are what it
  // corrects), then the result is scaled to s. Started from the data rather than from the
  // template, it keeps what the space does not represent. Un-skinning removes the root
  // transform, so the body lands on the template's place.
  Vertices fitted_standard = Vertices::Zero(model_.rigged.V.rows(), 3);
  Vertices start = Vertices::Zero(model_.rigged.V.rows(), 3);
  double wsum = 0;
  for (size_t k = 0; k < est.frames.size(); ++k) {
    fitted_standard += weight(k) * fitted_unskinned[k];
    start += weight(k) * unskinned(frames[static_cast<size_t>(est.frames[k])].body, k);
    wsum += weight(k);
  }
  fitted_standard /= wsum;
  start /= wsum;
  bool bounded = false;
  est.z_standard = bound_to_ellipsoid(
      model_.shape_space.project(fitted_standard, topo_, scale_of(fitted_standard)),
      model_.shape_space.variances, ro.bound_for(model_.shape_space.num_components()), &bounded);
  est.bounded = est.bounded || bounded;
  Vertices omega;
  double s_z = 0;
  model_.shape_space.reconstruct(est.z_standard, omega, s_z);
  ReconstructionOptions rec = ro.reconstruction;
  rec.anchor = nullptr;
  rec.target_scale = est.scale;
  rec.average_geodesic_distance = scale;
  est.body_standard = reconstruct_from_coordinates(start, topo_, omega, rec).V;
  est.skeleton = model_.joint_regressor.apply(est.body_standard);
  est.measurements = measure_standard_posture(est.body_standard, model_.measurement);
  est.seconds = seconds_since(t0);
  return est;
}

std::string FitRun::summary() const {
  std::ostringstream s;
  double total = 0;
  for (const FrameFit& f : frames) total += f.seconds.total();
  s << frames.size() - static_cast<size_t>(failed) << " of " << frames.size()
    << " frames fitted; height " << shape.measurements.height << " m, chest "
    << shape.measurements.chest << " m, waist " << shape.measurements.waist << " m, hip "
    << shape.measurements.hip << " m" << (shape.bounded ? " (shape bounded to 3 sigma)" : "")
    << "; " << (frames.empty() ? 0.0 : total / static_cast<double>(frames.size()))
    << " s per frame";
  return s.str();
}

FitRun fit_scans(const Fitter& fitter, const std::vector<Mesh>& scans,
                 const std::vector<LandmarkPositions>& given, const FitCallbacks& callbacks) {
  const auto n = static_cast<int>(scans.size());
  if (n == 0) throw InvalidInput("fit: no scans");
  const bool postures = fitter.options().mode == FitMode::kPostures;
  if (given.empty()) throw InvalidInput("fit: no landmarks given");
  if (postures && static_cast<int>(given.size()) != n)
    throw InvalidInput("fit: postures mode needs landmarks for every scan (" +
                       std::to_string(given.size()) + " sets for " + std::to_string(n) + " scans)");
  // The fit runs in the template's frame (fit/canonical_frame.h, DESIGN §6 "Frame"): scans and
  // landmarks are moved by the rigid motion that takes the given landmarks onto the template's
  // (one motion for a sequence, from its first frame's; one per static scan) and rounded to
  // kFrameGrid; the frames are handed to the callbacks and returned in the input's frame. The
  // standard-posture body, un-skinned to the template's place, needs no move.
  const Skeleton& skeleton = fitter.model().rigged.skeleton;
  const auto to_template = [&](const LandmarkPositions& l) {
    // Non-finite landmarks are refused, naming the landmark, by step 1.
    return l.allFinite() ? motion_to_template(fitter.model().rigged, l) : RigidMotion{};
  };
  std::vector<RigidMotion> motion(static_cast<size_t>(n), to_template(given.front()));
  for (int i = 1; postures && i < n; ++i) motion[size_t(i)] = to_template(given[size_t(i)]);
  // Each scan is moved when a step needs it, not held moved for the whole run: on a long
  // sequence of fine scans the copies were most of the memory.
  const auto moved_scan = [&](size_t i) { return on_frame_grid(motion[i].apply(scans[i])); };
  const auto back = [&](const FrameFit& f, size_t i) {
    return moved(f, motion[i].inverse(), skeleton);
  };

  FitRun run;
  run.frames.reserve(static_cast<size_t>(n));  // `previous` points into it
  const FrameFit* previous = nullptr;
  const FrameFit* before = nullptr;  // the successful frame before `previous`
  for (int i = 0; i < n; ++i) {
    const RigidMotion& m = motion[static_cast<size_t>(i)];
    std::optional<FrameFit> f;
    if (callbacks.load) f = callbacks.load(i);
    const bool resumed = f.has_value();
    if (f) {
      f = frame_on_grid(moved(std::move(*f), m, skeleton));
    } else {
      std::optional<LandmarkPositions> lm;
      if (postures || i == 0) lm = on_frame_grid(m.apply(given[static_cast<size_t>(i)]));
      if (!lm && !previous) {
        f = FrameFit{};
        f->index = i;
        f->failure = "no landmarks: every earlier frame failed, nothing to track from";
      } else {
        f = frame_on_grid(
            fitter.fit_frame(moved_scan(static_cast<size_t>(i)), i, lm, previous, before));
      }
    }
    run.frames.push_back(std::move(*f));
    if (run.frames.back().ok) {
      before = previous;
      previous = &run.frames.back();
    }
    run.failed += run.frames.back().ok ? 0 : 1;
    if (callbacks.finished) callbacks.finished(back(run.frames.back(), size_t(i)), resumed);
  }
  run.shape = fitter.restrict(run.frames, moved_scan);
  for (size_t i = 0; i < run.frames.size(); ++i) run.frames[i] = back(run.frames[i], i);
  return run;
}

}  // namespace bodyshape
