// The trained model: everything fitting needs, learned once from a database — the rigged
// template T (paper §5.2), the joint regressor (DESIGN §3), the posture-invariant shape space S
// (paper §4.2), the landmark Markov network (paper §4.1) and the measurement template
// (DESIGN §10) — and its file format, one .npz (a zip of .npy arrays that numpy.load opens) with
// a meta.json member. Every array is documented in docs/MODEL.md.
#pragma once

#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "bodyshape/landmarks/landmark_model.h"
#include "bodyshape/measure/measurements.h"
#include "bodyshape/mesh/mesh.h"
#include "bodyshape/shape_space/laplace_coordinates.h"
#include "bodyshape/shape_space/shape_space.h"
#include "bodyshape/skeleton/joint_regressor.h"
#include "bodyshape/skeleton/rigged_template.h"

namespace bodyshape {

/// Format name in meta.json ("format"); a file with another name is not a model.
inline constexpr const char* kModelFormatName = "bodyshape-model";

struct Model {
  /// Version of the file layout (meta.json "version"). Bump it whenever an array changes name,
  /// shape or meaning; read_model rejects every other version.
  static constexpr int kFormatVersion = 2;

  std::string topology;             ///< the database's topology ("full", "proxy:female1605", ...)
  RiggedTemplate rigged;            ///< mean standard-posture body, F, skeleton, weights, landmarks
  JointRegressor joint_regressor;   ///< 18 × #V, rows sum to 1
  std::vector<int> first_neighbor;  ///< #V, the fixed first neighbours of the shape space
  ShapeSpace shape_space;           ///< over feature vectors of length 3#V + 1
  LandmarkModel landmark_model;     ///< node and edge Gaussians
  /// Stored (levels and torso faces) rather than recomputed on load: the levels of a proxy
  /// topology are mapped from hm08 with the MakeHuman assets, which a loaded model must not
  /// need. `measurement.faces` is rigged.F.
  MeasurementTemplate measurement;
  nlohmann::json training;  ///< provenance (database, subjects, options, seconds, date, version)

  /// The topology of the shape space (rigged.F with the stored first neighbours).
  LaplaceTopology laplace_topology() const;
  Eigen::Index num_vertices() const { return rigged.V.rows(); }
};

/// InvalidInput naming the first inconsistency: sizes that disagree with #V (weights, regressor,
/// first neighbours, shape space, levels), indices out of range, non-finite values, a rigged
/// template that does not validate.
void validate_model(const Model& m);

/// Writes the model (validated first, InvalidInput if inconsistent) atomically: a temporary in
/// the same folder renamed over `path` (NpzWriter::write).
void write_model(const Model& m, const std::filesystem::path& path);

/// Reads a model file. IOError "<path>: <problem>" when it is not a zip, truncated, fails a CRC,
/// lacks an array or meta.json, has an array of the wrong dtype or shape, another format name or
/// version, an inconsistent topology or non-finite values. The round trip is exact (bit-identical
/// doubles).
Model read_model(const std::filesystem::path& path);

/// Whether `mesh` is in the model's topology (same vertex count and faces); IOError
/// "<source>: ..." saying what differs otherwise. `source` names the mesh (file, frame).
void check_topology(const Model& m, const Mesh& mesh, const std::string& source);

/// A human-readable description of the model (what `bodyshape inspect` prints), and the same as
/// JSON (format version, topology, sizes, components, variance, landmarks, joints, training).
std::string describe_model(const Model& m);
nlohmann::json describe_model_json(const Model& m);

}  // namespace bodyshape
