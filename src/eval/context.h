// What the evaluation protocols share (eval/*.cpp): the experiment context (options, sizes,
// output folder, the training database, both trained models with their cache, one fit of one
// method, metrics and files) and small helpers for distances and measurement errors.
#pragma once

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <iomanip>
#include <limits>
#include <optional>
#include <sstream>

#include "bodyshape/core/clock.h"
#include "bodyshape/core/error.h"
#include "bodyshape/eval/eval.h"
#include "bodyshape/fit/fit_io.h"
#include "bodyshape/fit/pipeline.h"
#include "bodyshape/io/atomic_file.h"
#include "bodyshape/io/mesh_io.h"
#include "bodyshape/landmarks/landmarks.h"
#include "bodyshape/model/model.h"
#include "bodyshape/model/sscape_model.h"
#include "bodyshape/synth/database.h"
#include "bodyshape/synth/population.h"
#include "bodyshape/synth/scan_set.h"
#include "bodyshape/synth/subject.h"
#include "bodyshape/train/sscape_train.h"
#include "bodyshape/train/train.h"
#include "bodyshape/train/trained_models.h"

namespace bodyshape::eval_internal {

namespace fs = std::filesystem;
using json = nlohmann::json;
using Clock = std::chrono::steady_clock;

inline constexpr int kOurs = 0, kSscape = 1;
inline constexpr const char* kMethod[2] = {"ours", "sscape"};
inline constexpr const char* kMethodTitle[2] = {"ours (posture-invariant)", "S-SCAPE"};

inline double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

// FNV-1a of a string as 16 hex digits (the model cache's folder key; stable across runs).
inline std::string fnv1a_hex(const std::string& s) {
  std::uint64_t h = 1469598103934665603ull;
  for (unsigned char c : s) {
    h ^= c;
    h *= 1099511628211ull;
  }
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(h));
  return buf;
}

inline json sizes_json(const EvalSizes& s) {
  json j = {{"database_subjects", s.database_subjects},
            {"database_postures", s.database_postures},
            {"test_subjects", s.test_subjects},
            {"test_postures", s.test_postures},
            {"frames", s.frames},
            {"voxel_m", s.voxel},
            {"canonical_landmarks", s.canonical_landmarks}};
  if (s.scan_vertices > 0) j["scan_vertices"] = s.scan_vertices;
  return j;
}

inline json seeds_json(const EvalSeeds& s) {
  return {{"database", s.database}, {"e2", s.e2}, {"e3", s.e3}, {"e4", s.e4}, {"noise", s.noise}};
}

inline json measurements_mm(const Measurements& m) {
  return {{"height", m.height * 1000},
          {"chest", m.chest * 1000},
          {"waist", m.waist * 1000},
          {"hip", m.hip * 1000}};
}

// Estimate − truth, mm, in the order height, waist, chest, hip.
inline std::array<double, 4> measurement_errors_mm(const Measurements& e, const Measurements& t) {
  return {(e.height - t.height) * 1000, (e.waist - t.waist) * 1000, (e.chest - t.chest) * 1000,
          (e.hip - t.hip) * 1000};
}
inline constexpr const char* kMeasure[4] = {"height", "waist", "chest", "hip"};

inline std::vector<double> to_truth_mm(const Vertices& body, const Vertices& truth) {
  if (body.rows() != truth.rows())
    throw InvalidInput("eval: estimated body has " + std::to_string(body.rows()) +
                       " vertices, the ground truth " + std::to_string(truth.rows()));
  const Eigen::VectorXd d = (body - truth).rowwise().norm() * 1000.0;
  return {d.data(), d.data() + d.size()};
}

// Distance of every vertex to the closest point of the surface (paper §6.1: "distance between
// each vertex of the result and its closest point on the input data"), mm.
inline std::vector<double> to_surface_mm(const Vertices& body, const Mesh& surface) {
  const Eigen::VectorXd d = signed_distances(body, surface).cwiseAbs() * 1000.0;
  return {d.data(), d.data() + d.size()};
}

inline void append(std::vector<double>& a, const std::vector<double>& b) {
  a.insert(a.end(), b.begin(), b.end());
}

// The cumulative distribution as a curve: x = distance (mm), y = % of vertices at most that far.
inline PlotSeries cumulative_series(const std::string& title, std::vector<double> d) {
  PlotSeries s;
  s.title = title;
  std::sort(d.begin(), d.end());
  if (d.empty()) return s;
  const int steps = 400;
  s.x.push_back(0);
  s.y.push_back(0);
  for (int k = 1; k <= steps; ++k) {
    const double q = double(k) / steps;
    const size_t i = std::min(d.size() - 1, size_t(std::ceil(q * double(d.size()))) - 1);
    s.x.push_back(d[i]);
    s.y.push_back(100.0 * double(i + 1) / double(d.size()));
  }
  return s;
}

// CSV of cumulative curves: for each percentage, each series' distance.
inline std::string cumulative_csv(
    const std::vector<std::pair<std::string, std::vector<double>>>& sets) {
  std::ostringstream o;
  o << std::setprecision(6) << "percent_of_vertices";
  std::vector<std::vector<double>> sorted;
  for (const auto& [name, d] : sets) {
    o << "," << name << "_mm";
    sorted.push_back(d);
    std::sort(sorted.back().begin(), sorted.back().end());
  }
  o << "\n";
  for (int p = 1; p <= 100; ++p) {
    o << p;
    for (const auto& d : sorted) {
      o << ",";
      if (!d.empty())
        o << d[std::min(d.size() - 1, size_t(std::ceil(p / 100.0 * double(d.size()))) - 1)];
    }
    o << "\n";
  }
  return o.str();
}

inline std::string casual_clothes(bool male, int k) {
  static const char* kMale[] = {"male_casualsuit01", "male_casualsuit02", "male_casualsuit03",
                                "male_casualsuit04", "male_casualsuit05", "male_casualsuit06"};
  static const char* kFemale[] = {"female_casualsuit01", "female_casualsuit02"};
  return male ? kMale[k % 6] : kFemale[k % 2];
}

struct Trained {
  Model ours;
  SscapeModelFile sscape;
  json info;
};

// The true body's measurements in the models' topology by the models' measurement template
// (the subject's own standard-posture body as a proxy mesh), so that a measurement error is the
// fit's and not the difference between the hm08 body's and the proxy's sections.
inline Measurements truth_in_topology(const BodyFactory& f, const ShapeParameters& p,
                                      const Trained& t) {
  const RiggedTemplate rt = subject_template(f, make_subject(f, p), t.ours.topology);
  return measure_standard_posture(rt.V, t.ours.measurement);
}

struct FitOutcome {
  bool ok = false;
  std::string error;
  FitRun run;
  double seconds = 0;
};

// What every experiment shares: options, sizes, the output folder, the metrics and the files.
class Context {
 public:
  Context(Experiment e, const BodyFactory& f, const EvalOptions& o)
      : factory(f), options(o), t0_(Clock::now()) {
    result.experiment = e;
    if (o.out.empty()) throw InvalidInput("eval: no output folder given");
    sizes = default_sizes(e, o.quick);
    const EvalSizes& v = o.sizes;
    auto take = [](auto& a, auto b) {
      if (b > 0) a = b;
    };
    take(sizes.database_subjects, v.database_subjects);
    take(sizes.database_postures, v.database_postures);
    take(sizes.test_subjects, v.test_subjects);
    if (e == Experiment::kE1 && v.test_postures <= 0)  // every mesh of a smaller database
      sizes.test_postures =
          std::min(sizes.test_postures,
                   v.database_postures > 0 ? v.database_postures : sizes.database_postures);
    take(sizes.test_postures, v.test_postures);
    take(sizes.frames, v.frames);
    take(sizes.voxel, v.voxel);
    take(sizes.scan_vertices, v.scan_vertices);
    take(sizes.canonical_landmarks, v.canonical_landmarks);
    if (sizes.database_subjects < 4)
      throw InvalidInput("eval: the training database needs at least 4 subjects, not " +
                         std::to_string(sizes.database_subjects));
    if (sizes.database_postures < 1)
      throw InvalidInput("eval: database postures must be at least 1");
    if (e == Experiment::kE1 && sizes.test_postures > sizes.database_postures)
      throw InvalidInput("eval E1: " + std::to_string(sizes.test_postures) +
                         " test postures per subject, the database has " +
                         std::to_string(sizes.database_postures));
    if (e == Experiment::kE2 && (sizes.test_postures < 1 || sizes.test_postures > 20))
      throw InvalidInput("eval E2: postures per subject must be in 1..20");
    if ((e == Experiment::kE3 || e == Experiment::kE4) && sizes.frames < 2)
      throw InvalidInput("eval: a sequence needs at least 2 frames");
    if (e != Experiment::kE1 && !(sizes.voxel >= 0.002 && sizes.voxel <= 0.05))
      throw InvalidInput("eval: voxel size " + std::to_string(sizes.voxel) +
                         " m outside [0.002, 0.05]");
    if (sizes.scan_vertices != 0 && sizes.scan_vertices < 100)
      throw InvalidInput("eval: scans decimated to " + std::to_string(sizes.scan_vertices) +
                         " vertices; give 0 (no decimation) or at least 100");
    out = o.out;
    fs::create_directories(out);
    fit_ours = o.fit;
    fit_sscape = o.sscape_fit;
    if (o.quick) apply_quick_caps(fit_ours, fit_sscape);
    metrics["experiment"] = to_string(e);
    metrics["options"] = {
        {"quick", o.quick},
        {"resolution", o.resolution},
        {"skinning", enum_name(kSkinningNames, o.skinning)},
        {"sizes", sizes_json(sizes)},
        {"seeds", seeds_json(o.seeds)},
        {"inside_tolerance_m", o.inside_tolerance},
        {"model_cache", o.model_cache.string()},
        {"fit",
         {{"ours",
           {{"label_centre", to_string(fit_ours.label_centre)},
            {"shape_max_icp_iterations_per_stage", fit_ours.shape.max_icp_iterations_per_stage},
            {"shape_max_solver_iterations", fit_ours.shape.max_solver_iterations},
            {"shape_local_neighbourhoods", fit_ours.shape.local_neighbourhoods},
            {"restriction_iterations", fit_ours.restriction.reconstruction.max_iterations},
            {"restriction_anchor_weight", fit_ours.restriction.reconstruction.anchor_weight},
            {"scale_source", to_string(fit_ours.scale_source)},
            {"prediction_node_weight", fit_ours.prediction.node_weight},
            {"prediction_edge_weight", fit_ours.prediction.edge_weight},
            {"prediction_motion_sigma", fit_ours.prediction.motion_sigma},
            {"scan_smoothing_iterations", fit_ours.scan_smoothing_iterations},
            {"fit_shape", fit_ours.fit_shape}}},
          {"sscape",
           {{"bound", fit_sscape.fit.bound},
            {"max_alternations", fit_sscape.fit.max_alternations},
            {"tolerance", fit_sscape.fit.tolerance}}}}}};
    metrics["methods"] = {kMethod[0], kMethod[1]};
    metrics["failures"] = json::array();
    metrics["files"] = json::array();
  }

  void progress(const std::string& stage, int done, int total) const {
    if (options.progress) options.progress(stage, done, total);
  }

  // The training database (generated on first use in this run).
  const Database& database() {
    if (!db_) {
      DatabaseOptions d;
      d.out = out / "data" / "database";
      d.subjects = sizes.database_subjects;
      d.postures = sizes.database_postures;
      d.seed = options.seeds.database;
      d.resolution = options.resolution;
      d.skinning = options.skinning;
      d.progress = [&](int done, int total) { progress("database", done, total); };
      generate_database(factory, d);
      db_ = read_database(d.out);
    }
    return *db_;
  }

  // Both methods trained on `subjects` of the database (cached in options.model_cache).
  Trained train(const std::vector<int>& subjects, const std::string& tag) {
    json key = {
        {"tag", tag},
        {"resolution", options.resolution},
        {"database",
         {{"subjects", sizes.database_subjects},
          {"postures", sizes.database_postures},
          {"skinning", enum_name(kSkinningNames, options.skinning)},
          {"seed", options.seeds.database}}},
        {"train_subjects", subjects},
        {"canonical_landmarks", sizes.canonical_landmarks},
        {"template_landmarks",
         {{"vertices", hm08_landmarks().vertex},
          {"levels",
           {hm08_landmarks().chest_level, hm08_landmarks().waist_level,
            hm08_landmarks().hip_level}}}},
        {"variance_kept",
         {{"ours", TrainOptions{}.variance_kept}, {"sscape", SscapeTrainOptions{}.variance_kept}}},
        {"bodyshape_version", BODYSHAPE_VERSION}};
    TrainedModelsOptions tm;
    tm.cache = options.model_cache.empty()
                   ? out / "models" / tag
                   : options.model_cache / (tag + "-" + fnv1a_hex(key.dump()));
    tm.key = key;
    tm.train.assets_dir = factory.assets_dir();
    tm.train.subjects = subjects;
    tm.train.landmark.canonical_landmarks = sizes.canonical_landmarks;
    tm.train.progress = [&](const std::string& s, int d, int n) { progress("train " + s, d, n); };
    TrainedModels m = train_models([&]() -> const Database& { return database(); }, tm);
    const bool cached = m.cached;
    if (cached) progress("models (cached)", 1, 1);
    Trained t;
    t.ours = std::move(m.ours);
    t.sscape = std::move(*m.sscape);
    t.info = {{"ours_file", m.ours_file.string()},
              {"sscape_file", m.sscape_file.string()},
              {"train_subjects", subjects}};
    t.info["cached"] = cached;
    t.info["ours"] = {{"components", t.ours.training.value("components", 0)},
                      {"explained_variance", t.ours.training.value("explained_variance", 0.0)},
                      {"train_seconds", t.ours.training.value("seconds", 0.0)},
                      {"num_meshes", t.ours.training.value("num_meshes", 0)}};
    t.info["sscape"] = {{"components", t.sscape.training.value("components", 0)},
                        {"explained_variance", t.sscape.training.value("explained_variance", 0.0)},
                        {"train_seconds", t.sscape.training.value("seconds", 0.0)},
                        {"num_meshes", t.sscape.training.value("num_standard_meshes", 0)}};
    metrics["models"][tag] = t.info;
    return t;
  }

  // One fit of one method; errors are recorded (the experiment goes on without it).
  FitOutcome fit(int method, const Trained& t, FitMode mode, const std::vector<Mesh>& scans,
                 const std::vector<LandmarkPositions>& given, const std::string& name,
                 const std::vector<std::string>& scan_files) {
    FitOutcome r;
    const auto t0 = Clock::now();
    ++result.fits;
    try {
      if (method == kOurs) {
        FitOptions fo = fit_ours;
        fo.mode = mode;
        const Fitter fitter(t.ours, fo);
        r.run = fit_scans(fitter, scans, given);
      } else {
        SscapeScansOptions so = fit_sscape;
        so.mode = mode;
        r.run = fit_sscape_scans(t.sscape, scans, given, so);
      }
      r.ok = r.run.failed < static_cast<int>(r.run.frames.size());
      if (!r.ok) r.error = "every frame failed: " + r.run.summary();
    } catch (const Error& e) {
      r.ok = false;
      r.error = e.what();
    }
    r.seconds = seconds_since(t0);
    if (r.ok) {
      FitOutputInfo info;
      info.mode = mode;
      info.method = kMethod[method];
      info.model = method == kOurs ? t.info["ours_file"].get<std::string>()
                                   : t.info["sscape_file"].get<std::string>();
      info.scans = scan_files;
      write_fit_result(out / "fits" / kMethod[method] / name, r.run, t.ours.rigged.F, info);
    } else {
      ++result.failed_fits;
      metrics["failures"].push_back(
          {{"method", kMethod[method]}, {"fit", name}, {"error", r.error}});
    }
    return r;
  }

  void write_csv(const std::string& name, const std::string& text) {
    write_text_atomic(out / name, text);
    add_file(out / name);
  }
  void plot(const Plot& p, const std::string& name) {
    const PlotFiles f = write_plot(p, out, name);
    for (const fs::path& x : {f.svg, f.data}) add_file(x);
  }
  void add_file(const fs::path& f) {
    result.files.push_back(f);
    metrics["files"].push_back(f.filename().string());
  }

  EvalResult finish() {
    result.seconds = seconds_since(t0_);
    result.status =
        result.failed_fits ? EvalResult::Status::kPartial : EvalResult::Status::kComplete;
    metrics["status"] = result.failed_fits ? "partial" : "complete";
    metrics["fits"] = result.fits;
    metrics["failed_fits"] = result.failed_fits;
    metrics["seconds"] = result.seconds;
    metrics["date"] = utc_now();
    metrics["bodyshape_version"] = BODYSHAPE_VERSION;
    result.metrics = metrics;
    write_text_atomic(out / "metrics.json", metrics.dump(2) + "\n");
    result.files.insert(result.files.begin(), out / "metrics.json");
    return result;
  }

  const BodyFactory& factory;
  const EvalOptions& options;
  EvalSizes sizes;
  FitOptions fit_ours;
  SscapeScansOptions fit_sscape;
  fs::path out;
  json metrics;
  EvalResult result;

 private:
  std::optional<Database> db_;
  Clock::time_point t0_;
};

inline std::vector<int> range(int from, int to) {
  std::vector<int> r;
  for (int i = from; i < to; ++i) r.push_back(i);
  return r;
}

inline std::vector<int> all_subjects(const EvalSizes& s) {
  return range(0, s.database_subjects);
}

inline ScanSetOptions scan_options(const Context& c, const fs::path& dir, std::uint64_t seed,
                                   const std::string& topology) {
  ScanSetOptions so;
  so.out = dir;
  so.seed = seed;
  so.resolution = topology;
  so.skinning = c.options.skinning;
  so.scanner.voxel_size = c.sizes.voxel;
  so.scanner.pixel_size = c.sizes.voxel / 2;  // several rays per voxel, as the default ratio
  so.scanner.max_vertices = c.sizes.scan_vertices;
  return so;
}

inline std::vector<std::string> strings(const std::vector<fs::path>& files) {
  std::vector<std::string> s;
  for (const fs::path& f : files) s.push_back(f.string());
  return s;
}

inline double nan() {
  return std::numeric_limits<double>::quiet_NaN();
}

inline std::string fmt(double v) {
  if (std::isnan(v)) return "";
  std::ostringstream o;
  o << std::setprecision(6) << v;
  return o.str();
}

}  // namespace bodyshape::eval_internal
