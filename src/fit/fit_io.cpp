#include "bodyshape/fit/fit_io.h"

#include <cstdio>
#include <fstream>

#include "bodyshape/core/error.h"
#include "bodyshape/io/atomic_file.h"
#include "bodyshape/io/mesh_io.h"
#include "bodyshape/skeleton/bvh.h"

namespace bodyshape {

namespace fs = std::filesystem;
using nlohmann::json;

json landmarks_json(const LandmarkPositions& p) {
  json j = json::object();
  for (int k = 0; k < kNumLandmarks; ++k)
    j[std::string(kLandmarkNames[size_t(k)])] = {p(k, 0), p(k, 1), p(k, 2)};
  return j;
}

LandmarkPositions landmarks_from_json(const json& j) {
  LandmarkPositions p;
  for (int k = 0; k < kNumLandmarks; ++k) {
    const json& v = j.at(std::string(kLandmarkNames[size_t(k)]));
    for (int c = 0; c < 3; ++c) p(k, c) = v.at(size_t(c)).get<double>();
  }
  return p;
}

json posture_json(const Posture& p) {
  json bones = json::object();
  for (int b = 1; b < kNumBones; ++b) {
    const Eigen::Vector3d& r = p.rotation[size_t(b)];
    bones[std::string(kBoneNames[size_t(b)])] = {r.x(), r.y(), r.z()};
  }
  const PostureVector v = to_vector(p);
  return {{"root_rotation", {p.root_rotation.x(), p.root_rotation.y(), p.root_rotation.z()}},
          {"scale", p.scale},
          {"translation", {p.translation.x(), p.translation.y(), p.translation.z()}},
          {"bone_rotations", bones},
          {"vector", std::vector<double>(v.data(), v.data() + v.size())}};
}

Posture posture_from_json(const json& j) {
  const auto v = j.at("vector").get<std::vector<double>>();
  if (v.size() != size_t(kNumPostureParams)) throw std::runtime_error("posture vector size");
  return from_vector(Eigen::Map<const PostureVector>(v.data()));
}

json seconds_json(const StageSeconds& s) {
  return {{"landmarks", s.landmarks},
          {"posture", s.posture},
          {"shape", s.shape},
          {"restriction", s.restriction},
          {"total", s.total()}};
}

namespace {

// Steps 2 and 3 of a frame in numbers (SolverRun); each solver writes the fields it has.
enum class Solver { kLandmarks, kScan, kShape };

json solver_json(const SolverRun& s, Solver k) {
  json j = {{"status", to_string(s.status)},
            {"iterations", s.iterations},
            {"initial_energy", s.initial_energy},
            {"final_energy", s.final_energy},
            {"seconds", s.seconds}};
  if (k != Solver::kLandmarks) {
    j["icp_iterations"] = s.icp_iterations;
    j["mean_distance"] = s.mean_distance;
  }
  if (k == Solver::kScan) j["pairs"] = s.pairs;
  if (k == Solver::kShape) {
    j["stop_reason"] = s.stop_reason;
    j["stages"] = s.stages;
    j["smooth_weight"] = s.smooth_weight;
    j["p95_distance"] = s.p95_distance;
  }
  return j;
}

SolverRun solver_from_json(const json& j) {
  SolverRun s;
  s.status = parse_solver_status(j.at("status").get<std::string>());
  s.iterations = j.at("iterations").get<int>();
  s.initial_energy = j.at("initial_energy").get<double>();
  s.final_energy = j.at("final_energy").get<double>();
  s.seconds = j.at("seconds").get<double>();
  s.icp_iterations = j.value("icp_iterations", 0);
  s.mean_distance = j.value("mean_distance", 0.0);
  s.pairs = j.value("pairs", 0);
  s.stop_reason = j.value("stop_reason", "");
  s.stages = j.value("stages", 0);
  s.smooth_weight = j.value("smooth_weight", 0.0);
  s.p95_distance = j.value("p95_distance", 0.0);
  return s;
}

json posture_fit_json(const FrameFit& f) {
  json j = {{"summary", f.posture_summary}};
  if (f.landmark_fit) j["landmarks"] = solver_json(*f.landmark_fit, Solver::kLandmarks);
  if (f.scan_fit) j["scan"] = solver_json(*f.scan_fit, Solver::kScan);
  return j;
}

json shape_fit_json(const FrameFit& f) {
  json j = {{"summary", f.shape_summary}};
  if (f.shape_fit) j.update(solver_json(*f.shape_fit, Solver::kShape));
  return j;
}

// posture_fit_json and shape_fit_json read back into f.
void read_fit_records(const json& posture, const json& shape, FrameFit& f) {
  f.posture_summary = posture.at("summary").get<std::string>();
  if (posture.contains("landmarks")) f.landmark_fit = solver_from_json(posture["landmarks"]);
  if (posture.contains("scan")) f.scan_fit = solver_from_json(posture["scan"]);
  f.shape_summary = shape.at("summary").get<std::string>();
  if (shape.contains("status")) f.shape_fit = solver_from_json(shape);
}

// The fields of save_frame_state's JSON into f (the mesh is read by the caller).
void read_frame_state(const json& j, FrameFit& f) {
  f.ok = j.at("ok").get<bool>();
  f.failure = j.at("failure").get<std::string>();
  f.landmarks_given = j.at("landmarks_given").get<bool>();
  f.landmark_snap = j.at("landmark_snap").get<double>();
  f.landmarks = landmarks_from_json(j.at("landmarks"));
  f.fitted_landmarks = landmarks_from_json(j.at("fitted_landmarks"));
  f.posture = posture_from_json(j.at("posture"));
  f.mean_distance = j.at("mean_distance").get<double>();
  f.p95_distance = j.at("p95_distance").get<double>();
  const json& s = j.at("seconds");
  f.seconds.landmarks = s.at("landmarks").get<double>();
  f.seconds.posture = s.at("posture").get<double>();
  f.seconds.shape = s.at("shape").get<double>();
  read_fit_records(j.at("posture_fit"), j.at("shape_fit"), f);
}

}  // namespace

std::string frame_name(int i, const char* ext) {
  char name[32];
  std::snprintf(name, sizeof name, "%03d%s", i, ext);
  return name;
}

// The state of a frame after steps 1–3, for --resume: JSON + the fitted T_i as PLY.
void save_frame_state(const fs::path& dir, const FrameFit& f, const std::string& scan_file,
                      const Mesh& scan, const Faces& F) {
  json j = {{"scan", scan_file},
            {"scan_vertices", scan.num_vertices()},
            {"ok", f.ok},
            {"failure", f.failure},
            {"landmarks_given", f.landmarks_given},
            {"landmark_snap", f.landmark_snap},
            {"landmarks", landmarks_json(f.landmarks)},
            {"fitted_landmarks", landmarks_json(f.fitted_landmarks)},
            {"posture", posture_json(f.posture)},
            {"mean_distance", f.mean_distance},
            {"p95_distance", f.p95_distance},
            {"seconds", seconds_json(f.seconds)},
            {"posture_fit", posture_fit_json(f)},
            {"shape_fit", shape_fit_json(f)}};
  if (f.ok) write_ply(dir / frame_name(f.index, ".ply"), Mesh{f.fitted, F, {}, {}});
  write_text_atomic(dir / frame_name(f.index, ".json"), j.dump(1) + "\n");
}

// A saved frame if it exists and belongs to the same scan; nullopt if absent.
std::optional<FrameFit> load_frame_state(const fs::path& dir, int index,
                                         const std::string& scan_file, const Mesh& scan,
                                         const Faces& F) {
  const fs::path jp = dir / frame_name(index, ".json");
  if (!fs::exists(jp)) return std::nullopt;
  const auto unreadable = [&jp](const std::exception& e) {
    return IOError(jp, std::string("unreadable resume state (") + e.what() +
                           "); remove the state folder or run without --resume");
  };
  json j;
  try {
    std::ifstream in(jp);
    j = json::parse(in);
  } catch (const std::exception& e) {
    throw unreadable(e);
  }
  if (j.value("scan", "") != scan_file || j.value("scan_vertices", -1) != scan.num_vertices())
    throw IOError(jp, "resume state was written for another scan (" + j.value("scan", "?") +
                          "); remove it or run without --resume");
  FrameFit f;
  f.index = index;
  try {
    read_frame_state(j, f);
  } catch (const std::exception& e) {
    throw unreadable(e);
  }
  if (f.ok) {
    const Mesh m = read_mesh(dir / frame_name(index, ".ply"));
    if (m.V.rows() != F.maxCoeff() + 1 || m.F != F)
      throw IOError(dir / frame_name(index, ".ply"), "resume state is not in the model topology");
    f.fitted = m.V;
  }
  return f;
}

void write_fit_result(const fs::path& out, const FitRun& run, const Faces& F,
                      const FitOutputInfo& info) {
  const std::vector<FrameFit>& frames = run.frames;
  const ShapeEstimate& est = run.shape;
  // Outputs: meshes and motion first, result.json last (its presence marks a finished run).
  fs::create_directories(out / "frames");
  write_ply(out / "body_standard.ply", Mesh{est.body_standard, F, {}, {}});
  std::vector<Posture> motion;
  Posture last = identity_posture();
  for (const FrameFit& f : frames) {
    if (f.ok) {
      write_ply(out / "frames" / frame_name(f.index, ".ply"), Mesh{f.body, F, {}, {}});
      last = f.posture;
    }
    motion.push_back(last);
  }
  write_posture_bvh(out / "motion.bvh", est.skeleton, motion);

  json jf = json::array();
  const int failed = run.failed;
  for (const FrameFit& f : frames) {
    json e = {{"index", f.index},
              {"scan", info.scans[size_t(f.index)]},
              {"status", f.ok ? "ok" : "failed"},
              {"landmarks_given", f.landmarks_given},
              {"landmarks", landmarks_json(f.landmarks)},
              {"posture", posture_json(f.posture)},
              {"seconds", seconds_json(f.seconds)},
              {"posture_fit", posture_fit_json(f)},
              {"shape_fit", shape_fit_json(f)},
              {"restriction", f.restriction_summary}};
    if (f.ok) {
      e["fitted_landmarks"] = landmarks_json(f.fitted_landmarks);
      e["mesh"] = "frames/" + frame_name(f.index, ".ply");
      e["mean_distance"] = f.mean_distance;
      e["p95_distance"] = f.p95_distance;
      e["space_mean_distance"] = f.space_mean_distance;
      e["space_p95_distance"] = f.space_p95_distance;
    } else {
      e["failure"] = f.failure;
    }
    if (f.landmarks_given) e["landmark_snap"] = f.landmark_snap;
    jf.push_back(e);
  }
  const Measurements& m = est.measurements;
  json joints = json::object();
  for (int k = 0; k < kNumJoints; ++k)
    joints[std::string(kJointNames[size_t(k)])] = {
        est.skeleton.joints(k, 0), est.skeleton.joints(k, 1), est.skeleton.joints(k, 2)};
  json result = {{"format", "bodyshape-fit"},
                 {"method", info.method},
                 {"version", 1},
                 {"units", "m"},
                 {"mode", to_string(info.mode)},
                 {"model", info.model.string()},
                 {"shape",
                  {{"coefficients", std::vector<double>(est.z.data(), est.z.data() + est.z.size())},
                   {"mean_before_bound",
                    std::vector<double>(est.mean.data(), est.mean.data() + est.mean.size())},
                   {"bounded", est.bounded},
                   {"scale", est.scale},
                   {"frames_used", est.frames},
                   {"seconds", est.seconds}}},
                 {"measurements",
                  {{"height", m.height}, {"chest", m.chest}, {"waist", m.waist}, {"hip", m.hip}}},
                 {"skeleton", joints},
                 {"body_standard", "body_standard.ply"},
                 {"motion", "motion.bvh"},
                 {"frames_failed", failed},
                 {"frames", jf}};
  if (info.clothing) result["clothing"] = to_string(*info.clothing);
  if (est.z_standard.size() > 0)
    result["shape"]["standard_coefficients"] =
        std::vector<double>(est.z_standard.data(), est.z_standard.data() + est.z_standard.size());
  if (!info.quality.is_null()) result["quality"] = info.quality;
  write_text_atomic(out / "result.json", result.dump(2) + "\n");
}

}  // namespace bodyshape
