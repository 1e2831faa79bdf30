// The S-SCAPE baseline's model (DESIGN §7) and its file: the PCA of standard-posture vertex
// positions with the rigged template, the joint regressor and the measurement template it shares
// with the main method's model. The file is an .npz with a meta.json member like the main
// model's (docs/MODEL.md, "The S-SCAPE model file"), format "bodyshape-sscape-model". Training
// is train/sscape_train.h, fitting sscape/sscape.h.
#pragma once

#include <Eigen/Core>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>

#include "bodyshape/measure/measurements.h"
#include "bodyshape/mesh/mesh.h"
#include "bodyshape/skeleton/joint_regressor.h"
#include "bodyshape/skeleton/rigged_template.h"

namespace bodyshape {

/// Format name in meta.json ("format") of an S-SCAPE model file.
inline constexpr const char* kSscapeModelFormatName = "bodyshape-sscape-model";

struct SscapeModel {
  /// V = the mean standard-posture body μ, F, skeleton regressed from μ, the skinning weights
  /// and the landmark vertices (the same parts as the main method's template).
  RiggedTemplate rigged;
  JointRegressor joint_regressor;
  Eigen::VectorXd mean;        ///< 3#V, vertex-major (x0 y0 z0 x1 ...), metres
  Eigen::MatrixXd components;  ///< 3#V × c, orthonormal columns, same ordering as `mean`
  Eigen::VectorXd variances;   ///< c, variance (m²) of the training set along each component
  double total_variance = 0;   ///< sum of all variances of the training set (m²)
  int num_samples = 0;         ///< training meshes

  int num_components() const { return static_cast<int>(components.cols()); }
  /// μ + U c as #V × 3.
  Vertices shape(const Eigen::VectorXd& c) const;
  /// The model's coefficients of a body in the model frame: Uᵀ (x − μ) (orthogonal projection).
  Eigen::VectorXd project(const Vertices& V) const;
  /// The rigged template of shape c: V = shape(c), skeleton regressed from it.
  RiggedTemplate rigged_shape(const Eigen::VectorXd& c) const;
  /// InvalidInput naming the inconsistency if the parts disagree in size.
  void validate() const;
};

/// What an S-SCAPE model file holds: the baseline's model, its topology, the measurement
/// template (stored, as Model::measurement, so the baseline's fit reports the same measurements
/// without the MakeHuman assets) and the training provenance.
struct SscapeModelFile {
  /// Version of the file layout (meta.json "version"); read_sscape_model rejects every other.
  static constexpr int kFormatVersion = 2;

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

}  // namespace bodyshape
