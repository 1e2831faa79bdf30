#include "bodyshape/model/sscape_model.h"

#include <chrono>
#include <sstream>

#include "bodyshape/core/error.h"
#include "bodyshape/fit/scan_index.h"
#include "bodyshape/geodesic/fast_marching.h"
#include "bodyshape/geodesic/sampling.h"
#include "bodyshape/io/npz.h"
#include "bodyshape/synth/database.h"
#include "model_file.h"

namespace bodyshape {
namespace {

using Clock = std::chrono::steady_clock;
using model_file::RowMatrixd;

double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

}  // namespace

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
  j["measurement"] = {{"chest_level", m.measurement.chest_level},
                      {"waist_level", m.measurement.waist_level},
                      {"hip_level", m.measurement.hip_level},
                      {"torso_faces", m.measurement.torso_faces.size()}};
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
  o << "measurement: chest level vertex " << m.measurement.chest_level << ", waist "
    << m.measurement.waist_level << ", hip " << m.measurement.hip_level << ", "
    << m.measurement.torso_faces.size() << " torso faces\n";
  o << "training:\n";
  if (m.training.is_object()) {
    for (const auto& [key, value] : m.training.items())
      o << "  " << key << ": " << (value.is_string() ? value.get<std::string>() : value.dump())
        << "\n";
  }
  return o.str();
}

std::string SscapeTrainResult::summary() const {
  std::ostringstream o;
  o.setf(std::ios::fixed);
  const SscapeModel& s = model.sscape;
  o << "S-SCAPE trained on " << subjects << " subjects (" << standard_meshes
    << " standard-posture meshes; " << meshes << " meshes for the joint regressor), topology "
    << model.topology << " (" << model.num_vertices() << " vertices)\n";
  o.precision(1);
  o << "PCA: " << s.num_components() << " components explain "
    << 100 * s.variances.sum() / s.total_variance << " % of the variance\n";
  o << "time per stage:";
  for (const auto& [stage, sec] : stage_seconds) o << " " << stage << " " << sec << " s,";
  o << " total " << seconds << " s";
  return o.str();
}

SscapeTrainResult train_sscape_model(const Database& db, const TrainOptions& options,
                                     const SscapeTrainOptions& sscape) {
  const auto t_all = Clock::now();
  if (!(sscape.variance_kept > 0 && sscape.variance_kept <= 1))
    throw InvalidInput("train (S-SCAPE): variance kept must be in (0, 1], not " +
                       std::to_string(sscape.variance_kept));
  auto report = [&](const std::string& stage, int done, int total) {
    if (options.progress) options.progress(stage, done, total);
  };
  // The same meshes, joint regressor, weights and landmark vertices as the main method's model.
  const TemplateStage stage = train_template(db, options);
  SscapeTrainResult result;
  result.stage_seconds = stage.stage_seconds;

  auto t0 = Clock::now();
  report("pca", 0, 1);
  std::vector<Vertices> standard;
  for (size_t i = 0; i < stage.entries.size(); ++i) {
    if (stage.entries[i]->standard) standard.push_back(stage.meshes[i].V);
  }
  SscapeModelFile& m = result.model;
  m.topology = stage.topology;
  m.sscape = train_sscape(standard, stage.rigged.F, stage.rigged.weights,
                          stage.rigged.landmark_vertex, stage.joint_regressor, sscape);
  report("pca", 1, 1);
  result.stage_seconds.emplace_back("pca", seconds_since(t0));

  // Built from the same topology data as train_model's, so both report the same measurements.
  t0 = Clock::now();
  m.measurement =
      make_measurement_template(stage.rigged.F, stage.rigged.weights, stage.topo.landmarks);
  report("measurement", 1, 1);
  result.stage_seconds.emplace_back("measurement", seconds_since(t0));

  result.subjects = static_cast<int>(stage.subjects.size());
  result.meshes = static_cast<int>(stage.meshes.size());
  result.standard_meshes = stage.standard_meshes;
  result.seconds = seconds_since(t_all);
  nlohmann::json& tr = m.training;
  tr = training_provenance(db, stage);
  tr["method"] = "sscape";
  tr["options"] = {
      {"variance_kept", sscape.variance_kept},
      {"procrustes_iterations", sscape.procrustes_iterations},
      {"procrustes_tolerance", sscape.procrustes_tolerance},
      {"weights", to_string(options.weights)},
      {"assets_dir", stage.assets.string()},
      {"joint_regressor",
       {{"support", options.joint_regressor.support}, {"ridge", options.joint_regressor.ridge}}}};
  tr["components"] = m.sscape.num_components();
  tr["explained_variance"] = m.sscape.variances.sum() / m.sscape.total_variance;
  nlohmann::json st = nlohmann::json::object();
  for (const auto& [name, sec] : result.stage_seconds) st[name] = sec;
  tr["stage_seconds"] = st;
  tr["seconds"] = result.seconds;
  validate_sscape_model(m);
  return result;
}

FitRun fit_sscape_scans(const SscapeModelFile& model, const std::vector<Mesh>& scans,
                        const std::vector<LandmarkPositions>& given,
                        const SscapeScansOptions& options) {
  const int n = static_cast<int>(scans.size());
  if (n == 0) throw InvalidInput("S-SCAPE fit: no scans");
  const bool postures = options.mode == FitMode::kPostures;
  if (postures && static_cast<int>(given.size()) != n)
    throw InvalidInput("S-SCAPE fit: postures mode needs one landmark set per scan, got " +
                       std::to_string(given.size()) + " for " + std::to_string(n));
  if (given.empty()) throw InvalidInput("S-SCAPE fit: no landmarks given for the first frame");
  auto report = [&](const std::string& stage, int done, int total) {
    if (options.progress) options.progress(stage, done, total);
  };
  std::vector<ScanIndex> trees;
  trees.reserve(size_t(n));
  for (const Mesh& s : scans) trees.emplace_back(s);

  FitRun run;
  run.frames.resize(size_t(n));
  std::vector<LandmarkPositions> landmarks(static_cast<size_t>(n));
  for (int i = 0; i < n; ++i) {
    FrameFit& f = run.frames[size_t(i)];
    f.index = i;
    if (postures || i == 0) {
      f.landmarks_given = true;
      f.landmarks = snap_landmarks(given[size_t(i)], trees[size_t(i)], "frame " + std::to_string(i),
                                   options.snap, &f.landmark_snap);
      landmarks[size_t(i)] = f.landmarks;
    }
  }
  // Sequence: each later frame's landmarks from the previous frame's body, fitted alone.
  if (!postures) {
    LandmarkSnapOptions anywhere;
    anywhere.max_distance = std::numeric_limits<double>::infinity();
    SscapeFitOptions single = options.fit;
    single.progress = nullptr;
    for (int i = 1; i < n; ++i) {
      report("track", i, n - 1);
      const auto t0 = Clock::now();
      const SscapeFitResult prev =
          fit_sscape(model.sscape, std::vector<Mesh>{scans[size_t(i - 1)]},
                     std::vector<LandmarkPositions>{landmarks[size_t(i - 1)]}, single);
      LandmarkPositions lm;
      for (int k = 0; k < kNumLandmarks; ++k)
        lm.row(k) = prev.posed[0].row(model.sscape.rigged.landmark_vertex[size_t(k)]);
      FrameFit& f = run.frames[size_t(i)];
      f.landmarks = landmarks[size_t(i)] =
          snap_landmarks(lm, trees[size_t(i)], "frame " + std::to_string(i), anywhere);
      f.seconds.landmarks = seconds_since(t0);
    }
  }

  SscapeFitOptions fo = options.fit;
  fo.progress = [&](int a, double mean) {
    if (options.fit.progress) options.fit.progress(a, mean);
    report("fit", a + 1, options.fit.max_alternations);
  };
  const SscapeFitResult r = fit_sscape(model.sscape, scans, landmarks, fo);
  const bool ok = r.status != SolverStatus::kFailed;
  const std::string summary = r.summary();
  for (int i = 0; i < n; ++i) {
    FrameFit& f = run.frames[size_t(i)];
    f.ok = ok;
    f.posture = r.postures[size_t(i)];
    f.fitted = f.body = r.posed[size_t(i)];
    f.seconds.shape = r.seconds / n;
    f.posture_summary = "S-SCAPE: " + summary;
    f.shape_summary = "S-SCAPE: joint fit of " + std::to_string(n) + " frame(s)";
    if (!ok) {
      f.failure = "S-SCAPE fit failed: " + summary;
      ++run.failed;
      continue;
    }
    distance_to_scan(f.body, trees[size_t(i)], f.mean_distance, f.p95_distance);
    f.fitted_landmarks =
        landmarks_on_scan(f.body, model.sscape.rigged.landmark_vertex, trees[size_t(i)]);
    run.shape.frames.push_back(i);
  }
  ShapeEstimate& est = run.shape;
  est.z = est.mean = r.coefficients;
  est.bounded = r.coefficients_at_bound > 0;
  est.body_standard = r.body_standard;
  est.skeleton = r.skeleton;
  est.measurements = measure_standard_posture(r.body_standard, model.measurement);
  {
    FastMarching fm(r.body_standard, model.sscape.rigged.F);
    AverageGeodesicOptions go;
    go.num_sources = options.scale_sources;
    est.scale = est.scale_of_z = average_geodesic_distance(fm, go).mean;
  }
  est.seconds = r.seconds;
  return run;
}

}  // namespace bodyshape
