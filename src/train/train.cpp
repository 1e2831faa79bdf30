#include "bodyshape/train/train.h"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <ctime>
#include <map>
#include <numeric>
#include <set>
#include <sstream>

#include "bodyshape/core/clock.h"
#include "bodyshape/core/enum_names.h"
#include "bodyshape/core/error.h"
#include "bodyshape/geodesic/fast_marching.h"
#include "bodyshape/io/assets.h"
#include "bodyshape/io/mesh_io.h"
#include "bodyshape/skeleton/bone_heat.h"
#include "bodyshape/synth/clothes.h"
#include "bodyshape/synth/database.h"
#include "bodyshape/synth/subject.h"

namespace bodyshape {
namespace {

// The plane through the hm08 point p on a proxy V: between the nearest proxy vertex at or above
// p's height and the nearest below it, of the 8 nearest to p (MeasurementLevel).
MeasurementLevel interpolated_level(const Vertices& V, const Eigen::RowVector3d& p) {
  const Eigen::VectorXd d2 = (V.rowwise() - p).rowwise().squaredNorm();
  std::vector<int> order(static_cast<size_t>(V.rows()));
  std::iota(order.begin(), order.end(), 0);
  const size_t k = std::min<size_t>(8, order.size());
  std::partial_sort(order.begin(), order.begin() + static_cast<std::ptrdiff_t>(k), order.end(),
                    [&](int a, int b) { return d2(a) < d2(b); });
  int above = -1, below = -1;
  for (size_t i = 0; i < k; ++i) {
    const int v = order[i];
    if (V(v, 1) >= p(1)) {
      if (above < 0) above = v;
    } else if (below < 0) {
      below = v;
    }
  }
  if (above < 0 || below < 0) return vertex_level(order[0]);
  const double t = (V(above, 1) - p(1)) / (V(above, 1) - V(below, 1));
  return MeasurementLevel{above, below, t};
}

}  // namespace

constexpr EnumNames<WeightsMethod, 2> kWeightsMethodNames{
    {{WeightsMethod::kAssets, "assets"}, {WeightsMethod::kBoneHeat, "bone-heat"}}};

const char* to_string(WeightsMethod m) {
  return enum_name(kWeightsMethodNames, m);
}

std::string model_topology_name(const std::string& database_topology) {
  // database.json names the full resolution by its MakeHuman topology (hm08_landmarks().topology);
  // the model uses the resolution names of DatabaseOptions::resolution throughout.
  if (database_topology == "makehuman-hm08-body" || database_topology == "full") return "full";
  return database_topology;
}

TopologyData topology_data(const BodyFactory& factory, const std::string& topology) {
  // The neutral body: faces, weights and landmark vertices are topology data (the same for
  // every subject), so any subject gives them; subject_template validates the topology name.
  const Subject neutral = make_subject(factory, ShapeParameters{});
  const RiggedTemplate t = subject_template(factory, neutral, topology);
  TopologyData d;
  d.F = t.F;
  d.weights = t.weights;
  const TemplateLandmarks& hm08 = hm08_landmarks();
  if (topology == "full") {
    d.landmarks = hm08;
    d.chest = vertex_level(hm08.chest_level);
    d.waist = vertex_level(hm08.waist_level);
    d.hip = vertex_level(hm08.hip_level);
    return d;
  }
  // A proxy: subject_template already mapped the 14 landmarks to their nearest proxy vertices
  // on the neutral base body; the measurement planes are put through the hm08 level vertices.
  d.landmarks.topology = topology;
  d.landmarks.num_vertices = static_cast<int>(t.V.rows());
  d.landmarks.vertex = t.landmark_vertex;
  const ProxyFit& fit = factory.proxy(factory.proxy_path(topology.substr(6)));
  const Vertices& base = factory.model().base_mesh().V;
  const Mesh base_fit = fit_proxy_mesh(fit, base);
  d.chest = interpolated_level(base_fit.V, base.row(hm08.chest_level));
  d.waist = interpolated_level(base_fit.V, base.row(hm08.waist_level));
  d.hip = interpolated_level(base_fit.V, base.row(hm08.hip_level));
  return d;
}

MeasurementTemplate measurement_template(const TopologyData& topo) {
  return make_measurement_template(topo.F, topo.weights, topo.chest, topo.waist, topo.hip);
}

WeightsMethod parse_weights_method(const std::string& name) {
  return parse_enum(kWeightsMethodNames, name, "weights method");
}

SkinWeights template_weights(const TopologyData& topo, const Vertices& template_V,
                             const Skeleton& skeleton, WeightsMethod method) {
  switch (method) {
    case WeightsMethod::kBoneHeat:
      return bone_heat_weights(template_V, topo.F, skeleton).weights;
    case WeightsMethod::kAssets:
      if (topo.weights.rows() != template_V.rows()) {
        throw InvalidInput("template weights: the asset weights have " +
                           std::to_string(topo.weights.rows()) + " rows, the template " +
                           std::to_string(template_V.rows()) + " vertices");
      }
      return topo.weights;
  }
  throw InvalidInput("template weights: unknown method");
}

std::vector<int> parse_subject_list(const std::string& list) {
  std::vector<int> out;
  auto number = [&](const std::string& s, const std::string& item) {
    if (s.empty() || s.size() > 9 || s.find_first_not_of("0123456789") != std::string::npos)
      throw InvalidInput("subject list \"" + list + "\": item \"" + item +
                         "\" is not a subject number or a range A-B (e.g. \"0-9,12\")");
    return std::stoi(s);
  };
  std::stringstream ss(list);
  std::string item;
  bool any = false;
  while (std::getline(ss, item, ',')) {
    any = true;
    item.erase(0, item.find_first_not_of(" \t"));
    item.erase(item.find_last_not_of(" \t") + 1);
    const auto dash = item.find('-');
    if (dash == std::string::npos) {
      out.push_back(number(item, item));
      continue;
    }
    const int a = number(item.substr(0, dash), item), b = number(item.substr(dash + 1), item);
    if (b < a)
      throw InvalidInput("subject list \"" + list + "\": range \"" + item + "\" is descending");
    for (int s = a; s <= b; ++s) out.push_back(s);
  }
  if (!any || list.back() == ',')
    throw InvalidInput("subject list \"" + list + "\" is empty or ends with a comma");
  std::vector<int> sorted = out;
  std::sort(sorted.begin(), sorted.end());
  const auto dup = std::adjacent_find(sorted.begin(), sorted.end());
  if (dup != sorted.end())
    throw InvalidInput("subject list \"" + list + "\": subject " + std::to_string(*dup) +
                       " is listed twice");
  return sorted;
}

std::string TrainResult::summary() const {
  std::ostringstream o;
  o.setf(std::ios::fixed);
  const ShapeSpace& S = model.shape_space;
  o << "trained on " << subjects << " subjects, " << meshes << " meshes (" << standard_meshes
    << " in the standard posture), topology " << model.topology << " (" << model.num_vertices()
    << " vertices, " << model.rigged.F.rows() << " faces)\n";
  o.precision(1);
  o << "shape space: " << S.num_components() << " components explain "
    << 100 * S.explained_variance() << " % of the variance\n";
  o << "time per stage:";
  for (const auto& [stage, s] : stage_seconds) o << " " << stage << " " << s << " s,";
  o << " total " << seconds << " s";
  return o.str();
}

TemplateStage train_template(const Database& db, const TrainOptions& options) {
  if (db.meshes.empty())
    throw InvalidInput("train: the database " + db.dir.string() + " has no meshes");
  auto report = [&](const std::string& stage, int done, int total) {
    if (options.progress) options.progress(stage, done, total);
  };
  TemplateStage result;
  auto stage_done = [&](const std::string& stage, Clock::time_point t0) {
    result.stage_seconds.emplace_back(stage, seconds_since(t0));
  };
  // --- The training subjects and their meshes. ---
  std::set<int> in_db;
  for (const DatabaseEntry& e : db.meshes) in_db.insert(e.subject);
  std::vector<int>& subjects = result.subjects;
  subjects = options.subjects;
  if (subjects.empty()) subjects.assign(in_db.begin(), in_db.end());
  std::sort(subjects.begin(), subjects.end());
  if (std::adjacent_find(subjects.begin(), subjects.end()) != subjects.end())
    throw InvalidInput("train: a subject is listed twice");
  for (int s : subjects) {
    if (!in_db.count(s)) {
      throw InvalidInput("train: subject " + std::to_string(s) + " is not in the database " +
                         db.dir.string() + " (its subjects are " + std::to_string(*in_db.begin()) +
                         "-" + std::to_string(*in_db.rbegin()) + ")");
    }
  }
  const std::set<int> chosen(subjects.begin(), subjects.end());
  std::vector<const DatabaseEntry*>& entries = result.entries;
  std::set<int> with_standard;
  for (const DatabaseEntry& e : db.meshes) {
    if (!chosen.count(e.subject)) continue;
    entries.push_back(&e);
    if (e.standard) with_standard.insert(e.subject);
  }
  for (int s : subjects) {
    if (!with_standard.count(s))
      throw InvalidInput("train: subject " + std::to_string(s) +
                         " has no standard-posture mesh (the template is their mean)");
  }
  if (entries.size() < 2) throw InvalidInput("train: need at least 2 training meshes");

  // --- a. Read the meshes. ---
  auto t0 = Clock::now();
  const int k = static_cast<int>(entries.size());
  std::vector<Mesh>& meshes = result.meshes;
  meshes.resize(entries.size());
  for (int i = 0; i < k; ++i) {
    meshes[size_t(i)] = read_mesh(entries[size_t(i)]->file);
    const Mesh& m = meshes[size_t(i)];
    if (m.V.rows() != meshes[0].V.rows() || m.F.rows() != meshes[0].F.rows() ||
        m.F != meshes[0].F) {
      throw IOError(
          entries[size_t(i)]->file.string(),
          "not in the topology of the database's first training mesh " + entries[0]->file.string());
    }
    if (db.num_vertices > 0 && m.V.rows() != db.num_vertices) {
      throw IOError(entries[size_t(i)]->file.string(), "has " + std::to_string(m.V.rows()) +
                                                           " vertices, database.json says " +
                                                           std::to_string(db.num_vertices));
    }
    report("read", i + 1, k);
  }
  stage_done("read", t0);

  // --- b. The rigged template. ---
  t0 = Clock::now();
  report("template", 0, 3);
  result.assets = options.assets_dir.empty() ? assets_dir() : options.assets_dir;
  const BodyFactory factory(result.assets);
  const std::string& topology = result.topology = model_topology_name(db.topology);
  const TopologyData& topo = result.topo = topology_data(factory, topology);
  if (topo.F.rows() != meshes[0].F.rows() || topo.F != meshes[0].F) {
    throw InvalidInput("train: the database meshes are not in the MakeHuman topology \"" +
                       topology + "\" of the assets (" + std::to_string(topo.F.rows()) +
                       " faces, the meshes have " + std::to_string(meshes[0].F.rows()) + ")");
  }
  RiggedTemplate& t = result.rigged;
  t.F = meshes[0].F;
  // V = the plain vertex mean of the standard-posture meshes, not Procrustes-aligned: the rest
  // meshes share the rest frame (MakeHuman rest pose: Y up, facing +Z, DESIGN §8) and their joints
  // in database.json are given in it, so aligning would only move the mean off the frame the
  // skeleton and the joint regressor are learned in, for no gain in shape.
  t.V = Vertices::Zero(meshes[0].V.rows(), 3);
  Eigen::Matrix<double, kNumJoints, 3, Eigen::RowMajor> mean_joints =
      Eigen::Matrix<double, kNumJoints, 3, Eigen::RowMajor>::Zero();
  int& standard = result.standard_meshes;
  standard = 0;
  for (int i = 0; i < k; ++i) {
    if (!entries[size_t(i)]->standard) continue;
    t.V += meshes[size_t(i)].V;
    mean_joints += entries[size_t(i)]->joints;
    ++standard;
  }
  t.V /= standard;
  mean_joints /= standard;
  report("template", 1, 3);
  {
    // The regressor learns from every training mesh (all postures) with its database joints.
    std::vector<Vertices> Vs;
    std::vector<Skeleton> Js;
    Vs.reserve(meshes.size());
    for (int i = 0; i < k; ++i) {
      Vs.push_back(meshes[size_t(i)].V);
      Skeleton s;
      s.joints = entries[size_t(i)]->joints;
      Js.push_back(s);
    }
    Skeleton mean_skeleton;
    mean_skeleton.joints = mean_joints;
    result.joint_regressor =
        train_joint_regressor(Vs, Js, t.V, mean_skeleton, options.joint_regressor);
  }
  t.skeleton = result.joint_regressor.apply(t.V);
  report("template", 2, 3);
  t.weights = template_weights(topo, t.V, t.skeleton, options.weights);
  t.landmark_vertex = topo.landmarks.vertex;
  t.validate();
  report("template", 3, 3);
  stage_done("template", t0);

  return result;
}

nlohmann::json training_provenance(const Database& db, const TemplateStage& stage) {
  nlohmann::json tr;
  tr["database"] = std::filesystem::absolute(db.dir).lexically_normal().string();
  tr["database_topology"] = db.topology;
  tr["subjects"] = stage.subjects;
  tr["num_meshes"] = stage.meshes.size();
  tr["num_standard_meshes"] = stage.standard_meshes;
  tr["date"] = utc_now();
  tr["bodyshape_version"] = BODYSHAPE_VERSION;
  return tr;
}

TrainResult train_model(const Database& db, const TrainOptions& options) {
  const auto t_all = Clock::now();
  if (!(options.variance_kept > 0 && options.variance_kept <= 1))
    throw InvalidInput("train: variance kept must be in (0, 1], not " +
                       std::to_string(options.variance_kept));
  auto report = [&](const std::string& stage, int done, int total) {
    if (options.progress) options.progress(stage, done, total);
  };
  TrainResult result;
  auto stage_done = [&](const std::string& stage, Clock::time_point t0) {
    result.stage_seconds.emplace_back(stage, seconds_since(t0));
  };

  // --- a, b. The training meshes and the rigged template (shared with the S-SCAPE baseline).
  TemplateStage tmpl = train_template(db, options);
  result.stage_seconds = tmpl.stage_seconds;
  Model& model = result.model;
  model.topology = tmpl.topology;
  model.rigged = tmpl.rigged;
  model.joint_regressor = tmpl.joint_regressor;
  const RiggedTemplate& t = model.rigged;
  const std::vector<Mesh>& meshes = tmpl.meshes;
  const TopologyData& topo = tmpl.topo;
  const int k = static_cast<int>(meshes.size());
  const int standard = tmpl.standard_meshes;
  const std::vector<int>& subjects = tmpl.subjects;
  const std::filesystem::path& assets = tmpl.assets;

  // --- c. The shape space (paper §4.2): scale s per mesh, then PCA of [ω, s]. ---
  auto t0 = Clock::now();
  std::vector<double> scales(meshes.size());
  for (int i = 0; i < k; ++i) {
    FastMarching fm(meshes[size_t(i)].V, meshes[size_t(i)].F);
    scales[size_t(i)] = average_geodesic_distance(fm, options.geodesic).mean;  // parallel inside
    report("scale", i + 1, k);
  }
  stage_done("scale", t0);
  t0 = Clock::now();
  report("shape space", 0, k + 1);
  const LaplaceTopology laplace(t.F, t.V);  // longest-edge first neighbours (stable frames)
  model.first_neighbor = laplace.first_neighbor();
  {
    // Feature rows are built here (not via the vector-of-meshes overload) so the meshes are not
    // copied once more: at full resolution each copy of the paper-sized database is 170 MB.
    Eigen::MatrixXd X(k, 3 * t.V.rows() + 1);
#pragma omp parallel for schedule(dynamic)
    for (int i = 0; i < k; ++i) {
      X.row(i) =
          feature_vector(laplace_coordinates(meshes[size_t(i)].V, laplace), scales[size_t(i)])
              .transpose();
    }
    report("shape space", k, k + 1);
    ShapeSpaceOptions so;
    so.variance_kept = options.variance_kept;
    model.shape_space = train_shape_space(std::move(X), so);
  }
  report("shape space", k + 1, k + 1);
  stage_done("shape space", t0);

  // --- d. The landmark model (paper §4.1). ---
  t0 = Clock::now();
  report("landmarks", 0, k);
  {
    LandmarkModelOptions lo = options.landmark;
    lo.progress = [&](int done, int total) {
      if (options.landmark.progress) options.landmark.progress(done, total);
      report("landmarks", done, total);
    };
    model.landmark_model = train_landmark_model(meshes, t.landmark_vertex, lo);
  }
  stage_done("landmarks", t0);

  // --- e. The measurement template (DESIGN §10). ---
  t0 = Clock::now();
  model.measurement = measurement_template(topo);
  report("measurement", 1, 1);
  stage_done("measurement", t0);

  result.subjects = static_cast<int>(subjects.size());
  result.meshes = k;
  result.standard_meshes = standard;
  result.seconds = seconds_since(t_all);

  nlohmann::json& tr = model.training;
  tr = training_provenance(db, tmpl);
  tr["options"] = {
      {"variance_kept", options.variance_kept},
      {"weights", to_string(options.weights)},
      {"assets_dir", assets.string()},
      {"landmark",
       {{"canonical_landmarks", options.landmark.canonical_landmarks},
        {"ridge", options.landmark.ridge},
        {"seed", options.landmark.seed}}},
      {"joint_regressor",
       {{"support", options.joint_regressor.support}, {"ridge", options.joint_regressor.ridge}}},
      {"geodesic",
       {{"num_sources", options.geodesic.num_sources}, {"seed", options.geodesic.seed}}}};
  tr["components"] = model.shape_space.num_components();
  tr["explained_variance"] = model.shape_space.explained_variance();
  nlohmann::json st = nlohmann::json::object();
  for (const auto& [stage, s] : result.stage_seconds) st[stage] = s;
  tr["stage_seconds"] = st;
  tr["seconds"] = result.seconds;
  validate_model(model);
  return result;
}

}  // namespace bodyshape
