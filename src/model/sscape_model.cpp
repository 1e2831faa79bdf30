#include "bodyshape/model/sscape_model.h"

#include <sstream>

#include "bodyshape/core/error.h"
#include "bodyshape/io/npz.h"
#include "model_file.h"

namespace bodyshape {
namespace {

using model_file::RowMatrixd;
using RowMap = Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>>;

Eigen::VectorXd flatten(const Vertices& V) {
  return Eigen::Map<const Eigen::VectorXd>(V.data(), V.size());
}

Vertices unflatten(const Eigen::VectorXd& x) {
  return RowMap(x.data(), x.size() / 3, 3);
}

}  // namespace

Vertices SscapeModel::shape(const Eigen::VectorXd& c) const {
  if (c.size() != components.cols()) {
    throw InvalidInput("S-SCAPE: " + std::to_string(c.size()) + " coefficients for a model of " +
                       std::to_string(components.cols()) + " components");
  }
  const Eigen::VectorXd x = mean + components * c;
  return unflatten(x);
}

Eigen::VectorXd SscapeModel::project(const Vertices& V) const {
  if (3 * V.rows() != mean.size()) {
    throw InvalidInput("S-SCAPE: a body of " + std::to_string(V.rows()) +
                       " vertices for a model of " + std::to_string(mean.size() / 3));
  }
  return components.transpose() * (flatten(V) - mean);
}

RiggedTemplate SscapeModel::rigged_shape(const Eigen::VectorXd& c) const {
  RiggedTemplate t = rigged;
  t.V = shape(c);
  t.skeleton = joint_regressor.apply(t.V);
  return t;
}

void SscapeModel::validate() const {
  rigged.validate();
  const Eigen::Index n = rigged.V.rows();
  if (mean.size() != 3 * n || components.rows() != 3 * n) {
    throw InvalidInput("S-SCAPE model: mean/components do not match the " + std::to_string(n) +
                       "-vertex template");
  }
  if (variances.size() != components.cols()) {
    throw InvalidInput("S-SCAPE model: " + std::to_string(variances.size()) + " variances for " +
                       std::to_string(components.cols()) + " components");
  }
  if (variances.size() > 0 && variances.minCoeff() <= 0) {
    throw InvalidInput("S-SCAPE model: non-positive component variance");
  }
  if (joint_regressor.weights.rows() != kNumJoints || joint_regressor.weights.cols() != n) {
    throw InvalidInput("S-SCAPE model: the joint regressor is not for the " + std::to_string(n) +
                       "-vertex template");
  }
}

void validate_sscape_model(const SscapeModelFile& m) {
  if (m.topology.empty()) throw InvalidInput("S-SCAPE model: empty topology name");
  const SscapeModel& s = m.sscape;
  s.validate();  // template, sizes of mean/components/variances/regressor, positive variances
  const Eigen::Index n = s.rigged.V.rows();
  model_file::validate_regressor(s.joint_regressor, n, "S-SCAPE model");
  if (s.num_components() < 1) throw InvalidInput("S-SCAPE model: needs at least 1 component");
  if (!s.mean.allFinite() || !s.components.allFinite() || !s.variances.allFinite() ||
      !std::isfinite(s.total_variance) || !(s.total_variance > 0))
    throw InvalidInput("S-SCAPE model: non-finite values or a non-positive total variance");
  // The mean is stored once, as template_V (SscapeModel keeps it twice, as rigged.V and `mean`).
  if (s.mean != Eigen::Map<const Eigen::VectorXd>(s.rigged.V.data(), s.rigged.V.size()))
    throw InvalidInput("S-SCAPE model: mean differs from the template vertices");
  if (s.num_samples < 2) throw InvalidInput("S-SCAPE model: fewer than 2 training samples");
  model_file::validate_measurement(m.measurement, n, s.rigged.F, "S-SCAPE model");
}

void write_sscape_model(const SscapeModelFile& m, const std::filesystem::path& path) {
  validate_sscape_model(m);
  const SscapeModel& s = m.sscape;
  const RiggedTemplate& t = s.rigged;
  const Eigen::Index n = t.V.rows(), c = s.num_components();
  NpzWriter w;
  model_file::add_template(w, t, s.joint_regressor);
  w.add("sscape_components", s.components);
  w.add("sscape_variances", s.variances, true);
  w.add("sscape_total_variance", Eigen::Matrix<double, 1, 1>::Constant(s.total_variance), true);
  model_file::add_measurement(w, m.measurement);

  nlohmann::json meta = model_file::common_meta(
      kSscapeModelFormatName, SscapeModelFile::kFormatVersion, m.topology, n, t.F.rows());
  meta["num_components"] = c;
  meta["num_samples"] = s.num_samples;
  meta["training"] = m.training;
  auto shapes = model_file::template_array_shapes(n, t.F.rows());
  shapes.push_back({"sscape_components", {3 * n, c}});
  shapes.push_back({"sscape_variances", {c}});
  shapes.push_back({"sscape_total_variance", {1}});
  const auto ms = model_file::measurement_array_shapes(m.measurement);
  shapes.insert(shapes.end(), ms.begin(), ms.end());
  meta["arrays"] = model_file::array_list(shapes);
  w.add_text("meta.json", meta.dump(2) + "\n");
  w.write(path);
}

namespace {

SscapeModelFile read_unchecked_json(const std::filesystem::path& path) {
  const std::string where = path.string();
  const NpzReader r(path);  // IOError for a missing, non-zip, truncated or CRC-failing file
  const nlohmann::json meta =
      model_file::read_meta(r, kSscapeModelFormatName, SscapeModelFile::kFormatVersion);
  SscapeModelFile m;
  m.topology = meta["topology"].get<std::string>();
  m.training = meta.value("training", nlohmann::json::object());
  const model_file::ArrayReader a(r);
  SscapeModel& s = m.sscape;
  model_file::read_template(a, meta, where, s.rigged, s.joint_regressor);
  const std::int64_t n = s.rigged.V.rows();
  // Vertices are row-major, so their storage is the vertex-major mean x0 y0 z0 x1 ...
  s.mean = Eigen::Map<const Eigen::VectorXd>(s.rigged.V.data(), 3 * n);
  s.components = a.matrix("sscape_components", 3 * n, -1);
  s.variances = a.vector("sscape_variances", s.components.cols());
  s.total_variance = a.vector("sscape_total_variance", 1)(0);
  s.num_samples = meta.value("num_samples", 0);
  if (meta.value("num_components", std::int64_t{-1}) != s.components.cols())
    throw IOError(where, "meta.json's num_components disagrees with sscape_components (" +
                             std::to_string(s.components.cols()) + " columns)");
  m.measurement = model_file::read_measurement(a, s.rigged.F);
  try {
    validate_sscape_model(m);
  } catch (const InvalidInput& e) {
    throw IOError(where, std::string("inconsistent S-SCAPE model: ") + e.what());
  }
  return m;
}

}  // namespace

SscapeModelFile read_sscape_model(const std::filesystem::path& path) {
  return model_file::with_meta_errors(path, [&] { return read_unchecked_json(path); });
}

std::string model_file_format(const std::filesystem::path& path) {
  return model_file::read_format(path);
}

nlohmann::json describe_sscape_model_json(const SscapeModelFile& m) {
  const SscapeModel& s = m.sscape;
  nlohmann::json j;
  j["format"] = kSscapeModelFormatName;
  j["version"] = SscapeModelFile::kFormatVersion;
  j["topology"] = m.topology;
  j["num_vertices"] = m.num_vertices();
  j["num_faces"] = s.rigged.F.rows();
  j["pca"] = {{"components", s.num_components()},
              {"explained_variance", s.variances.sum() / s.total_variance},
              {"training_meshes", s.num_samples},
              {"variances",
               std::vector<double>(s.variances.data(), s.variances.data() + s.variances.size())}};
  nlohmann::json lm = nlohmann::json::object();
  for (int k = 0; k < kNumLandmarks; ++k) {
    const int v = s.rigged.landmark_vertex[size_t(k)];
    lm[std::string(kLandmarkNames[size_t(k)])] = {
        {"vertex", v}, {"position", {s.rigged.V(v, 0), s.rigged.V(v, 1), s.rigged.V(v, 2)}}};
  }
  j["landmarks"] = lm;
  nlohmann::json joints = nlohmann::json::object();
  const auto& J = s.rigged.skeleton.joints;
  for (int k = 0; k < kNumJoints; ++k)
    joints[std::string(kJointNames[size_t(k)])] = {J(k, 0), J(k, 1), J(k, 2)};
  j["joints"] = joints;
  j["measurement"] = model_file::measurement_json(m.measurement);
  j["training"] = m.training;
  return j;
}

std::string describe_sscape_model(const SscapeModelFile& m) {
  const SscapeModel& s = m.sscape;
  std::ostringstream o;
  o.setf(std::ios::fixed);
  o << "bodyshape S-SCAPE baseline model, format version " << SscapeModelFile::kFormatVersion
    << "\n";
  o << "topology: " << m.topology << " (" << m.num_vertices() << " vertices, " << s.rigged.F.rows()
    << " faces)\n";
  o.precision(1);
  o << "PCA of vertex positions: " << s.num_components() << " components explain "
    << 100 * s.variances.sum() / s.total_variance << " % of the variance of " << s.num_samples
    << " standard-posture training meshes\n";
  o.precision(4);
  o << "landmarks (vertex: x y z, m):\n";
  for (int k = 0; k < kNumLandmarks; ++k) {
    const int v = s.rigged.landmark_vertex[size_t(k)];
    o << "  " << kLandmarkNames[size_t(k)] << ": " << v << ": " << s.rigged.V(v, 0) << " "
      << s.rigged.V(v, 1) << " " << s.rigged.V(v, 2) << "\n";
  }
  o << "joints (x y z, m):\n";
  const auto& J = s.rigged.skeleton.joints;
  for (int k = 0; k < kNumJoints; ++k)
    o << "  " << kJointNames[size_t(k)] << ": " << J(k, 0) << " " << J(k, 1) << " " << J(k, 2)
      << "\n";
  o << "measurement: " << model_file::measurement_line(m.measurement) << "\n";
  o << "training:\n";
  if (m.training.is_object()) {
    for (const auto& [key, value] : m.training.items())
      o << "  " << key << ": " << (value.is_string() ? value.get<std::string>() : value.dump())
        << "\n";
  }
  return o.str();
}

}  // namespace bodyshape
