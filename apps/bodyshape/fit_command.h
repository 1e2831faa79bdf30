// The body of `bodyshape fit`, shared by `fit` (one person, options from the command line) and
// `batch` (one person per manifest entry, docs/BATCH.md): both fill a FitRequest and call
// run_fit, so a batch entry's folder is exactly what `bodyshape fit --out DIR/ID` writes.
#pragma once

#include <optional>
#include <ostream>
#include <string>
#include <vector>

namespace bodyshape::cli {

/// The ranges of the fit options that both commands check (`fit` in its parser, `batch` in the
/// manifest reader).
inline constexpr int kMaxScanSmoothing = 100;
inline constexpr double kMinLandmarkDistance = 0.001;
inline constexpr double kMaxLandmarkDistance = 1.0;
/// FitOptions' default of `--max-landmark-distance` (metres), shown in the help texts.
double default_max_landmark_distance();
/// FitOptions' default number of Taubin pairs, shown in the help texts.
int default_scan_smoothing();

/// One fit, as `bodyshape fit` takes it (docs/FIT.md). Strings are the options' values.
struct FitRequest {
  std::string model, landmarks, out;
  std::vector<std::string> frames;  ///< the scan files, in order
  std::string method = "ours";      ///< ours | sscape
  std::string mode = "sequence";    ///< sequence | postures
  std::string preset = "default";   ///< default | paper
  std::string clothing = "dressed";
  /// Whether the clothing was given at all: S-SCAPE refuses even an explicit "dressed".
  bool clothing_given = false;
  std::vector<double> weights;        ///< one per frame; empty: all equal
  std::optional<int> scan_smoothing;  ///< Taubin pairs; nullopt: the preset's
  double max_landmark_distance = default_max_landmark_distance();
  bool no_shape = false;
  bool resume = false;  ///< continue an interrupted run in `out` (ours only)
  bool force = false;   ///< clear `out` first
};

/// Runs the fit: reads and checks every input, takes the output folder, fits, writes
/// result.json and the meshes. Progress and notes go to stderr (not with --quiet); the closing
/// line with the measurements goes to `report`. Bad input throws InvalidInput or IOError before
/// the output folder is touched.
void run_fit(const FitRequest& request, std::ostream& report);

/// Confidence weights from "w1,w2,...": finite, >= 0, not all 0. InvalidInput starting with
/// `name` (the option or field that held them) otherwise.
std::vector<double> parse_weights(const std::string& text, const std::string& name);

}  // namespace bodyshape::cli
