#include "model_file.h"

#include <cmath>
#include <cstring>
#include <limits>
#include <map>
#include <sstream>

#include "bodyshape/core/error.h"
#include "bodyshape/landmarks/landmarks.h"

namespace bodyshape::model_file {

std::string shape_string(const std::vector<std::int64_t>& s) {
  std::string r = "(";
  for (size_t i = 0; i < s.size(); ++i) r += (i ? ", " : "") + std::to_string(s[i]);
  return r + (s.size() == 1 ? ",)" : ")");
}

std::vector<int> to_std(const Eigen::VectorXi& v) {
  return {v.data(), v.data() + v.size()};
}

const NpyArray& ArrayReader::get(const std::string& name, std::vector<std::int64_t>& shape,
                                 bool floating) const {
  if (!r_.has(name)) throw IOError(where_, "array \"" + name + "\" missing (not a complete model)");
  const NpyArray& a = r_.array(name);
  bool ok = a.shape.size() == shape.size();
  for (size_t i = 0; ok && i < shape.size(); ++i) ok = shape[i] < 0 || shape[i] == a.shape[i];
  if (!ok) {
    std::string expected = "(";
    for (size_t i = 0; i < shape.size(); ++i)
      expected += (i ? ", " : "") + (shape[i] < 0 ? std::string("any") : std::to_string(shape[i]));
    expected += shape.size() == 1 ? ",)" : ")";
    throw IOError(where_, "array \"" + name + "\" has shape " + shape_string(a.shape) +
                              ", expected " + expected + " (inconsistent with the topology)");
  }
  shape = a.shape;
  if (floating && a.dtype != "<f8")
    throw IOError(where_, "array \"" + name + "\" has dtype " + a.dtype + ", expected <f8");
  if (!floating && a.dtype != "<i4" && a.dtype != "<i8")
    throw IOError(where_, "array \"" + name + "\" has dtype " + a.dtype + ", expected <i4");
  if (floating) {
    const auto* p = reinterpret_cast<const double*>(a.data.data());
    for (std::int64_t i = 0; i < a.size(); ++i) {
      double x;
      std::memcpy(&x, p + i, sizeof x);
      if (!std::isfinite(x))
        throw IOError(where_, "array \"" + name + "\" has a non-finite value at flat index " +
                                  std::to_string(i));
    }
  }
  return a;
}

RowMatrixd ArrayReader::matrix(const std::string& name, std::int64_t rows,
                               std::int64_t cols) const {
  std::vector<std::int64_t> s{rows, cols};
  const NpyArray& a = get(name, s, true);
  RowMatrixd m(s[0], s[1]);
  std::memcpy(m.data(), a.data.data(), a.data.size());
  return m;
}

Eigen::VectorXd ArrayReader::vector(const std::string& name, std::int64_t n) const {
  std::vector<std::int64_t> s{n};
  const NpyArray& a = get(name, s, true);
  Eigen::VectorXd v(s[0]);
  std::memcpy(v.data(), a.data.data(), a.data.size());
  return v;
}

std::vector<Eigen::MatrixXd> ArrayReader::stack(const std::string& name, std::int64_t n,
                                                std::int64_t d) const {
  std::vector<std::int64_t> s{n, d, d};
  const NpyArray& a = get(name, s, true);
  std::vector<Eigen::MatrixXd> out(static_cast<size_t>(n), Eigen::MatrixXd(d, d));
  const auto* p = reinterpret_cast<const double*>(a.data.data());
  for (auto& m : out) {
    for (Eigen::Index i = 0; i < d; ++i) {
      for (Eigen::Index j = 0; j < d; ++j) std::memcpy(&m(i, j), p++, sizeof(double));
    }
  }
  return out;
}

RowMatrixi ArrayReader::ints(const std::string& name, std::int64_t rows, std::int64_t cols) const {
  std::vector<std::int64_t> s{rows, cols};
  return narrow(name, get(name, s, false));
}

Eigen::VectorXi ArrayReader::int_vector(const std::string& name, std::int64_t n) const {
  std::vector<std::int64_t> s{n};
  const RowMatrixi m = narrow(name, get(name, s, false));
  return Eigen::Map<const Eigen::VectorXi>(m.data(), m.size());
}

RowMatrixi ArrayReader::narrow(const std::string& name, const NpyArray& a) const {
  const auto m = a.to_int();
  if (m.size() > 0 && (m.maxCoeff() > std::numeric_limits<int>::max() ||
                       m.minCoeff() < std::numeric_limits<int>::min()))
    throw IOError(where_, "array \"" + name + "\" has values out of the int range");
  return m.cast<int>();
}

namespace {

// The model kinds bodyshape writes, so a file of the other kind is named as such rather than
// rejected as "not a model" (the two share a suffix and most arrays).
std::string kind_description(const std::string& format) {
  if (format == "bodyshape-model")
    return "a bodyshape model file of the main method (format \"bodyshape-model\", written by "
           "`bodyshape train --method ours`)";
  if (format == "bodyshape-sscape-model")
    return "an S-SCAPE baseline model file (format \"bodyshape-sscape-model\", written by "
           "`bodyshape train --method sscape`)";
  return "format \"" + format + "\"";
}

}  // namespace

nlohmann::json read_meta(const NpzReader& r, const std::string& format, int version) {
  const std::string where = r.path().string();
  if (!r.has_text("meta.json"))
    throw IOError(where, "member meta.json missing (not a bodyshape model file)");
  nlohmann::json meta;
  try {
    meta = nlohmann::json::parse(r.text("meta.json"));
  } catch (const nlohmann::json::exception& e) {
    throw IOError(where, std::string("meta.json is not valid JSON: ") + e.what());
  }
  if (!meta.is_object() || !meta.contains("format") || !meta["format"].is_string())
    throw IOError(where,
                  "meta.json does not say format \"" + format + "\" (not a bodyshape model file)");
  const std::string found = meta["format"].get<std::string>();
  if (found != format) {
    if (found == "bodyshape-model" || found == "bodyshape-sscape-model")
      throw IOError(where, "this is " + kind_description(found) + ", expected " +
                               kind_description(format) + " (check --method)");
    throw IOError(where,
                  "meta.json does not say format \"" + format + "\" (not a bodyshape model file)");
  }
  if (!meta.contains("version") || !meta["version"].is_number_integer())
    throw IOError(where, "meta.json has no integer \"version\"");
  const int v = meta["version"].get<int>();
  if (v != version) {
    throw IOError(where, "model format version " + std::to_string(v) +
                             ", this build of bodyshape reads version " + std::to_string(version) +
                             " only (retrain the model with this build)");
  }
  if (!meta.contains("topology") || !meta["topology"].is_string())
    throw IOError(where, "meta.json has no \"topology\" string");
  return meta;
}

std::string read_format(const std::filesystem::path& path) {
  const NpzReader r(path);
  if (!r.has_text("meta.json"))
    throw IOError(path.string(), "member meta.json missing (not a bodyshape model file)");
  try {
    const nlohmann::json meta = nlohmann::json::parse(r.text("meta.json"));
    if (meta.is_object() && meta.contains("format") && meta["format"].is_string())
      return meta["format"].get<std::string>();
  } catch (const nlohmann::json::exception& e) {
    throw IOError(path.string(), std::string("meta.json is not valid JSON: ") + e.what());
  }
  throw IOError(path.string(), "meta.json names no \"format\" (not a bodyshape model file)");
}

void add_template(NpzWriter& w, const RiggedTemplate& t, const JointRegressor& regressor) {
  w.add("template_V", t.V);
  w.add_int("template_F", t.F);
  w.add("template_joints", t.skeleton.joints);
  // Dense: #V × 17 (and 18 × #V below) zeros compress to almost nothing, and a dense array is
  // what a numpy user wants; exact zeros are dropped again on reading, so the round trip is exact.
  w.add("skin_weights", Eigen::MatrixXd(t.weights));
  w.add_int("landmark_vertex",
            Eigen::Map<const RowMatrixi>(t.landmark_vertex.data(), 1, kNumLandmarks), true);
  w.add("joint_regressor", Eigen::MatrixXd(regressor.weights));
}

void read_template(const ArrayReader& a, const nlohmann::json& meta, const std::string& where,
                   RiggedTemplate& t, JointRegressor& regressor) {
  t.V = a.matrix("template_V", -1, 3);
  const std::int64_t n = t.V.rows();
  if (n < 4) throw IOError(where, "template_V has " + std::to_string(n) + " vertices");
  t.F = a.ints("template_F", -1, 3);
  if (meta.value("num_vertices", std::int64_t{-1}) != n ||
      meta.value("num_faces", std::int64_t{-1}) != t.F.rows()) {
    throw IOError(where, "meta.json's num_vertices/num_faces disagree with template_V (" +
                             std::to_string(n) + ") / template_F (" + std::to_string(t.F.rows()) +
                             ")");
  }
  if (t.F.size() > 0 && (t.F.minCoeff() < 0 || t.F.maxCoeff() >= n))
    throw IOError(where, "template_F has a vertex index outside 0.." + std::to_string(n - 1));
  t.skeleton.joints = a.matrix("template_joints", kNumJoints, 3);
  t.weights = a.matrix("skin_weights", n, kNumBones).sparseView();
  const Eigen::VectorXi lv = a.int_vector("landmark_vertex", kNumLandmarks);
  for (int k = 0; k < kNumLandmarks; ++k) t.landmark_vertex[size_t(k)] = lv(k);
  regressor.weights = a.matrix("joint_regressor", kNumJoints, n).sparseView();
}

void add_measurement(NpzWriter& w, const MeasurementTemplate& M) {
  RowMatrixi levels(3, 2);
  Eigen::RowVector3d t;
  int k = 0;
  for (const MeasurementLevel* l : {&M.chest, &M.waist, &M.hip}) {
    levels.row(k) << l->a, l->b;
    t(k++) = l->t;
  }
  w.add_int("measurement_levels", levels);
  w.add("measurement_level_t", t, true);
  w.add_int("measurement_torso_faces",
            Eigen::Map<const RowMatrixi>(M.torso_faces.data(), 1,
                                         static_cast<Eigen::Index>(M.torso_faces.size())),
            true);
}

MeasurementTemplate read_measurement(const ArrayReader& a, const Faces& F) {
  MeasurementTemplate M;
  M.faces = F;
  const RowMatrixi levels = a.ints("measurement_levels", 3, 2);
  const Eigen::VectorXd t = a.vector("measurement_level_t", 3);
  int k = 0;
  for (MeasurementLevel* l : {&M.chest, &M.waist, &M.hip}) {
    *l = MeasurementLevel{levels(k, 0), levels(k, 1), t(k)};
    ++k;
  }
  M.torso_faces = to_std(a.int_vector("measurement_torso_faces", -1));
  return M;
}

nlohmann::json measurement_json(const MeasurementTemplate& m) {
  nlohmann::json j;
  auto level = [](const MeasurementLevel& l) {
    return nlohmann::json{{"vertices", {l.a, l.b}}, {"t", l.t}};
  };
  j["chest_level"] = level(m.chest);
  j["waist_level"] = level(m.waist);
  j["hip_level"] = level(m.hip);
  j["trunk_faces"] = m.torso_faces.size();
  return j;
}

std::string measurement_line(const MeasurementTemplate& m) {
  std::ostringstream o;
  auto level = [&](const char* name, const MeasurementLevel& l) {
    o << name << " level " << l.a;
    if (l.b != l.a) o << "–" << l.b << " at " << l.t;
    o << ", ";
  };
  level("chest", m.chest);
  level("waist", m.waist);
  level("hip", m.hip);
  o << m.torso_faces.size() << " trunk faces";
  return o.str();
}

void validate_regressor(const JointRegressor& r, Eigen::Index n, const std::string& what) {
  const auto& W = r.weights;
  if (W.rows() != kNumJoints || W.cols() != n) {
    throw InvalidInput(what + ": joint regressor is " + std::to_string(W.rows()) + " × " +
                       std::to_string(W.cols()) + ", expected 18 × " + std::to_string(n));
  }
  for (Eigen::Index j = 0; j < W.outerSize(); ++j) {
    for (Eigen::SparseMatrix<double, Eigen::RowMajor>::InnerIterator it(W, j); it; ++it) {
      if (!std::isfinite(it.value()))
        throw InvalidInput(what + ": joint regressor has non-finite weights");
    }
  }
}

void validate_measurement(const MeasurementTemplate& M, Eigen::Index n, const Faces& F,
                          const std::string& what) {
  for (const MeasurementLevel* l : {&M.chest, &M.waist, &M.hip}) {
    if (!l->valid(n))
      throw InvalidInput(what + ": a measurement level's vertices or t are out of range");
  }
  for (int f : M.torso_faces) {
    if (f < 0 || f >= F.rows()) throw InvalidInput(what + ": measurement torso face out of range");
  }
  if (M.faces.rows() != F.rows() || M.faces != F)
    throw InvalidInput(what + ": measurement template faces differ from the template's");
}

nlohmann::json common_meta(const std::string& format, int version, const std::string& topology,
                           Eigen::Index num_vertices, Eigen::Index num_faces) {
  nlohmann::json meta;
  meta["format"] = format;
  meta["version"] = version;
  meta["topology"] = topology;
  meta["num_vertices"] = num_vertices;
  meta["num_faces"] = num_faces;
  meta["units"] = "m";
  meta["landmark_names"] = std::vector<std::string>(kLandmarkNames.begin(), kLandmarkNames.end());
  meta["joint_names"] = std::vector<std::string>(kJointNames.begin(), kJointNames.end());
  meta["bone_names"] = std::vector<std::string>(kBoneNames.begin(), kBoneNames.end());
  meta["documentation"] = "docs/MODEL.md of bodyshape";
  return meta;
}

std::vector<std::pair<std::string, std::vector<std::int64_t>>> template_array_shapes(
    Eigen::Index n, Eigen::Index num_faces) {
  return {{"template_V", {n, 3}},
          {"template_F", {num_faces, 3}},
          {"template_joints", {kNumJoints, 3}},
          {"skin_weights", {n, kNumBones}},
          {"landmark_vertex", {kNumLandmarks}},
          {"joint_regressor", {kNumJoints, n}}};
}

std::vector<std::pair<std::string, std::vector<std::int64_t>>> measurement_array_shapes(
    const MeasurementTemplate& m) {
  return {{"measurement_levels", {3, 2}},
          {"measurement_level_t", {3}},
          {"measurement_torso_faces", {static_cast<std::int64_t>(m.torso_faces.size())}}};
}

nlohmann::json array_list(
    const std::vector<std::pair<std::string, std::vector<std::int64_t>>>& shapes) {
  nlohmann::json arrays = nlohmann::json::object();
  for (const auto& [name, shape] : shapes) {
    const bool integer = name == "template_F" || name == "landmark_vertex" ||
                         name == "first_neighbor" ||
                         (name.rfind("measurement_", 0) == 0 && name != "measurement_level_t");
    arrays[name] = {{"shape", shape}, {"dtype", integer ? "<i4" : "<f8"}};
  }
  return arrays;
}

}  // namespace bodyshape::model_file
