// Shared parts of the two model files (docs/MODEL.md): the main method's (model.cpp) and the
// S-SCAPE baseline's (sscape_model.cpp). Both are .npz archives with a meta.json member, store
// the same rigged template, joint regressor and measurement template under the same array names,
// and check what they read the same way (every problem an IOError naming the file).
#pragma once

#include <cstdint>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <utility>
#include <vector>

#include "bodyshape/core/error.h"
#include "bodyshape/io/npz.h"
#include "bodyshape/measure/measurements.h"
#include "bodyshape/skeleton/joint_regressor.h"
#include "bodyshape/skeleton/rigged_template.h"

namespace bodyshape::model_file {

using RowMatrixd = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
using RowMatrixi = Eigen::Matrix<int, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

std::string shape_string(const std::vector<std::int64_t>& s);
std::vector<int> to_std(const Eigen::VectorXi& v);

/// Reads the arrays of one file with shape, dtype and finiteness checks; every error is an
/// IOError naming the file and the array.
class ArrayReader {
 public:
  explicit ArrayReader(const NpzReader& r) : r_(r), where_(r.path().string()) {}

  /// The array with this shape (-1 = any extent, resolved in `shape` on return).
  const NpyArray& get(const std::string& name, std::vector<std::int64_t>& shape,
                      bool floating) const;
  RowMatrixd matrix(const std::string& name, std::int64_t rows, std::int64_t cols) const;
  Eigen::VectorXd vector(const std::string& name, std::int64_t n) const;
  /// n × d × d doubles as n column-major matrices (the layout of Gaussian's fields).
  std::vector<Eigen::MatrixXd> stack(const std::string& name, std::int64_t n, std::int64_t d) const;
  RowMatrixi ints(const std::string& name, std::int64_t rows, std::int64_t cols) const;
  Eigen::VectorXi int_vector(const std::string& name, std::int64_t n) const;

 private:
  RowMatrixi narrow(const std::string& name, const NpyArray& a) const;

  const NpzReader& r_;
  std::string where_;
};

/// meta.json of an opened file, checked to say `format` and `version`. IOError naming the file
/// when meta.json is missing or not JSON, names another format (saying which kind of file it is
/// when it is the other bodyshape model kind) or another version.
nlohmann::json read_meta(const NpzReader& r, const std::string& format, int version);

/// Runs a reader of `path`, turning a meta.json field of the wrong type (a json exception, e.g.
/// a string where a number belongs) into an IOError naming the file.
template <typename Read>
auto with_meta_errors(const std::filesystem::path& path, Read read) -> decltype(read()) {
  try {
    return read();
  } catch (const nlohmann::json::exception& e) {
    throw IOError(path.string(), std::string("meta.json: ") + e.what());
  }
}

/// The "format" string of a model file's meta.json (IOError if it has none).
std::string read_format(const std::filesystem::path& path);

/// The rigged template and joint regressor arrays (template_V, template_F, template_joints,
/// skin_weights, landmark_vertex, joint_regressor), written and read the same way by both files.
void add_template(NpzWriter& w, const RiggedTemplate& t, const JointRegressor& regressor);
/// Reads them, checking num_vertices/num_faces of meta.json and the face indices.
void read_template(const ArrayReader& a, const nlohmann::json& meta, const std::string& where,
                   RiggedTemplate& t, JointRegressor& regressor);

/// measurement_levels, measurement_level_t and measurement_torso_faces (`faces` is the
/// template's F, not stored).
void add_measurement(NpzWriter& w, const MeasurementTemplate& m);
MeasurementTemplate read_measurement(const ArrayReader& a, const Faces& F);
/// The measurement template for `describe`: levels (vertices a, b and t) and the trunk's size.
nlohmann::json measurement_json(const MeasurementTemplate& m);
/// The same on one line ("chest level 15–16 at 0.40, …, 520 trunk faces").
std::string measurement_line(const MeasurementTemplate& m);

/// InvalidInput "<what>: ..." for a regressor that is not 18 × n or has non-finite weights, or a
/// measurement template that does not fit the template (levels, faces).
void validate_regressor(const JointRegressor& r, Eigen::Index n, const std::string& what);
void validate_measurement(const MeasurementTemplate& m, Eigen::Index n, const Faces& F,
                          const std::string& what);

/// meta.json fields both files share: format, version, topology, sizes, units, names.
nlohmann::json common_meta(const std::string& format, int version, const std::string& topology,
                           Eigen::Index num_vertices, Eigen::Index num_faces);
/// The shapes of the arrays add_template/add_measurement write, for meta.json "arrays".
std::vector<std::pair<std::string, std::vector<std::int64_t>>> template_array_shapes(
    Eigen::Index n, Eigen::Index num_faces);
std::vector<std::pair<std::string, std::vector<std::int64_t>>> measurement_array_shapes(
    const MeasurementTemplate& m);
/// meta.json "arrays": name → {shape, dtype}; `integer` names are "<i4", all others "<f8".
nlohmann::json array_list(
    const std::vector<std::pair<std::string, std::vector<std::int64_t>>>& shapes);

}  // namespace bodyshape::model_file
