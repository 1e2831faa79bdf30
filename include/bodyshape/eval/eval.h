// The paper's evaluation protocols (paper §6; DESIGN §11): one function per
// experiment, each generating its own data from fixed seeds, training both methods (ours,
// paper §4, and the S-SCAPE baseline, DESIGN §7) on the same training database, fitting both to
// the same inputs with the same landmarks, and writing DIR/metrics.json, CSV tables and plots
// (SVG pictures with their data as CSV, io/plot.h).
//
//   E1 minimal clothing: a training database split in halves; both methods trained on the first
//      half, fitted to every mesh of the second half (the bare registered body, standard and
//      other postures, its 14 true landmarks given); cumulative distribution of the distance of
//      each result vertex to its ground-truth vertex.
//   E2 dressed static scans: held-out subjects in casual clothes scanned in up to 5 postures;
//      every scan fitted alone and all postures of a subject jointly; cumulative distance of
//      result vertices to the scan; height, waist and chest errors (mean ± sd) per method and
//      mode; the errors of the first subject against the number of postures used (1..K).
//   E3 synthetic motion: a held-out bare subject's squat (31 frames, frame 16 the deepest) as
//      scanned, and with Gaussian noise, outliers and holes; per frame the mean ± sd of the
//      distance of the result to the uncorrupted frame; the drift |err(i) − err(32 − i)|.
//   E4 dressed motion (beyond the paper): walk, kick and dance of held-out subjects in casual
//      suits, and a dance in a dress; per frame the ground-truth body error and the share of
//      the estimated body inside the scan; per body part the share outside it; the
//      measurement errors of the shape estimate.
//   budget: where the error of the shape estimate arises, step by step (run_budget).
//
// Held-out subjects are drawn from their own seeds (9000 + …), never from the training
// database's stream (seed 1). Distances and measurement errors are reported in millimetres.
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "bodyshape/fit/pipeline.h"
#include "bodyshape/io/plot.h"
#include "bodyshape/sscape/pipeline.h"
#include "bodyshape/synth/scan_set.h"

namespace bodyshape {

class BodyFactory;

enum class Experiment { kE1, kE2, kE3, kE4, kBudget };
/// "E1".."E4", "budget" (case-insensitive); InvalidInput naming the known ones otherwise.
Experiment parse_experiment(const std::string& name);
const char* to_string(Experiment e);

/// The fixed seeds of every experiment (recorded in metrics.json).
struct EvalSeeds {
  std::uint64_t database = 1;   ///< the training database (generate_database)
  std::uint64_t e2 = 9000;      ///< E2 subject k: seed e2 + k
  std::uint64_t e3 = 9100;      ///< E3 subject
  std::uint64_t e4 = 9200;      ///< E4 sequence m (walk, kick, dance, dress): seed e4 + m
  std::uint64_t noise = 9300;   ///< E3 corruption c, frame i: seed noise + 1000 c + i
  std::uint64_t budget = 9400;  ///< budget population p, subject k: seed budget + 100 p + k
};

/// Sizes of an experiment; default_sizes() gives the full protocol and its --quick reduction.
struct EvalSizes {
  int database_subjects = 0;  ///< subjects of the training database (E1: half train, half test)
  int database_postures = 0;  ///< postures per database subject, the standard one included
  int test_subjects = 0;      ///< E2: held-out subjects
  int test_postures = 0;      ///< E1: meshes fitted per held-out subject; E2: postures per subject
  int frames = 0;             ///< E3: squat frames (odd: the deepest in the middle); E4: per motion
  double voxel = 0;           ///< scanner voxel size (scan resolution), metres
  /// Scans decimated to at most this many vertices (ScannerOptions::max_vertices; E2-E4 and the
  /// budget); 0 keeps the fused scans.
  int scan_vertices = 0;
  int canonical_landmarks = 0;  ///< canonical-form sources of the landmark model (training)
};

/// Full protocol and quick sizes per experiment (see eval.cpp for the values and why).
EvalSizes default_sizes(Experiment e, bool quick);

struct EvalOptions {
  std::filesystem::path out;  ///< DIR: metrics.json, *.csv, plots; data/ and fits/ inside
  /// The reduced version run by the test suite (few subjects, frames, coarse scans).
  bool quick = false;
  /// Template topology of both methods: "proxy:female1605" (1605 vertices, the demo's; default)
  /// or "full" (hm08 body, 13380 vertices: about 10× slower fits).
  std::string resolution = "proxy:female1605";
  /// How the generated bodies (database and test scans) are posed: linear blend skinning, the
  /// fit's and S-SCAPE's own posture model, or dual quaternion skinning, which neither assumes.
  Skinning skinning = Skinning::kLinearBlend;
  /// Overrides of default_sizes (0 = keep the default).
  EvalSizes sizes;
  EvalSeeds seeds;
  /// Folder of trained models reused across runs and experiments (keyed by the training
  /// database and options, checked on reading); empty = train into DIR/models.
  std::filesystem::path model_cache;
  /// Fitting options of both methods (the mode is set by each experiment). With `quick`, the
  /// shape step's schedule is capped (quick_fit_options) — the reduced run's numbers are not
  /// the method's.
  FitOptions fit;
  SscapeScansOptions sscape_fit;
  /// Tolerance of "inside the scan" (E4): a body vertex counts as inside if its signed distance
  /// to the scan is at most this (metres).
  double inside_tolerance = 0.005;
  /// Called as stages progress: (stage, done, total), from the calling thread.
  std::function<void(const std::string& stage, int done, int total)> progress;
};

struct EvalResult {
  Experiment experiment = Experiment::kE1;
  /// Every fit ran (some frames of a sequence may still have failed: see metrics), or some fits
  /// failed as a whole (their error messages are in metrics.json "failures").
  enum class Status { kComplete, kPartial } status = Status::kComplete;
  int fits = 0, failed_fits = 0;
  nlohmann::json metrics;                    ///< what metrics.json holds
  std::vector<std::filesystem::path> files;  ///< metrics.json, CSVs, plots written
  double seconds = 0;
  /// The headline numbers of both methods on a few lines.
  std::string summary() const;
};

/// The caps --quick puts on the fits: E_shape at most 2 ICP steps per ω_smooth stage (instead
/// of 10), E_human 100 iterations (instead of 300), S-SCAPE 8 alternations (instead of 20).
/// The reduced run's numbers are therefore not the method's.
void apply_quick_caps(FitOptions& ours, SscapeScansOptions& sscape);

/// The four experiments. Each writes into options.out and returns what it wrote. InvalidInput
/// for bad options; IOError for unwritable outputs.
EvalResult run_e1(const BodyFactory& factory, const EvalOptions& options);
EvalResult run_e2(const BodyFactory& factory, const EvalOptions& options);
EvalResult run_e3(const BodyFactory& factory, const EvalOptions& options);
EvalResult run_e4(const BodyFactory& factory, const EvalOptions& options);
/// The error budget: held-out subjects of four populations (bare; two casual suits; a loose
/// elegant suit), each scanned in test_postures postures and fitted jointly, with the truth put
/// in place of one step's output at a time, cumulatively:
///   pipeline      the method as it is (the true landmarks are its input on every scan);
///   posture       steps 3–4 from the template's best posture (fitted to the true posed body
///                 with known correspondence) instead of steps 1–2;
///   shape         step 4 from the true posed bodies as T_i (only the restriction and the
///                 measurement act);
///   unposing      the true posed bodies un-skinned to the standard posture by the best
///                 postures and averaged (the un-skinning alone, no shape space);
///   shape space   the true standard-posture body projected into the shape space and
///                 reconstructed (the space's own representation error);
///   truth         the true standard-posture body measured by the same code (the reference:
///                 zero by construction, listed so that the table reads down to the truth).
/// S-SCAPE gets the pipeline and shape-space rows. Columns: mean and 95th percentile vertex error
/// to the truth (posed frame bodies for the fitted rows; standard-posture bodies, centroid
/// aligned, for the others) and the signed errors of height, chest, waist and hip.
EvalResult run_budget(const BodyFactory& factory, const EvalOptions& options);
EvalResult run_experiment(Experiment e, const BodyFactory& factory, const EvalOptions& options);

/// Summary statistics of a sample (millimetres in the metrics).
struct SampleStats {
  double mean = 0, sd = 0, median = 0, p95 = 0, max = 0;
  std::size_t count = 0;
};
/// Population standard deviation; nearest-rank quantiles. All zero for an empty sample.
SampleStats sample_stats(std::vector<double> values);
nlohmann::json to_json(const SampleStats& s);

/// The drift statistic of E3 over per-frame errors e_1..e_N (N odd, the motion symmetric about
/// frame (N+1)/2): |e_i − e_{N+1−i}| for i = 1..(N−1)/2. Pairs with a missing (NaN) frame are
/// skipped.
std::vector<double> drift_pairs(const std::vector<double>& per_frame_error);

/// The entries of a per-frame error list that are not NaN (NaN marks a failed frame, or a given
/// landmark set), in order; and their mean (NaN if there is none).
std::vector<double> finite_entries(const std::vector<double>& per_frame_error);
double finite_mean(const std::vector<double>& per_frame_error);

/// A fit's errors against the generator's truth of its scan set, one entry per scan, in metres;
/// NaN where the frame failed and, for the landmarks, where they were given.
struct TruthErrors {
  std::vector<double> body;              ///< the body's vertices to the true body's, mean
  std::vector<double> landmarks;         ///< step 1's landmarks to the true ones, mean over 14
  std::vector<double> fitted_landmarks;  ///< the fitted T_i's landmark vertices to the true ones
};
/// Reads the true bodies of `set`; InvalidInput if a frame is not one of the set's or its body
/// is not in the truth's topology.
TruthErrors truth_errors(const FitRun& run, const ScanSetFiles& set);

}  // namespace bodyshape
