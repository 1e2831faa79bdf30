#include "bodyshape/model/model.h"

#include <cstring>
#include <sstream>

#include "bodyshape/core/error.h"
#include "bodyshape/io/npz.h"
#include "model_file.h"

namespace bodyshape {
namespace {

using model_file::RowMatrixd;
using model_file::RowMatrixi;

// A 3-D "<f8" array from a list of equally sized square matrices (C order: [k][i][j]).
NpyArray stack_matrices(const std::vector<const Eigen::MatrixXd*>& ms, Eigen::Index n) {
  NpyArray a;
  a.dtype = "<f8";
  a.shape = {static_cast<std::int64_t>(ms.size()), n, n};
  a.data.resize(ms.size() * static_cast<size_t>(n * n) * sizeof(double));
  auto* out = reinterpret_cast<double*>(a.data.data());
  for (const Eigen::MatrixXd* m : ms) {
    for (Eigen::Index i = 0; i < n; ++i) {
      for (Eigen::Index j = 0; j < n; ++j) *out++ = (*m)(i, j);
    }
  }
  return a;
}

void check_gaussian(const Gaussian& g, Eigen::Index d, const std::string& what) {
  if (g.mean.size() != d || g.covariance.rows() != d || g.covariance.cols() != d ||
      g.precision.rows() != d || g.precision.cols() != d)
    throw InvalidInput("model: " + what + " Gaussian is not " + std::to_string(d) + "-dimensional");
  if (!g.mean.allFinite() || !g.covariance.allFinite() || !g.precision.allFinite() ||
      !std::isfinite(g.log_det))
    throw InvalidInput("model: " + what + " Gaussian has non-finite values");
}

}  // namespace

LaplaceTopology Model::laplace_topology() const {
  return LaplaceTopology(rigged.F, rigged.V.rows(), first_neighbor);
}

void validate_model(const Model& m) {
  if (m.topology.empty()) throw InvalidInput("model: empty topology name");
  m.rigged.validate();
  const Eigen::Index n = m.rigged.V.rows();
  const std::string nv = std::to_string(n);
  model_file::validate_regressor(m.joint_regressor, n, "model");
  if (static_cast<Eigen::Index>(m.first_neighbor.size()) != n) {
    throw InvalidInput("model: " + std::to_string(m.first_neighbor.size()) +
                       " first neighbours for " + nv + " vertices");
  }
  // Throws InvalidInput if a first neighbour is not in its vertex's one-ring.
  (void)m.laplace_topology();
  const ShapeSpace& S = m.shape_space;
  const Eigen::Index d = 3 * n + 1;
  if (S.mean.size() != d || S.components.rows() != d) {
    throw InvalidInput("model: shape space of dimension " + std::to_string(S.mean.size()) +
                       ", expected 3·" + nv + " + 1 = " + std::to_string(d));
  }
  if (S.variances.size() != S.components.cols() || S.components.cols() < 1)
    throw InvalidInput("model: shape space needs as many variances as components (at least 1)");
  if (!S.mean.allFinite() || !S.components.allFinite() || !S.variances.allFinite() ||
      !(S.scale_weight > 0) || !std::isfinite(S.scale_weight) || !std::isfinite(S.total_variance))
    throw InvalidInput("model: shape space has non-finite values or a non-positive scale weight");
  if ((S.variances.array() <= 0).any())
    throw InvalidInput("model: shape space has a non-positive variance");
  const LandmarkModel& L = m.landmark_model;
  if (L.radii.size() < 1 || !L.radii.allFinite() || (L.radii.array() <= 0).any())
    throw InvalidInput("model: landmark model needs positive descriptor radii");
  for (int k = 0; k < kNumLandmarks; ++k)
    check_gaussian(L.node[size_t(k)], L.radii.size(),
                   "landmark " + std::string(kLandmarkNames[size_t(k)]) + " node");
  for (int e = 0; e < kNumLandmarks - 1; ++e)
    check_gaussian(L.edge[size_t(e)], 4, "landmark edge " + std::to_string(e));
  if (!L.reference.allFinite()) throw InvalidInput("model: non-finite landmark reference");
  model_file::validate_measurement(m.measurement, n, m.rigged.F, "model");
}

void write_model(const Model& m, const std::filesystem::path& path) {
  validate_model(m);
  NpzWriter w;
  const RiggedTemplate& t = m.rigged;
  const Eigen::Index n = t.V.rows();
  model_file::add_template(w, t, m.joint_regressor);
  w.add_int("first_neighbor", Eigen::Map<const RowMatrixi>(m.first_neighbor.data(), 1, n), true);
  const ShapeSpace& S = m.shape_space;
  w.add("shape_mean", S.mean, true);
  w.add("shape_components", S.components);
  w.add("shape_variances", S.variances, true);
  w.add("shape_scale_weight", Eigen::Matrix<double, 1, 1>::Constant(S.scale_weight), true);
  w.add("shape_total_variance", Eigen::Matrix<double, 1, 1>::Constant(S.total_variance), true);
  const LandmarkModel& L = m.landmark_model;
  const Eigen::Index R = L.radii.size();
  w.add("landmark_radii", L.radii, true);
  RowMatrixd node_mean(kNumLandmarks, R), node_log_det(1, kNumLandmarks);
  std::vector<const Eigen::MatrixXd*> node_cov, node_prec, edge_cov, edge_prec;
  for (int k = 0; k < kNumLandmarks; ++k) {
    const Gaussian& g = L.node[size_t(k)];
    node_mean.row(k) = g.mean.transpose();
    node_log_det(0, k) = g.log_det;
    node_cov.push_back(&g.covariance);
    node_prec.push_back(&g.precision);
  }
  RowMatrixd edge_mean(kNumLandmarks - 1, 4), edge_log_det(1, kNumLandmarks - 1);
  for (int e = 0; e < kNumLandmarks - 1; ++e) {
    const Gaussian& g = L.edge[size_t(e)];
    edge_mean.row(e) = g.mean.transpose();
    edge_log_det(0, e) = g.log_det;
    edge_cov.push_back(&g.covariance);
    edge_prec.push_back(&g.precision);
  }
  w.add("landmark_node_mean", node_mean);
  w.add_raw("landmark_node_covariance", stack_matrices(node_cov, R));
  w.add_raw("landmark_node_precision", stack_matrices(node_prec, R));
  w.add("landmark_node_log_det", node_log_det, true);
  w.add("landmark_edge_mean", edge_mean);
  w.add_raw("landmark_edge_covariance", stack_matrices(edge_cov, 4));
  w.add_raw("landmark_edge_precision", stack_matrices(edge_prec, 4));
  w.add("landmark_edge_log_det", edge_log_det, true);
  w.add("landmark_reference", L.reference);
  model_file::add_measurement(w, m.measurement);

  nlohmann::json meta =
      model_file::common_meta(kModelFormatName, Model::kFormatVersion, m.topology, n, t.F.rows());
  meta["num_components"] = S.num_components();
  meta["shape_num_samples"] = S.num_samples;
  meta["training"] = m.training;
  // The array list (name → shape, dtype) so a reader sees what to expect without numpy.
  auto shapes = model_file::template_array_shapes(n, t.F.rows());
  const std::vector<std::pair<std::string, std::vector<std::int64_t>>> own = {
      {"first_neighbor", {n}},
      {"shape_mean", {3 * n + 1}},
      {"shape_components", {3 * n + 1, S.num_components()}},
      {"shape_variances", {S.num_components()}},
      {"shape_scale_weight", {1}},
      {"shape_total_variance", {1}},
      {"landmark_radii", {R}},
      {"landmark_node_mean", {kNumLandmarks, R}},
      {"landmark_node_covariance", {kNumLandmarks, R, R}},
      {"landmark_node_precision", {kNumLandmarks, R, R}},
      {"landmark_node_log_det", {kNumLandmarks}},
      {"landmark_edge_mean", {kNumLandmarks - 1, 4}},
      {"landmark_edge_covariance", {kNumLandmarks - 1, 4, 4}},
      {"landmark_edge_precision", {kNumLandmarks - 1, 4, 4}},
      {"landmark_edge_log_det", {kNumLandmarks - 1}},
      {"landmark_reference", {kNumLandmarks, 3}}};
  shapes.insert(shapes.end(), own.begin(), own.end());
  const auto measurement = model_file::measurement_array_shapes(m.measurement);
  shapes.insert(shapes.end(), measurement.begin(), measurement.end());
  const nlohmann::json arrays = model_file::array_list(shapes);
  meta["arrays"] = arrays;
  w.add_text("meta.json", meta.dump(2) + "\n");
  w.write(path);
}

namespace {

Model read_model_unchecked_json(const std::filesystem::path& path) {
  const std::string where = path.string();
  const NpzReader r(path);  // IOError for a missing, non-zip, truncated or CRC-failing file
  const nlohmann::json meta = model_file::read_meta(r, kModelFormatName, Model::kFormatVersion);
  Model m;
  m.topology = meta["topology"].get<std::string>();
  m.training = meta.value("training", nlohmann::json::object());
  const model_file::ArrayReader a(r);
  RiggedTemplate& t = m.rigged;
  model_file::read_template(a, meta, where, t, m.joint_regressor);
  const std::int64_t n = t.V.rows();
  m.first_neighbor = model_file::to_std(a.int_vector("first_neighbor", n));
  ShapeSpace& S = m.shape_space;
  S.mean = a.vector("shape_mean", 3 * n + 1);
  {
    const RowMatrixd U = a.matrix("shape_components", 3 * n + 1, -1);
    S.components = U;
  }
  S.variances = a.vector("shape_variances", S.components.cols());
  S.scale_weight = a.vector("shape_scale_weight", 1)(0);
  S.total_variance = a.vector("shape_total_variance", 1)(0);
  S.num_samples = meta.value("shape_num_samples", 0);
  LandmarkModel& L = m.landmark_model;
  L.radii = a.vector("landmark_radii", -1);
  const std::int64_t R = L.radii.size();
  const RowMatrixd node_mean = a.matrix("landmark_node_mean", kNumLandmarks, R);
  const auto node_cov = a.stack("landmark_node_covariance", kNumLandmarks, R);
  const auto node_prec = a.stack("landmark_node_precision", kNumLandmarks, R);
  const Eigen::VectorXd node_ld = a.vector("landmark_node_log_det", kNumLandmarks);
  for (int k = 0; k < kNumLandmarks; ++k) {
    Gaussian& g = L.node[size_t(k)];
    g.mean = node_mean.row(k).transpose();
    g.covariance = node_cov[size_t(k)];
    g.precision = node_prec[size_t(k)];
    g.log_det = node_ld(k);
  }
  const RowMatrixd edge_mean = a.matrix("landmark_edge_mean", kNumLandmarks - 1, 4);
  const auto edge_cov = a.stack("landmark_edge_covariance", kNumLandmarks - 1, 4);
  const auto edge_prec = a.stack("landmark_edge_precision", kNumLandmarks - 1, 4);
  const Eigen::VectorXd edge_ld = a.vector("landmark_edge_log_det", kNumLandmarks - 1);
  for (int e = 0; e < kNumLandmarks - 1; ++e) {
    Gaussian& g = L.edge[size_t(e)];
    g.mean = edge_mean.row(e).transpose();
    g.covariance = edge_cov[size_t(e)];
    g.precision = edge_prec[size_t(e)];
    g.log_det = edge_ld(e);
  }
  L.reference = a.matrix("landmark_reference", kNumLandmarks, 3);
  m.measurement = model_file::read_measurement(a, t.F);
  try {
    validate_model(m);
  } catch (const InvalidInput& e) {
    throw IOError(where, std::string("inconsistent model: ") + e.what());
  }
  return m;
}

}  // namespace

Model read_model(const std::filesystem::path& path) {
  return model_file::with_meta_errors(path, [&] { return read_model_unchecked_json(path); });
}

void check_topology(const Model& m, const Mesh& mesh, const std::string& source) {
  const auto& F = m.rigged.F;
  const std::string model_topo = "the model's topology \"" + m.topology + "\" has " +
                                 std::to_string(m.num_vertices()) + " vertices and " +
                                 std::to_string(F.rows()) + " faces";
  if (mesh.V.rows() != m.num_vertices() || mesh.F.rows() != F.rows()) {
    throw IOError(source, "not in the model's topology: the mesh has " +
                              std::to_string(mesh.V.rows()) + " vertices and " +
                              std::to_string(mesh.F.rows()) + " faces, " + model_topo);
  }
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    if (mesh.F.row(f) != F.row(f)) {
      throw IOError(source, "not in the model's topology: face " + std::to_string(f) +
                                " differs (same counts, other connectivity), " + model_topo);
    }
  }
}

nlohmann::json describe_model_json(const Model& m) {
  nlohmann::json j;
  j["format"] = kModelFormatName;
  j["version"] = Model::kFormatVersion;
  j["topology"] = m.topology;
  j["num_vertices"] = m.num_vertices();
  j["num_faces"] = m.rigged.F.rows();
  const ShapeSpace& S = m.shape_space;
  j["shape_space"] = {{"dimension", S.dimension()},
                      {"components", S.num_components()},
                      {"explained_variance", S.explained_variance()},
                      {"training_meshes", S.num_samples},
                      {"scale_weight", S.scale_weight},
                      {"mean_scale_m", S.mean(S.dimension() - 1) / S.scale_weight},
                      {"variances", std::vector<double>(S.variances.data(),
                                                        S.variances.data() + S.variances.size())}};
  nlohmann::json lm = nlohmann::json::object();
  for (int k = 0; k < kNumLandmarks; ++k) {
    const int v = m.rigged.landmark_vertex[size_t(k)];
    lm[std::string(kLandmarkNames[size_t(k)])] = {
        {"vertex", v}, {"position", {m.rigged.V(v, 0), m.rigged.V(v, 1), m.rigged.V(v, 2)}}};
  }
  j["landmarks"] = lm;
  nlohmann::json joints = nlohmann::json::object();
  const auto& J = m.rigged.skeleton.joints;
  for (int k = 0; k < kNumJoints; ++k)
    joints[std::string(kJointNames[size_t(k)])] = {J(k, 0), J(k, 1), J(k, 2)};
  j["joints"] = joints;
  j["landmark_model"] = {{"radii_m", std::vector<double>(m.landmark_model.radii.data(),
                                                         m.landmark_model.radii.data() +
                                                             m.landmark_model.radii.size())}};
  j["measurement"] = model_file::measurement_json(m.measurement);
  j["training"] = m.training;
  return j;
}

std::string describe_model(const Model& m) {
  std::ostringstream o;
  o.setf(std::ios::fixed);
  const ShapeSpace& S = m.shape_space;
  o << "bodyshape model, format version " << Model::kFormatVersion << "\n";
  o << "topology: " << m.topology << " (" << m.num_vertices() << " vertices, " << m.rigged.F.rows()
    << " faces)\n";
  o.precision(1);
  o << "shape space: " << S.num_components() << " components explain "
    << 100 * S.explained_variance() << " % of the variance of " << S.num_samples
    << " training meshes (dimension " << S.dimension() << ")\n";
  o.precision(4);
  o << "mean scale s: " << S.mean(S.dimension() - 1) / S.scale_weight << " m\n";
  o << "landmarks (vertex: x y z, m):\n";
  for (int k = 0; k < kNumLandmarks; ++k) {
    const int v = m.rigged.landmark_vertex[size_t(k)];
    o << "  " << kLandmarkNames[size_t(k)] << ": " << v << ": " << m.rigged.V(v, 0) << " "
      << m.rigged.V(v, 1) << " " << m.rigged.V(v, 2) << "\n";
  }
  o << "joints (x y z, m):\n";
  const auto& J = m.rigged.skeleton.joints;
  for (int k = 0; k < kNumJoints; ++k)
    o << "  " << kJointNames[size_t(k)] << ": " << J(k, 0) << " " << J(k, 1) << " " << J(k, 2)
      << "\n";
  o << "measurement: " << model_file::measurement_line(m.measurement) << "\n";
  if (!m.training.is_object()) {
    o << "training: (none recorded)\n";
    return o.str();
  }
  // One line per provenance entry; lists of subjects as ranges ("0-113"), not 114 lines.
  o << "training:\n";
  for (const auto& [key, value] : m.training.items()) {
    o << "  " << key << ": ";
    if (key == "subjects" && value.is_array()) {
      std::vector<int> s;
      for (const auto& x : value)
        if (x.is_number_integer()) s.push_back(x.get<int>());
      for (size_t i = 0; i < s.size();) {
        size_t j = i;
        while (j + 1 < s.size() && s[j + 1] == s[j] + 1) ++j;
        o << (i ? "," : "") << s[i];
        if (j > i) o << "-" << s[j];
        i = j + 1;
      }
      o << "\n";
    } else {
      o << (value.is_string() ? value.get<std::string>() : value.dump()) << "\n";
    }
  }
  return o.str();
}

}  // namespace bodyshape
