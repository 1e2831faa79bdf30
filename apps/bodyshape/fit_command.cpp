// The fit itself, as `bodyshape fit` and `bodyshape batch` run it (fit_command.h; docs/FIT.md).
#include "fit_command.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <iostream>
#include <memory>
#include <optional>
#include <sstream>

#include "bodyshape/core/error.h"
#include "bodyshape/fit/fit_io.h"
#include "bodyshape/fit/pipeline.h"
#include "bodyshape/fit/quality.h"
#include "bodyshape/fit/scan_input.h"
#include "bodyshape/io/mesh_io.h"
#include "bodyshape/io/output_folder.h"
#include "bodyshape/model/sscape_model.h"
#include "bodyshape/sscape/pipeline.h"
#include "commands.h"
#include "progress.h"

namespace bodyshape::cli {

namespace fs = std::filesystem;

double default_max_landmark_distance() {
  const FitOptions defaults;
  return defaults.snap.max_distance;
}

int default_scan_smoothing() {
  const FitOptions defaults;
  return defaults.scan_smoothing_iterations;
}

std::vector<double> parse_weights(const std::string& text, const std::string& name) {
  std::vector<double> w;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ',')) {
    size_t used = 0;
    double v = 0;
    try {
      v = std::stod(item, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used != item.size() || !std::isfinite(v) || v < 0)
      throw InvalidInput(name + ": '" + item + "' is not a non-negative number");
    w.push_back(v);
  }
  if (std::all_of(w.begin(), w.end(), [](double x) { return x == 0; }))
    throw InvalidInput(name + ": all weights are zero; give at least one frame a weight > 0");
  return w;
}

void run_fit(const FitRequest& r, std::ostream& report) {
  const bool quiet = global_flags().quiet;
  const fs::path out = r.out;
  const fs::path state = out / "state";
  const bool sscape = r.method == "sscape";
  if (sscape && r.resume)
    throw InvalidInput(
        "fit: --resume is not supported with --method sscape (its frames are "
        "fitted jointly, there is no per-frame state to resume from)");
  if (sscape && (!r.weights.empty() || r.no_shape || r.preset != "default" || r.clothing_given))
    throw InvalidInput(
        "fit: --preset, --clothing, --weights and --no-shape apply to --method ours only");
  FitOptions fo = FitOptions::preset(r.preset);
  fo.mode = parse_fit_mode(r.mode);
  fo.clothing = parse_clothing(r.clothing);
  fo.fit_shape = !r.no_shape;
  fo.snap.max_distance = r.max_landmark_distance;
  if (r.scan_smoothing) fo.scan_smoothing_iterations = *r.scan_smoothing;
  fo.restriction.confidence = r.weights;
  const int n = static_cast<int>(r.frames.size());
  if (!fo.restriction.confidence.empty() && int(fo.restriction.confidence.size()) != n)
    throw InvalidInput("--weights: " + std::to_string(fo.restriction.confidence.size()) +
                       " weights for " + std::to_string(n) + " frames");
  fo.validate();

  // Inputs first, all of them, so a bad file stops the run before hours of fitting.
  std::vector<LandmarkPositions> given = read_landmarks(r.landmarks);
  std::vector<Mesh> scans;
  std::vector<double> factors;
  for (const std::string& file : r.frames) {
    PreparedScan p = prepare_scan(read_mesh(file), file);
    for (const std::string& m : p.messages) std::cerr << "fit: " << m << "\n";
    scans.push_back(std::move(p.mesh));
    factors.push_back(p.unit_factor);
  }
  for (const std::string& note : check_fit_landmarks(
           given, scans, factors, r.frames, fo.mode == FitMode::kPostures, r.landmarks, true))
    if (!quiet) std::cerr << "fit: " << note << "\n";

  // The model, then the output folder: taken only now, so that bad input never clears it
  // (--force).
  std::optional<SscapeModelFile> sscape_model;
  std::optional<Model> main_model;
  if (sscape)
    sscape_model = read_sscape_model(r.model);
  else
    main_model = read_model(r.model);
  const OutputFolder folder(out, r.resume  ? OutputFolder::Mode::kResume
                                 : r.force ? OutputFolder::Mode::kForce
                                           : OutputFolder::Mode::kFresh);
  if (sscape) {
    const SscapeModelFile& model = *sscape_model;
    SscapeScansOptions so;
    so.mode = fo.mode;
    so.snap = fo.snap;
    // One bar per stage (tracking a sequence's landmarks, then the joint fit).
    std::string stage_shown;
    std::unique_ptr<Progress> bar;
    so.progress = [&](const std::string& stage, int done, int total) {
      if (stage != stage_shown) {
        if (bar) bar->finish();
        stage_shown = stage;
        bar = std::make_unique<Progress>(stage, total);
      }
      bar->update(done);
    };
    if (!quiet)
      std::cerr << "fit (S-SCAPE): " << n << " scans, mode " << to_string(fo.mode) << "\n";
    const FitRun run = fit_sscape_scans(model, scans, given, so);
    if (bar) bar->finish();
    FitOutputInfo info;
    info.mode = fo.mode;
    info.model = r.model;
    info.scans = r.frames;
    info.method = "sscape";
    write_fit_result(out, run, model.sscape.rigged.F, info);
    const Measurements& m = run.shape.measurements;
    report << "fit (S-SCAPE): " << n - run.failed << " of " << n << " frames fitted; height "
           << m.height << " m, chest " << m.chest << " m, waist " << m.waist << " m, hip " << m.hip
           << " m" << (run.shape.bounded ? " (a coefficient at 3σ)" : "") << "\nresults in "
           << out.string() << "\n";
    return;
  }
  const Model& model = *main_model;
  fs::create_directories(state);
  const Fitter fitter(model, fo);
  const Faces& F = model.rigged.F;
  Progress bar("fit", n);
  FitCallbacks cb;
  if (r.resume) {
    cb.load = [&](int i) {
      return load_frame_state(state, i, r.frames[size_t(i)], scans[size_t(i)], F);
    };
  }
  cb.finished = [&](const FrameFit& f, bool resumed) {
    if (!resumed) save_frame_state(state, f, r.frames[size_t(f.index)], scans[size_t(f.index)], F);
    std::ostringstream note;
    if (resumed) note << "resumed ";
    // The distance of T_i after step 3; result.json's mean_distance is that of the body after
    // step 4, restricted to the shape space, and so larger (docs/FIT.md).
    if (f.ok)
      note << "frame " << f.index << ": " << f.seconds.total() << " s, " << f.mean_distance * 1000
           << " mm to scan after step 3";
    else
      note << "frame " << f.index << " FAILED";
    bar.update(f.index + 1, note.str());
    if (!quiet && !f.ok)
      std::cerr << "\nfit: frame " << f.index << " failed: " << f.failure << "\n";
  };
  if (!quiet) std::cerr << "fit: " << n << " scans, mode " << to_string(fo.mode) << "\n";
  const FitRun run = fit_scans(fitter, scans, given, cb);
  bar.finish();
  const ShapeEstimate& est = run.shape;

  const FitQuality quality = assess_fit(fitter, run, scans);
  FitOutputInfo info;
  info.mode = fo.mode;
  info.model = r.model;
  info.scans = r.frames;
  info.clothing = fo.clothing;
  info.quality = quality_json(quality);
  write_fit_result(out, run, F, info);
  for (const std::string& w : quality.warnings()) std::cerr << "fit: warning: " << w << "\n";
  const int failed = run.failed;
  const Measurements& m = est.measurements;
  report << "fit: " << n - failed << " of " << n << " frames fitted"
         << (failed ? " (" + std::to_string(failed) + " failed, see result.json)" : "")
         << "; height " << m.height << " m, chest " << m.chest << " m, waist " << m.waist
         << " m, hip " << m.hip << " m" << (est.bounded ? " (shape bounded to 3σ)" : "")
         << "\nresults in " << out.string() << "\n";
}

}  // namespace bodyshape::cli
