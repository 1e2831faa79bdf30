// `bodyshape fit`: the product — body shape and posture of a person from a sequence of scans or
// from static scans in several postures (paper §5, DESIGN §6). Writes DIR/result.json,
// DIR/body_standard.ply, DIR/frames/NNN.ply and DIR/motion.bvh (docs/FIT.md). Each finished frame
// is saved under DIR/state/ so that an interrupted run continues with --resume. --method sscape
// fits the S-SCAPE baseline (DESIGN §7) to the same inputs and writes the same files.
#include <algorithm>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>

#include "bodyshape/core/error.h"
#include "bodyshape/fit/fit_io.h"
#include "bodyshape/fit/pipeline.h"
#include "bodyshape/fit/quality.h"
#include "bodyshape/fit/scan_input.h"
#include "bodyshape/io/atomic_file.h"
#include "bodyshape/io/mesh_io.h"
#include "bodyshape/io/output_folder.h"
#include "bodyshape/model/sscape_model.h"
#include "bodyshape/skeleton/bvh.h"
#include "bodyshape/sscape/pipeline.h"
#include "commands.h"
#include "progress.h"

namespace bodyshape::cli {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

std::vector<double> parse_weights(const std::string& text) {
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
      throw InvalidInput("--weights: '" + item + "' is not a non-negative number");
    w.push_back(v);
  }
  if (std::all_of(w.begin(), w.end(), [](double x) { return x == 0; }))
    throw InvalidInput("--weights: all weights are zero; give at least one frame a weight > 0");
  return w;
}

const CommandRegistrar kFit(300, [](CLI::App& app) {
  struct Args {
    std::string model, landmarks, out, mode = "sequence", weights, method = "ours",
                                       preset = "default", clothing = "dressed";
    std::vector<std::string> frames;
    bool resume = false, force = false, no_shape = false;
    double snap = 0;
    int scan_smoothing = 0;
  };
  auto a = std::make_shared<Args>();
  {
    const FitOptions defaults;
    a->snap = defaults.snap.max_distance;
    a->scan_smoothing = defaults.scan_smoothing_iterations;
  }
  auto* cmd = app.add_subcommand(
      "fit", "Estimate the body shape and posture of a dressed person from scans (paper §5)");
  cmd->add_option("--model,-m", a->model,
                  "Model file written by `bodyshape train` (with the same --method)")
      ->required()
      ->check(CLI::ExistingFile);
  cmd->add_option("--method", a->method,
                  "ours: the paper's method; sscape: the S-SCAPE baseline (DESIGN §7; joint fit "
                  "of all frames, sequence landmarks tracked by the previous frame's posture; "
                  "--preset, --clothing, --weights, --no-shape and --resume do not apply)")
      ->capture_default_str()
      ->check(CLI::IsMember({"ours", "sscape"}));
  cmd->add_option("--landmarks,-l", a->landmarks,
                  "Landmark file (docs/LANDMARKS.md): the 14 landmarks of the first frame "
                  "(sequence) or of every scan (postures); a set with left and right swapped "
                  "is refused")
      ->required()
      ->check(CLI::ExistingFile);
  cmd->add_option("--out,-o", a->out, "Output folder")->required();
  cmd->add_option("--mode", a->mode,
                  "sequence: frames of a motion in temporal order; postures: static scans of one "
                  "person")
      ->capture_default_str()
      ->check(CLI::IsMember({"sequence", "postures"}));
  cmd->add_option("--preset", a->preset,
                  "default: the method with its measured improvements (docs/FIT.md); paper: the "
                  "paper's algorithm as published, for comparison")
      ->capture_default_str()
      ->check(CLI::IsMember({"default", "paper"}));
  cmd->add_option("--clothing", a->clothing,
                  "What the person wears. dressed: the body lies under the scanned surface "
                  "(the paper's clothing term); minimal: underwear or swimwear, the scan is the "
                  "body's surface")
      ->capture_default_str()
      ->check(CLI::IsMember({"dressed", "minimal"}));
  cmd->add_option("--weights", a->weights,
                  "Confidence weights of the frames for the shape estimate (paper §5.4), comma "
                  "separated, one per frame, >= 0, not all 0 (default: all equal)");
  cmd->add_option("--scan-smoothing", a->scan_smoothing,
                  "Taubin smoothing steps (lambda|mu pairs) applied to every scan before steps "
                  "1-3, against scanner noise; 0 = the raw scans")
      ->capture_default_str()
      ->check(CLI::Range(0, 100));
  auto* resume = cmd->add_flag("--resume", a->resume,
                               "Continue an interrupted run in --out from its last finished frame");
  cmd->add_flag("--force", a->force,
                "Clear --out first if it holds an earlier run (without --force or --resume, a "
                "non-empty --out is refused)")
      ->excludes(resume);
  cmd->add_flag("--no-shape", a->no_shape,
                "Posture-only tracking: skip the shape fitting step (step 3); the restriction "
                "starts from the posed template");
  cmd->add_option("--max-landmark-distance", a->snap,
                  "Given landmarks farther than this from the scan are an error (metres, "
                  "0.001 to 1)")
      ->capture_default_str()
      ->check(finite_range(0.001, 1.0));
  cmd->add_option("frames", a->frames, "Scans (PLY/OBJ), in order")
      ->required()
      ->check(CLI::ExistingFile);
  cmd->callback([a, cmd] {
    const bool quiet = global_flags().quiet;
    const fs::path out = a->out;
    const fs::path state = out / "state";
    const bool sscape = a->method == "sscape";
    if (sscape && a->resume)
      throw InvalidInput(
          "fit: --resume is not supported with --method sscape (its frames are "
          "fitted jointly, there is no per-frame state to resume from)");
    if (sscape && (!a->weights.empty() || a->no_shape || a->preset != "default" ||
                   cmd->count("--clothing") > 0))
      throw InvalidInput(
          "fit: --preset, --clothing, --weights and --no-shape apply to --method ours only");
    FitOptions fo = FitOptions::preset(a->preset);
    fo.mode = parse_fit_mode(a->mode);
    fo.clothing = parse_clothing(a->clothing);
    fo.fit_shape = !a->no_shape;
    fo.snap.max_distance = a->snap;
    if (cmd->count("--scan-smoothing") > 0) fo.scan_smoothing_iterations = a->scan_smoothing;
    if (!a->weights.empty()) fo.restriction.confidence = parse_weights(a->weights);
    const int n = static_cast<int>(a->frames.size());
    if (!fo.restriction.confidence.empty() && int(fo.restriction.confidence.size()) != n)
      throw InvalidInput("--weights: " + std::to_string(fo.restriction.confidence.size()) +
                         " weights for " + std::to_string(n) + " frames");
    fo.validate();

    // Inputs first, all of them, so a bad file stops the run before hours of fitting.
    std::vector<LandmarkPositions> given = read_landmarks(a->landmarks);
    std::vector<Mesh> scans;
    std::vector<double> factors;
    for (const std::string& file : a->frames) {
      PreparedScan p = prepare_scan(read_mesh(file), file);
      for (const std::string& m : p.messages) std::cerr << "fit: " << m << "\n";
      scans.push_back(std::move(p.mesh));
      factors.push_back(p.unit_factor);
    }
    for (const std::string& note : check_fit_landmarks(
             given, scans, factors, a->frames, fo.mode == FitMode::kPostures, a->landmarks, true))
      if (!quiet) std::cerr << "fit: " << note << "\n";

    // The model, then the output folder: taken only now, so that bad input never clears it
    // (--force).
    std::optional<SscapeModelFile> sscape_model;
    std::optional<Model> main_model;
    if (sscape)
      sscape_model = read_sscape_model(a->model);
    else
      main_model = read_model(a->model);
    const OutputFolder folder(out, a->resume  ? OutputFolder::Mode::kResume
                                   : a->force ? OutputFolder::Mode::kForce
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
      info.model = a->model;
      info.scans = a->frames;
      info.method = "sscape";
      write_fit_result(out, run, model.sscape.rigged.F, info);
      const Measurements& m = run.shape.measurements;
      std::cout << "fit (S-SCAPE): " << n - run.failed << " of " << n << " frames fitted; height "
                << m.height << " m, chest " << m.chest << " m, waist " << m.waist << " m, hip "
                << m.hip << " m" << (run.shape.bounded ? " (a coefficient at 3σ)" : "")
                << "\nresults in " << out.string() << "\n";
      return;
    }
    const Model& model = *main_model;
    fs::create_directories(state);
    const Fitter fitter(model, fo);
    const Faces& F = model.rigged.F;
    Progress bar("fit", n);
    FitCallbacks cb;
    if (a->resume) {
      cb.load = [&](int i) {
        return load_frame_state(state, i, a->frames[size_t(i)], scans[size_t(i)], F);
      };
    }
    cb.finished = [&](const FrameFit& f, bool resumed) {
      if (!resumed)
        save_frame_state(state, f, a->frames[size_t(f.index)], scans[size_t(f.index)], F);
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
    info.model = a->model;
    info.scans = a->frames;
    info.clothing = fo.clothing;
    info.quality = quality_json(quality);
    write_fit_result(out, run, F, info);
    for (const std::string& w : quality.warnings()) std::cerr << "fit: warning: " << w << "\n";
    const int failed = run.failed;
    const Measurements& m = est.measurements;
    std::cout << "fit: " << n - failed << " of " << n << " frames fitted"
              << (failed ? " (" + std::to_string(failed) + " failed, see result.json)" : "")
              << "; height " << m.height << " m, chest " << m.chest << " m, waist " << m.waist
              << " m, hip " << m.hip << " m" << (est.bounded ? " (shape bounded to 3σ)" : "")
              << "\nresults in " << out.string() << "\n";
  });
});

}  // namespace
}  // namespace bodyshape::cli
