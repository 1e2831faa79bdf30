// `bodyshape fit`: the product — body shape and posture of a person from a sequence of scans or
// from static scans in several postures (paper §5, DESIGN §6). Writes DIR/result.json,
// DIR/body_standard.ply, DIR/frames/NNN.ply and DIR/motion.bvh (docs/FIT.md). Each finished frame
// is saved under DIR/state/ so that an interrupted run continues with --resume. --method sscape
// fits the S-SCAPE baseline (DESIGN §7) to the same inputs and writes the same files. This file
// holds the options; the fit itself is run_fit (fit_command.h), which `bodyshape batch` shares.
#include <iostream>
#include <memory>

#include "commands.h"
#include "fit_command.h"

namespace bodyshape::cli {
namespace {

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
  a->snap = default_max_landmark_distance();
  a->scan_smoothing = default_scan_smoothing();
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
      ->check(CLI::Range(0, kMaxScanSmoothing));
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
      ->check(finite_range(kMinLandmarkDistance, kMaxLandmarkDistance));
  cmd->add_option("frames", a->frames, "Scans (PLY/OBJ), in order")
      ->required()
      ->check(CLI::ExistingFile);
  cmd->callback([a, cmd] {
    FitRequest r;
    r.model = a->model;
    r.landmarks = a->landmarks;
    r.out = a->out;
    r.frames = a->frames;
    r.method = a->method;
    r.mode = a->mode;
    r.preset = a->preset;
    r.clothing = a->clothing;
    r.clothing_given = cmd->count("--clothing") > 0;
    if (!a->weights.empty()) r.weights = parse_weights(a->weights, "--weights");
    if (cmd->count("--scan-smoothing") > 0) r.scan_smoothing = a->scan_smoothing;
    r.max_landmark_distance = a->snap;
    r.no_shape = a->no_shape;
    r.resume = a->resume;
    r.force = a->force;
    run_fit(r, std::cout);
  });
});

}  // namespace
}  // namespace bodyshape::cli
