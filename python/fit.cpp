// fit(): the four fitting steps (paper §5) on scans given as arrays or files, with the input
// preparation of `bodyshape fit` (apps/bodyshape/cmd_fit.cpp) so that the same input gives the
// same result: scans checked, converted to metres and cleared of debris (prepare_scan),
// landmarks in a scan's wrong unit converted, mirrored landmarks refused. The library has no
// single function for that preparation; it is repeated here, step for step.
#include <pybind11/functional.h>
#include <pybind11/stl.h>
#include <pybind11/stl/filesystem.h>

#include <algorithm>
#include <cmath>
#include <optional>
#include <set>

#include "bindings.h"
#include "bodyshape/core/error.h"
#include "bodyshape/fit/fit_io.h"
#include "bodyshape/fit/pipeline.h"
#include "bodyshape/fit/quality.h"
#include "bodyshape/fit/scan_input.h"
#include "bodyshape/io/mesh_io.h"
#include "bodyshape/model/model.h"
#include "convert.h"

namespace bodyshape::py {

namespace {

/// A finished fit with what saving it needs.
struct FitResultData {
  FitRun run;
  FitQuality quality;
  Faces F;
  FitMode mode = FitMode::kSequence;
  Clothing clothing = Clothing::kDressed;
  std::string model;               ///< the model's file, if fit() was given one
  std::vector<std::string> scans;  ///< file names, or "scans[i]" for arrays
  std::vector<std::string> messages;
};

const std::set<std::string> kOptions = {"preset",    "clothing",       "weights",
                                        "fit_shape", "scan_smoothing", "max_landmark_distance",
                                        "progress"};

std::string known_options() {
  std::string s;
  for (const std::string& o : kOptions) s += (s.empty() ? "" : ", ") + o;
  return s;
}

// A real number given for `key`; InvalidInput naming it otherwise.
double real_option(const pyb::object& v, const std::string& key, const std::string& expected) {
  if (pyb::isinstance<pyb::bool_>(v) || pyb::isinstance<pyb::str>(v))
    throw InvalidInput(key + ": expected " + expected + ", got " +
                       pyb::repr(v).cast<std::string>());
  try {
    return v.cast<double>();
  } catch (const pyb::cast_error&) {
    throw InvalidInput(key + ": expected " + expected + ", got " +
                       pyb::repr(v).cast<std::string>());
  }
}

// FitOptions from fit()'s keyword options, as `bodyshape fit` makes them from its flags.
FitOptions fit_options(FitMode mode, const pyb::kwargs& kw, int n, pyb::object& progress) {
  for (const auto& item : kw) {
    const std::string key = pyb::str(item.first).cast<std::string>();
    if (!kOptions.count(key))
      throw InvalidInput("fit: unknown option '" + key + "' (options: " + known_options() + ")");
  }
  const std::string preset =
      kw.contains("preset") ? pyb::str(kw["preset"]).cast<std::string>() : "default";
  FitOptions fo = FitOptions::preset(preset);
  fo.mode = mode;
  if (kw.contains("clothing")) {
    const pyb::object v = kw["clothing"];
    if (!pyb::isinstance<pyb::str>(v))
      throw InvalidInput("clothing: expected 'dressed' or 'minimal', got " +
                         pyb::repr(v).cast<std::string>());
    fo.clothing = parse_clothing(v.cast<std::string>());
  }
  if (kw.contains("fit_shape")) {
    const pyb::object v = kw["fit_shape"];
    if (!pyb::isinstance<pyb::bool_>(v))
      throw InvalidInput("fit_shape: expected True or False, got " +
                         pyb::repr(v).cast<std::string>());
    fo.fit_shape = v.cast<bool>();
  }
  if (kw.contains("scan_smoothing")) {
    const pyb::object v = kw["scan_smoothing"];
    if (!pyb::isinstance<pyb::int_>(v) || v.cast<long long>() < 0 || v.cast<long long>() > 100)
      throw InvalidInput("scan_smoothing: expected an integer in [0, 100], got " +
                         pyb::repr(v).cast<std::string>());
    fo.scan_smoothing_iterations = v.cast<int>();
  }
  if (kw.contains("max_landmark_distance")) {
    const double d =
        real_option(kw["max_landmark_distance"], "max_landmark_distance", "metres in [0.001, 1]");
    if (!(d >= 0.001 && d <= 1.0))
      throw InvalidInput("max_landmark_distance: expected metres in [0.001, 1], got " +
                         std::to_string(d));
    fo.snap.max_distance = d;
  }
  if (kw.contains("weights") && !kw["weights"].is_none()) {
    const pyb::object given = kw["weights"];
    if (!pyb::isinstance<pyb::sequence>(given) || pyb::isinstance<pyb::str>(given))
      throw InvalidInput("weights: expected a list of non-negative numbers, one per scan, got " +
                         pyb::repr(given).cast<std::string>());
    std::vector<double> w;
    for (const auto& x : given) {
      const double v = real_option(pyb::reinterpret_borrow<pyb::object>(x), "weights",
                                   "non-negative numbers, one per scan");
      if (!std::isfinite(v) || v < 0)
        throw InvalidInput("weights: " + pyb::repr(x).cast<std::string>() +
                           " is not a non-negative number");
      w.push_back(v);
    }
    if (std::all_of(w.begin(), w.end(), [](double x) { return x == 0; }))
      throw InvalidInput("weights: all weights are zero; give at least one frame a weight > 0");
    if (int(w.size()) != n)
      throw InvalidInput("weights: " + std::to_string(w.size()) + " weights for " +
                         std::to_string(n) + " frames");
    fo.restriction.confidence = std::move(w);
  }
  if (kw.contains("progress") && !kw["progress"].is_none()) {
    progress = kw["progress"];
    if (!PyCallable_Check(progress.ptr()))
      throw InvalidInput("progress: expected a callable progress(frame: FrameResult)");
  }
  fo.validate();
  return fo;
}

pyb::list frame_bodies(const FitResultData& r) {
  pyb::list l;
  for (const FrameFit& f : r.run.frames)
    l.append(f.ok ? pyb::object(vertices_to_numpy(f.body)) : pyb::none());
  return l;
}

pyb::dict timings(const FitResultData& r) {
  StageSeconds sum;
  pyb::list frames;
  for (const FrameFit& f : r.run.frames) {
    sum.landmarks += f.seconds.landmarks;
    sum.posture += f.seconds.posture;
    sum.shape += f.seconds.shape;
    sum.restriction += f.seconds.restriction;
    frames.append(seconds_to_python(f.seconds));
  }
  pyb::dict d = seconds_to_python(sum);
  d["shape_estimate"] = r.run.shape.seconds;
  d["frames"] = frames;
  return d;
}

pyb::dict shape_estimate(const ShapeEstimate& s) {
  pyb::dict d;
  d["coefficients"] = vector_to_numpy(s.z);
  d["mean_before_bound"] = vector_to_numpy(s.mean);
  d["standard_coefficients"] = vector_to_numpy(s.z_standard);
  d["bounded"] = s.bounded;
  d["scale"] = s.scale;
  d["scale_of_coefficients"] = s.scale_of_z;
  d["frames_used"] = s.frames;
  d["seconds"] = s.seconds;
  return d;
}

FitResultData run_fit(const pyb::object& model_obj, const pyb::object& scans_obj,
                      const pyb::object& landmarks_obj, const std::string& mode_name,
                      const pyb::kwargs& kw) {
  FitResultData r;
  std::optional<Model> loaded;
  if (is_path_like(model_obj)) {
    r.model = path_string(model_obj);
    loaded = read_model(r.model);
  } else if (!pyb::isinstance<Model>(model_obj)) {
    throw InvalidInput("model: expected a bodyshape.Model or a model file name");
  }
  const Model& model = loaded ? *loaded : model_obj.cast<const Model&>();
  r.mode = parse_fit_mode(mode_name);

  if (is_path_like(scans_obj) || !pyb::isinstance<pyb::sequence>(scans_obj) ||
      pyb::len(scans_obj) == 0)
    throw InvalidInput("scans: expected a non-empty list of (V, F) pairs or file names");
  const pyb::sequence scan_seq = pyb::reinterpret_borrow<pyb::sequence>(scans_obj);
  const int n = static_cast<int>(pyb::len(scan_seq));
  pyb::object progress = pyb::none();
  const FitOptions fo = fit_options(r.mode, kw, n, progress);
  r.clothing = fo.clothing;

  // Inputs first, all of them, as the CLI: landmarks, then every scan.
  std::string landmark_file;
  std::vector<LandmarkPositions> given =
      landmark_sets_from_python(landmarks_obj, "landmarks", &landmark_file);
  const std::string landmark_source = landmark_file.empty() ? "landmarks" : landmark_file;
  std::vector<Mesh> scans;
  std::vector<double> factors;
  for (int i = 0; i < n; ++i) {
    const pyb::object item = scan_seq[size_t(i)];
    const bool file = is_path_like(item);
    const std::string name = file ? path_string(item) : "scans[" + std::to_string(i) + "]";
    Mesh mesh = file ? read_mesh(name) : mesh_from_python(item, name);
    PreparedScan p = prepare_scan(std::move(mesh), name);
    for (const std::string& msg : p.messages) r.messages.push_back(msg);
    scans.push_back(std::move(p.mesh));
    factors.push_back(p.unit_factor);
    r.scans.push_back(name);
  }
  for (std::string& note :
       check_fit_landmarks(given, scans, factors, r.scans, r.mode == FitMode::kPostures,
                           landmark_source, !landmark_file.empty()))
    r.messages.push_back(std::move(note));

  r.F = model.rigged.F;
  FitCallbacks cb;
  if (!progress.is_none()) {
    cb.finished = [&progress](const FrameFit& f, bool) {
      pyb::gil_scoped_acquire acquire;
      progress(f);
    };
  }
  pyb::gil_scoped_release release;
  const Fitter fitter(model, fo);
  r.run = fit_scans(fitter, scans, given, cb);
  r.quality = assess_fit(fitter, r.run, scans);
  return r;
}

}  // namespace

void bind_fit(pyb::module_& m) {
  pyb::class_<FrameFit>(m, "FrameResult",
                        "One frame (scan) of a fit: steps 1-3 and the body after step 4.")
      .def_readonly("index", &FrameFit::index, "0-based index of the scan.")
      .def_readonly("ok", &FrameFit::ok, "Whether the frame was fitted.")
      .def_readonly("failure", &FrameFit::failure, "Why it failed ('' if ok).")
      .def_readonly("landmarks_given", &FrameFit::landmarks_given,
                    "Whether its landmarks were given (else predicted, step 1).")
      .def_property_readonly(
          "landmarks", [](const FrameFit& f) { return landmarks_to_python(f.landmarks); },
          "Step 1: the given or predicted landmarks, dict name -> (3,) float64, metres.")
      .def_property_readonly(
          "fitted_landmarks",
          [](const FrameFit& f) { return landmarks_to_python(f.fitted_landmarks); },
          "The fitted body's landmark vertices snapped to the scan, dict name -> (3,), metres.")
      .def_property_readonly(
          "posture", [](const FrameFit& f) { return posture_to_python(f.posture); },
          "Step 2: dict root_rotation (3,) axis-angle radians, scale, translation (3,) metres, "
          "rotations (17, 3) in BONE_NAMES order, vector (55,).")
      .def_property_readonly(
          "body",
          [](const FrameFit& f) {
            return f.ok ? pyb::object(vertices_to_numpy(f.body)) : pyb::none();
          },
          "(n, 3) float64, metres: the estimated body in this frame's posture (None if "
          "failed).")
      .def_property_readonly(
          "fitted", [](const FrameFit& f) { return vertices_to_numpy(f.fitted); },
          "(n, 3) float64, metres: T_i after step 3, before the restriction to one shape.")
      .def_readonly("mean_distance", &FrameFit::mean_distance,
                    "Mean distance of the body's vertices to the scan, metres.")
      .def_readonly("p95_distance", &FrameFit::p95_distance, "95th percentile of it, metres.")
      .def_readonly("space_mean_distance", &FrameFit::space_mean_distance,
                    "Mean distance to the scan of the restricted body before step 4's scan "
                    "term, metres.")
      .def_readonly("space_p95_distance", &FrameFit::space_p95_distance,
                    "95th percentile of it, metres.")
      .def_property_readonly(
          "seconds", [](const FrameFit& f) { return seconds_to_python(f.seconds); },
          "Wall seconds per step: landmarks, posture, shape, restriction, total.")
      .def("__repr__", [](const FrameFit& f) {
        return "<bodyshape.FrameResult " + std::to_string(f.index) +
               (f.ok ? " ok" : " failed: " + f.failure) + ">";
      });

  pyb::class_<FitResultData>(m, "FitResult",
                             "The result of fit(): one body shape for all scans, a body and "
                             "posture per scan, measurements, quality flags, timings. Arrays are "
                             "copies; bodies share `faces`.")
      .def_property_readonly(
          "body_standard",
          [](const FitResultData& r) { return vertices_to_numpy(r.run.shape.body_standard); },
          "(n, 3) float64, metres: the estimated body in the standard posture.")
      .def_property_readonly(
          "faces", [](const FitResultData& r) { return faces_to_numpy(r.F); },
          "(m, 3) int32: the faces of every body (the model's template).")
      .def_property_readonly(
          "frames",
          [](const FitResultData& r) {
            pyb::list l;
            for (const FrameFit& f : r.run.frames) l.append(pyb::cast(f));
            return l;
          },
          "list of FrameResult, one per scan.")
      .def_property_readonly("bodies", frame_bodies,
                             "list of (n, 3) float64 (metres), the body in each scan's "
                             "posture; None for a failed frame.")
      .def_property_readonly(
          "postures",
          [](const FitResultData& r) {
            pyb::list l;
            for (const FrameFit& f : r.run.frames) l.append(posture_to_python(f.posture));
            return l;
          },
          "list of posture dicts (see FrameResult.posture), one per scan.")
      .def_property_readonly(
          "measurements",
          [](const FitResultData& r) { return measurements_to_python(r.run.shape.measurements); },
          "{'height', 'chest', 'waist', 'hip'} of body_standard, metres.")
      .def_property_readonly(
          "joints",
          [](const FitResultData& r) { return matrix_to_numpy(r.run.shape.skeleton.joints); },
          "(18, 3) float64, metres: the joints of body_standard, in JOINT_NAMES order.")
      .def_property_readonly(
          "shape", [](const FitResultData& r) { return shape_estimate(r.run.shape); },
          "The shape estimate of step 4: coefficients (c,), bounded, scale (metres), ...")
      .def_property_readonly(
          "quality", [](const FitResultData& r) { return json_to_python(quality_json(r.quality)); },
          "Quality flags as in result.json (docs/FIT.md): {'flags', 'values', 'thresholds', "
          "'warnings'}.")
      .def_property_readonly(
          "warnings", [](const FitResultData& r) { return r.quality.warnings(); },
          "list of str: one sentence per raised quality flag.")
      .def_property_readonly("timings", timings,
                             "Wall seconds summed over the frames per step (landmarks, posture, "
                             "shape, restriction, total), shape_estimate, and 'frames': per "
                             "frame.")
      .def_property_readonly(
          "failed", [](const FitResultData& r) { return r.run.failed; }, "Frames that failed.")
      .def_readonly("messages", &FitResultData::messages,
                    "Notes on the input (unit conversion, dropped debris) as the CLI prints.")
      .def_property_readonly(
          "summary", [](const FitResultData& r) { return r.run.summary(); }, "One-line summary.")
      .def(
          "save",
          [](const FitResultData& r, const std::filesystem::path& dir) {
            FitOutputInfo info;
            info.mode = r.mode;
            info.clothing = r.clothing;
            info.model = r.model;
            info.scans = r.scans;
            info.quality = quality_json(r.quality);
            write_fit_result(dir, r.run, r.F, info);
          },
          pyb::arg("dir"),
          "save(dir) -> None\n\nWrites the files of `bodyshape fit` (docs/FIT.md) into dir: "
          "result.json, body_standard.ply, frames/NNN.ply, motion.bvh.")
      .def("__repr__", [](const FitResultData& r) {
        const Measurements& s = r.run.shape.measurements;
        return "<bodyshape.FitResult " + std::to_string(r.run.frames.size()) + " frames, " +
               std::to_string(r.run.failed) + " failed, height " + std::to_string(s.height) + " m>";
      });

  m.def("fit", &run_fit, pyb::arg("model"), pyb::arg("scans"), pyb::arg("landmarks"),
        pyb::arg("mode") = "sequence",
        "fit(model, scans, landmarks, mode='sequence', **options) -> FitResult\n\n"
        "Estimates the body shape and posture under the clothes (paper §5), as `bodyshape fit` "
        "does with the same input.\n\n"
        "model: a Model or a model file name.\n"
        "scans: list of (V, F) pairs (V (n_i, 3) float64 metres, F (m_i, 3) integer) or of "
        "file names (PLY/OBJ); scans in cm or mm are converted, debris is dropped.\n"
        "landmarks: the 14 landmarks as a dict name -> (3,) (metres) or a (14, 3) array, a "
        "list of those (one per scan), or a landmark file name. 'sequence': the first scan's "
        "set is used and the others are predicted; 'postures': one set per scan.\n"
        "mode: 'sequence' (frames of a motion in temporal order) or 'postures' (static scans "
        "of one person).\n"
        "options: preset='default'|'paper'; clothing='dressed'|'minimal'; weights=[w_i >= 0] per "
        "scan; fit_shape=True; "
        "scan_smoothing=5 (Taubin steps, 0 = raw scans); max_landmark_distance=0.05 (metres); "
        "progress=callable(FrameResult) called after each frame.\n"
        "Raises ValueError naming the argument or option for bad input (landmarks far from "
        "the scan, wrong shapes, mirrored landmarks, unknown options), OSError for files. "
        "Releases the GIL while fitting.");
}

}  // namespace bodyshape::py
