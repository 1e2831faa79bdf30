#include "bodyshape/synth/scan_set.h"

#include <chrono>
#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <numbers>
#include <sstream>

#include "bodyshape/core/enum_names.h"
#include "bodyshape/core/error.h"
#include "bodyshape/io/atomic_file.h"
#include "bodyshape/io/mesh_io.h"
#include "bodyshape/skeleton/posture_sampling.h"
#include "bodyshape/synth/noise.h"
#include "bodyshape/synth/population.h"
#include "bodyshape/synth/subject.h"

namespace bodyshape {

using nlohmann::json;

std::string ScanSetResult::summary() const {
  std::ostringstream s;
  s << frames << " frames in " << seconds << " s; true height " << truth.height << " m, chest "
    << truth.chest << " m, waist " << truth.waist << " m, hip " << truth.hip << " m";
  return s.str();
}

constexpr EnumNames<Motion, 4> kMotionNames{{{Motion::kSquat, "squat"},
                                             {Motion::kWalk, "walk"},
                                             {Motion::kKick, "kick"},
                                             {Motion::kDance, "dance"}}};

Motion parse_motion(const std::string& name) {
  return parse_enum(kMotionNames, name, "motion");
}

const char* to_string(Motion m) {
  return enum_name(kMotionNames, m);
}

namespace {

constexpr double kPi = std::numbers::pi;

// Joint angles (degrees: flexion, twist, abduction, in the conventions of posture_sampling.h)
// per bone, and the root's rotation (radians, axis-angle).
struct Key {
  std::array<Eigen::Vector3d, kNumBones> angles;
  Eigen::Vector3d root = Eigen::Vector3d::Zero();
  Key() { angles.fill(Eigen::Vector3d::Zero()); }
};

Key motion_key(Motion m, double t) {
  Key k;
  auto both = [&](int l, int r, Eigen::Vector3d a) {
    k.angles[size_t(l)] = a;
    k.angles[size_t(r)] = a;
  };
  switch (m) {
    case Motion::kSquat: {
      // depth 0 (standing) … 1 (deepest at mid-sequence): sin²(π t) is symmetric about t = 1/2.
      const double d = std::pow(std::sin(kPi * t), 2);
      both(bone::kThighL, bone::kThighR, d * Eigen::Vector3d(-95, 0, -8));
      both(bone::kShinL, bone::kShinR, d * Eigen::Vector3d(115, 0, 0));
      both(bone::kFootL, bone::kFootR, d * Eigen::Vector3d(-20, 0, 0));
      k.angles[bone::kUpperBack] = d * Eigen::Vector3d(15, 0, 0);
      both(bone::kUpperarmL, bone::kUpperarmR, d * Eigen::Vector3d(-60, 0, 0));
      k.root = Eigen::Vector3d(d * 0.45, 0, 0);  // lean forward to keep balance
      break;
    }
    case Motion::kWalk: {
      const double s = std::sin(2 * kPi * t), c = std::cos(2 * kPi * t);
      // Hip flexion 25° forward, extension 18° backward (the thigh's limit is 20°).
      auto hip = [](double x) { return x > 0 ? -25 * x : -18 * x; };
      k.angles[bone::kThighL] = Eigen::Vector3d(hip(s), 0, 0);
      k.angles[bone::kThighR] = Eigen::Vector3d(hip(-s), 0, 0);
      k.angles[bone::kShinL] = Eigen::Vector3d(5 + 30 * std::max(0.0, c), 0, 0);
      k.angles[bone::kShinR] = Eigen::Vector3d(5 + 30 * std::max(0.0, -c), 0, 0);
      k.angles[bone::kUpperarmL] = Eigen::Vector3d(20 * s, 0, 0);
      k.angles[bone::kUpperarmR] = Eigen::Vector3d(-20 * s, 0, 0);
      both(bone::kForearmL, bone::kForearmR, Eigen::Vector3d(-15, 0, 0));
      k.angles[bone::kUpperBack] = Eigen::Vector3d(3, 6 * s, 0);
      break;
    }
    case Motion::kKick: {
      // Right leg: chamber, snap, return over the sequence; arms out for balance.
      const double lift = std::pow(std::sin(kPi * t), 2);
      const double snap = std::pow(std::sin(kPi * std::clamp(2 * t - 0.5, 0.0, 1.0)), 2);
      k.angles[bone::kThighR] = Eigen::Vector3d(-80 * lift, 0, 0);
      k.angles[bone::kShinR] = Eigen::Vector3d(100 * lift * (1 - snap) + 5, 0, 0);
      k.angles[bone::kShinL] = Eigen::Vector3d(10 * lift, 0, 0);
      both(bone::kUpperarmL, bone::kUpperarmR, lift * Eigen::Vector3d(-20, 0, -35));
      both(bone::kForearmL, bone::kForearmR, lift * Eigen::Vector3d(-60, 0, 0));
      k.angles[bone::kUpperBack] = Eigen::Vector3d(-8 * lift, 0, 0);
      break;
    }
    case Motion::kDance: {
      const double s = std::sin(2 * kPi * t), s2 = std::sin(4 * kPi * t);
      const double up = 0.5 - 0.5 * std::cos(2 * kPi * t);
      k.angles[bone::kUpperarmL] = Eigen::Vector3d(-20 * up, 10 * s, -70 * up);
      k.angles[bone::kUpperarmR] = Eigen::Vector3d(-20 * up, -10 * s, -70 * up);
      both(bone::kForearmL, bone::kForearmR, Eigen::Vector3d(-40 * up, 0, 0));
      k.angles[bone::kUpperBack] = Eigen::Vector3d(5, 15 * s, 6 * s2);
      k.angles[bone::kHead] = Eigen::Vector3d(0, 20 * s, 0);
      both(bone::kThighL, bone::kThighR, Eigen::Vector3d(-15 * up, 0, 0));
      both(bone::kShinL, bone::kShinR, Eigen::Vector3d(25 * up, 0, 0));
      k.root = Eigen::Vector3d(0, 0.3 * s, 0);
      break;
    }
  }
  return k;
}

// Writes one frame's truth and scan.
struct FrameWriter {
  const BodyFactory& factory;
  const ScanSetOptions& o;
  const Subject& subject;
  const ProxyFit* proxy;
  std::vector<const ProxyFit*> garments;
  /// Landmark vertices of the truth's topology: hm08's, or the proxy's (its versioned landmark
  /// vertices, DESIGN §4), so that the truth is what a model of that topology is given and
  /// tracks (a proxy vertex lies ~2 cm from the hm08 landmark it stands for on a 1605-vertex
  /// proxy; measuring against hm08's would put that offset into every landmark error).
  std::array<int, kNumLandmarks> landmark_vertex{};
  NoiseOptions noise;
  std::vector<LandmarkPositions> landmarks;
  json frames = json::array();

  void write(int i, const MakeHumanPose& pose, const std::string& source,
             const Posture* posture17) {
    const PosedSubject posed = pose_subject(factory, subject, pose, o.skinning);
    const Mesh body = body_of(factory, posed.V);
    std::vector<Mesh> scene = {body};
    for (const ProxyFit* g : garments) scene.push_back(posed_proxy(factory, *g, subject, posed));
    const ScanResult sr = scan(scene, o.scanner);
    char name[32];
    std::snprintf(name, sizeof name, "%03d.ply", i);
    Mesh scan_mesh = sr.scan;
    json fj = {{"frame", i},
               {"scan", std::string("scans/") + name},
               {"posture_source", source},
               {"scan_vertices", scan_mesh.V.rows()}};
    if (noise.any()) {
      write_ply(o.out / "truth/clean" / name, scan_mesh);
      NoiseOptions n = noise;
      n.seed = noise.seed + static_cast<std::uint64_t>(i);
      const NoiseResult nr = add_noise(scan_mesh, n);
      scan_mesh = nr.mesh;
      fj["clean_scan"] = std::string("truth/clean/") + name;
      fj["noise"] = nr.summary();
    }
    write_ply(o.out / "scans" / name, scan_mesh);
    // Ground truth: the posed body in the template topology.
    const Mesh truth = proxy ? posed_proxy(factory, *proxy, subject, posed) : body;
    write_ply(o.out / "truth/bodies" / name, truth);
    // Landmarks projected onto the scan: the scan vertex nearest to the true landmark vertex.
    LandmarkPositions on_body;
    for (int k = 0; k < kNumLandmarks; ++k)
      on_body.row(k) = truth.V.row(landmark_vertex[static_cast<size_t>(k)]);
    LandmarkPositions on_scan;
    for (int k = 0; k < kNumLandmarks; ++k) {
      Eigen::Index best = 0;
      (scan_mesh.V.rowwise() - on_body.row(k)).rowwise().squaredNorm().minCoeff(&best);
      on_scan.row(k) = scan_mesh.V.row(best);
    }
    landmarks.push_back(on_scan);
    json joints = json::array();
    for (int j = 0; j < kNumJoints; ++j)
      joints.push_back({posed.joints(j, 0), posed.joints(j, 1), posed.joints(j, 2)});
    fj["joints"] = joints;
    fj["truth_body"] = std::string("truth/bodies/") + name;
    if (posture17) {
      const PostureVector v = to_vector(*posture17);
      fj["posture"] = std::vector<double>(v.data(), v.data() + v.size());
    }
    fj["scanner"] = sr.summary();
    frames.push_back(fj);
  }
};

ScanSetResult generate(const BodyFactory& factory, const ScanSetOptions& o, int count,
                       const std::function<void(FrameWriter&, const Subject&, int)>& frame) {
  const auto t0 = std::chrono::steady_clock::now();
  if (o.out.empty()) throw InvalidInput("synth: no output folder given");
  if (count < 1 || count > 10000)
    throw InvalidInput("synth: the number of frames must be in 1..10000");
  const ShapeParameters shape =
      o.shape ? *o.shape : sample_population(1, o.seed, factory.model()).front();
  const Subject subject = make_subject(factory, shape);
  FrameWriter w{factory, o, subject, nullptr, {}, hm08_landmarks().vertex, {}, {}, json::array()};
  if (o.resolution != "full") {
    if (o.resolution.rfind("proxy:", 0) != 0) {
      throw InvalidInput("--resolution must be full or proxy:NAME, not \"" + o.resolution + "\"");
    }
    w.proxy = &factory.proxy(factory.proxy_path(o.resolution.substr(6)));
    w.landmark_vertex = subject_template(factory, subject, o.resolution).landmark_vertex;
  }
  for (const auto& c : o.clothes) w.garments.push_back(&factory.proxy(factory.clothes_path(c)));
  if (!o.noise.empty()) {
    w.noise = parse_noise_spec(o.noise);
    w.noise.seed = o.seed * 1000003ULL;
  }
  const int written = o.max_frames > 0 ? std::min(count, o.max_frames) : count;
  for (int i = 0; i < written; ++i) {
    frame(w, subject, i);
    if (o.progress) o.progress(i + 1, written);
  }
  // The standard-posture truth and its measurements (DESIGN §10).
  const Mesh standard = body_of(factory, subject.rest);
  write_ply(o.out / "truth/body_standard.ply", standard);
  const MeasurementTemplate mt = make_measurement_template(
      standard.F, factory.collapsed_weights().topRows(kMakeHumanBodyVertexCount), hm08_landmarks());
  ScanSetResult r;
  r.truth = measure_standard_posture(standard.V, mt);
  r.frames = written;
  write_landmarks(o.out / "truth/landmarks.json", w.landmarks);
  json m = {{"units", "m"},
            {"height", r.truth.height},
            {"chest", r.truth.chest},
            {"waist", r.truth.waist},
            {"hip", r.truth.hip},
            {"definition", "DESIGN §10: standard posture, torso sections, convex hull perimeters"}};
  write_text_atomic(o.out / "truth/measurements.json", m.dump(2) + "\n");
  json s;
  s["format"] = "bodyshape-scan-set";
  s["version"] = 1;
  s["units"] = "m";
  to_json(s["shape"], shape);
  s["seed"] = o.seed;
  s["clothes"] = o.clothes;
  s["noise"] = o.noise;
  s["resolution"] = o.resolution;
  s["skinning"] = enum_name(kSkinningNames, o.skinning);
  s["voxel_size"] = o.scanner.voxel_size;
  s["max_scan_vertices"] = o.scanner.max_vertices;
  s["frames"] = w.frames;
  write_text_atomic(o.out / "truth/subject.json", s.dump(1) + "\n");
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return r;
}

}  // namespace

Posture motion_posture(Motion motion, int i, int frames, const Skeleton& skeleton) {
  if (frames < 1 || i < 0 || i >= frames) throw InvalidInput("motion_posture: frame out of range");
  // squat: t = i/(n−1) so the first and last frames stand and (for 31 frames) frame 16 (i = 15)
  // is the deepest; cyclic motions: one period over the sequence.
  const double t = motion == Motion::kSquat || motion == Motion::kKick
                       ? (frames == 1 ? 0.0 : double(i) / (frames - 1))
                       : double(i) / frames;
  const Key k = motion_key(motion, t);
  const auto F = joint_frames(skeleton);
  Posture p = identity_posture();
  p.root_rotation = k.root;
  for (int b = 1; b < kNumBones; ++b) {
    p.rotation[size_t(b)] = matrix_to_axis_angle(joint_rotation(F[size_t(b)], k.angles[size_t(b)]));
  }
  return p;
}

ScanSetResult generate_scan_set(const BodyFactory& factory, int postures, const ScanSetOptions& o) {
  std::mt19937_64 rng(o.seed + 17);
  return generate(factory, o, postures, [&](FrameWriter& w, const Subject& s, int i) {
    if (i == 0) {
      w.write(i, standard_pose(factory).pose, "standard", nullptr);
    } else if (i % 2 == 1) {
      const int n = static_cast<int>(factory.poses().size());
      const SubjectPose p = library_pose(
          factory, s,
          static_cast<int>((o.seed + static_cast<std::uint64_t>(i / 2)) % std::uint64_t(n)));
      w.write(i, p.pose, p.source, nullptr);
    } else {
      const SubjectPose p = random_pose(factory, s, rng);
      w.write(i, p.pose, p.source, nullptr);
    }
  });
}

ScanSetResult generate_sequence(const BodyFactory& factory, Motion motion, int frames,
                                const ScanSetOptions& o) {
  return generate(factory, o, frames, [&](FrameWriter& w, const Subject& s, int i) {
    Posture p = motion_posture(motion, i, frames, s.skeleton);
    // Keep the feet on the floor: lift or lower the root so the lowest body point stays where
    // it is in the standard posture (the 17-bone skinning is cheap enough for this).
    const Vertices rest = s.rest.topRows(kMakeHumanBodyVertexCount);
    const SkinWeights W = factory.collapsed_weights().topRows(kMakeHumanBodyVertexCount);
    const double floor = rest.col(1).minCoeff();
    const Vertices posed = skin_vertices(rest, W, bone_transforms(s.skeleton, p));
    p.translation.y() += floor - posed.col(1).minCoeff();
    if (motion == Motion::kWalk) p.translation.z() += 0.6 * double(i) / frames;  // walking forward
    w.write(i, makehuman_pose_from_posture(factory.rig(), s.skeleton, p),
            std::string("motion:") + to_string(motion), &p);
  });
}

ScanSetFiles read_scan_set(const std::filesystem::path& dir) {
  namespace fs = std::filesystem;
  const fs::path sj = dir / "truth" / "subject.json";
  json s;
  try {
    std::ifstream in(sj);
    if (!in) throw IOError(sj, "cannot open (not a folder written by bodyshape synth?)");
    s = json::parse(in);
  } catch (const json::exception& e) {
    throw IOError(sj, std::string("not valid JSON: ") + e.what());
  }
  ScanSetFiles r;
  r.dir = fs::absolute(dir);
  try {
    if (s.at("format").get<std::string>() != "bodyshape-scan-set")
      throw IOError(sj, "not a bodyshape scan set");
    r.resolution = s.at("resolution").get<std::string>();
    for (const json& f : s.at("frames")) {
      r.scans.push_back(r.dir / f.at("scan").get<std::string>());
      r.truth_bodies.push_back(r.dir / f.at("truth_body").get<std::string>());
      if (f.contains("clean_scan"))
        r.clean_scans.push_back(r.dir / f.at("clean_scan").get<std::string>());
    }
    const fs::path mj = r.dir / "truth" / "measurements.json";
    std::ifstream min(mj);
    if (!min) throw IOError(mj, "cannot open");
    const json m = json::parse(min);
    r.truth.height = m.at("height").get<double>();
    r.truth.chest = m.at("chest").get<double>();
    r.truth.waist = m.at("waist").get<double>();
    r.truth.hip = m.at("hip").get<double>();
  } catch (const json::exception& e) {
    throw IOError(sj, std::string("bad field: ") + e.what());
  }
  r.landmarks = read_landmarks(r.dir / "truth" / "landmarks.json");
  if (r.landmarks.size() != r.scans.size())
    throw IOError(r.dir / "truth" / "landmarks.json",
                  std::to_string(r.landmarks.size()) + " landmark sets for " +
                      std::to_string(r.scans.size()) + " scans");
  r.body_standard = r.dir / "truth" / "body_standard.ply";
  return r;
}

}  // namespace bodyshape
