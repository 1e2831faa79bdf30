// The S-SCAPE baseline's model file and training from a database (DESIGN §7):
// the PCA of standard-posture vertex positions (sscape/sscape.h) trained on the same subjects,
// with the same joint regressor, skinning weights, landmark vertices and measurement template as
// the main method's model (train_model), so that both methods compare on identical work. The
// file is an .npz with a meta.json member like the main model's (docs/MODEL.md, "The S-SCAPE
// model file"), format "bodyshape-sscape-model".
#pragma once

#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <utility>
#include <vector>

#include "bodyshape/fit/pipeline.h"
#include "bodyshape/fit/scan_input.h"
#include "bodyshape/measure/measurements.h"
#include "bodyshape/model/train.h"
#include "bodyshape/sscape/sscape.h"

namespace bodyshape {

/// Format name in meta.json ("format") of an S-SCAPE model file.
inline constexpr const char* kSscapeModelFormatName = "bodyshape-sscape-model";

/// What an S-SCAPE model file holds: the baseline's model, its topology, the measurement
/// template (stored, as Model::measurement, so the baseline's fit reports the same measurements
/// without the MakeHuman assets) and the training provenance.
struct SscapeModelFile {
  /// Version of the file layout (meta.json "version"); read_sscape_model rejects every other.
  static constexpr int kFormatVersion = 1;

  std::string topology;  ///< the database's topology ("full", "proxy:female1605", ...)
  SscapeModel sscape;
  MeasurementTemplate measurement;  ///< `faces` is sscape.rigged.F
  nlohmann::json training;          ///< provenance (database, subjects, options, seconds, ...)

  Eigen::Index num_vertices() const { return sscape.rigged.V.rows(); }
};

/// InvalidInput naming the first inconsistency (SscapeModel::validate, non-finite values, the
/// regressor, the measurement template, mean ≠ template_V).
void validate_sscape_model(const SscapeModelFile& m);

/// Writes the model (validated first) atomically.
void write_sscape_model(const SscapeModelFile& m, const std::filesystem::path& path);

/// Reads an S-SCAPE model file. IOError "<path>: <problem>" as read_model (not a zip, truncated,
/// missing or misshapen arrays, other format or version, inconsistent values); a main-method
/// model file is named as such. The round trip is exact.
SscapeModelFile read_sscape_model(const std::filesystem::path& path);

/// The "format" of a bodyshape model file's meta.json (kModelFormatName or
/// kSscapeModelFormatName for the two kinds), to tell them apart without reading either fully.
/// IOError if the file is not an .npz with a meta.json naming a format.
std::string model_file_format(const std::filesystem::path& path);

/// What `bodyshape inspect` prints for an S-SCAPE model, as text and as JSON.
std::string describe_sscape_model(const SscapeModelFile& m);
nlohmann::json describe_sscape_model_json(const SscapeModelFile& m);

struct SscapeTrainResult {
  SscapeModelFile model;
  int subjects = 0;
  int meshes = 0;           ///< training meshes read (all postures: the regressor uses them)
  int standard_meshes = 0;  ///< of which in the standard posture (the PCA's samples)
  std::vector<std::pair<std::string, double>> stage_seconds;
  double seconds = 0;
  std::string summary() const;
};

/// Trains the baseline on the database (DESIGN §7): the training subjects' meshes are read and
/// the template stage of train_model (train_template: joint regressor on all their meshes,
/// skinning weights, landmark vertices) runs unchanged, so both methods share those parts
/// exactly; then the PCA of their standard-posture meshes (train_sscape) and the measurement
/// template. `options` gives subjects, assets, weights, joint regressor and progress (stages
/// "read", "template", "pca", "measurement"); its variance_kept is NOT used — the baseline's
/// is `sscape.variance_kept` (DESIGN §7: 97 %). Errors as train_model.
SscapeTrainResult train_sscape_model(const Database& db, const TrainOptions& options = {},
                                     const SscapeTrainOptions& sscape = {});

// --- Fitting with the main method's inputs and outputs (DESIGN §7: identical work) ---

struct SscapeScansOptions {
  FitMode mode = FitMode::kSequence;
  SscapeFitOptions fit;
  /// Given landmarks farther than this from their scan are an error (as fit_scans).
  LandmarkSnapOptions snap;
  /// Sources of the average geodesic distance reported as the shape's scale s (as FitOptions).
  int scale_sources = 64;
  /// Called with ("track", frame, frames) while a sequence's landmarks are tracked and with
  /// ("fit", alternation, max_alternations) during the joint fit.
  std::function<void(const std::string& stage, int done, int total)> progress;
};

/// The S-SCAPE fit of a person's scans, returned as the main method's FitRun so that
/// write_fit_result writes the same files. `postures`: `given` holds the landmarks of every scan
/// and all scans are fitted jointly (fit_sscape: one shape, one posture per scan). `sequence`:
/// `given[0]` are the first frame's landmarks; fit_sscape needs landmarks on every frame, so
/// frame i ≥ 1 gets the landmark vertices of frame i−1's fitted body (fitted alone), snapped to
/// scan i — the tracking by the previous posture that the main method's
/// LandmarkTracking::kPreviousPosture does — and then all frames are fitted jointly with those
/// landmarks. Per frame: landmarks, posture, body (posed), distances to the scan
/// (distance_to_scan), seconds (tracking under "landmarks", the joint fit's time split evenly
/// under "shape"). Shape: z = mean = the PCA coefficients, bounded = a coefficient at ±bound·σ,
/// body_standard, skeleton, scale (average geodesic distance of body_standard) and the
/// measurements by the model's measurement template. A fit whose status is kFailed marks every
/// frame failed. InvalidInput for no scans or the wrong number of landmark sets or landmarks
/// far from the scan.
FitRun fit_sscape_scans(const SscapeModelFile& model, const std::vector<Mesh>& scans,
                        const std::vector<LandmarkPositions>& given,
                        const SscapeScansOptions& options = {});

}  // namespace bodyshape
