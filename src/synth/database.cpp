#include "bodyshape/synth/database.h"

#include <atomic>
#include <chrono>
#include <cmath>
#include <mutex>
#include <nlohmann/json.hpp>
#include <sstream>

#include "bodyshape/core/error.h"
#include "bodyshape/io/atomic_file.h"
#include "bodyshape/io/folder_path.h"
#include "bodyshape/io/mesh_io.h"
#include "bodyshape/synth/subject.h"

namespace bodyshape {

using nlohmann::json;

Database read_database(const std::filesystem::path& dir) {
  const auto path = dir / "database.json";
  json j;
  try {
    j = json::parse(read_text_file(path));
  } catch (const json::parse_error& e) {
    throw IOError(path.string(), std::string("not valid JSON: ") + e.what());
  }
  if (j.value("format", "") != "bodyshape-database") {
    throw IOError(path.string(), "not a bodyshape database (\"format\" missing or wrong)");
  }
  if (j.value("version", 0) != 1) throw IOError(path.string(), "unsupported database version");
  Database db;
  db.dir = dir;
  try {
    db.topology = j.at("topology").at("name").get<std::string>();
    db.num_vertices = j.at("topology").at("num_vertices").get<int>();
    for (const auto& m : j.at("meshes")) {
      DatabaseEntry e;
      e.file = path_inside(dir, m.at("file").get<std::string>(), path);
      e.subject = m.at("subject").get<int>();
      e.posture = m.at("posture").get<int>();
      e.standard = m.at("standard").get<bool>();
      const auto& jj = m.at("joints");
      if (jj.size() != kNumJoints)
        throw IOError(path.string(), "a mesh has " + std::to_string(jj.size()) + " joints, not 18");
      for (int k = 0; k < kNumJoints; ++k) {
        for (int c = 0; c < 3; ++c)
          e.joints(k, c) = jj.at(static_cast<size_t>(k)).at(static_cast<size_t>(c)).get<double>();
      }
      db.meshes.push_back(std::move(e));
    }
    for (const auto& s : j.at("subjects")) {
      ShapeParameters p;
      from_json(s.at("shape"), p);
      db.shapes.push_back(p);
    }
  } catch (const json::exception& e) {
    throw IOError(path.string(), std::string("malformed database: ") + e.what());
  }
  if (db.meshes.empty()) throw IOError(path.string(), "the database lists no meshes");
  return db;
}

std::string DatabaseResult::summary() const {
  std::ostringstream s;
  s << meshes << " meshes of " << subjects << " subjects, " << num_vertices << " vertices / "
    << num_faces << " faces each, in " << seconds << " s -> " << json.string();
  return s.str();
}

std::vector<int> paper_posture_schedule(int subjects) {
  if (subjects <= 0) throw InvalidInput("database: need at least one subject");
  // The MPI database (Hasler et al. 2009): 520 scans of 114 subjects; one subject in 35
  // postures, a few in many, most in a handful. Scaled so 114 subjects give exactly 520.
  std::vector<int> k(static_cast<size_t>(subjects), 3);
  k[0] = subjects >= 57 ? 35 : std::max(4, static_cast<int>(std::lround(35.0 * subjects / 57)));
  const int many =
      std::min(subjects - 1, std::max(0, static_cast<int>(std::lround(9.0 * subjects / 114))));
  for (int i = 1; i <= many; ++i) k[static_cast<size_t>(i)] = 12;
  const int target = static_cast<int>(std::lround(520.0 * subjects / 114));
  int total = 0;
  for (int v : k) total += v;
  for (int i = many + 1; i < subjects && total < target; ++i) {
    k[static_cast<size_t>(i)] = 4;
    ++total;
  }
  return k;
}

namespace {

// splitmix64: independent well-mixed seeds per subject from one database seed.
std::uint64_t mix(std::uint64_t x) {
  x += 0x9e3779b97f4a7c15ULL;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
  return x ^ (x >> 31);
}

json joints_json(const Eigen::Matrix<double, kNumJoints, 3, Eigen::RowMajor>& J) {
  json a = json::array();
  for (int j = 0; j < kNumJoints; ++j) a.push_back({J(j, 0), J(j, 1), J(j, 2)});
  return a;
}

}  // namespace

DatabaseResult generate_database(const BodyFactory& factory, const DatabaseOptions& o) {
  const auto t0 = std::chrono::steady_clock::now();
  if (o.out.empty()) throw InvalidInput("database: no output folder given");
  if (o.subjects <= 0 || o.subjects > 100000)
    throw InvalidInput("database: --subjects must be in 1..100000");
  if (o.postures < 0 || o.postures > 1000)
    throw InvalidInput("database: --postures must be in 0..1000");
  if (!(o.random_posture_fraction >= 0 && o.random_posture_fraction <= 1)) {
    throw InvalidInput("database: random_posture_fraction must be in [0, 1]");
  }
  validate(o.population);
  const std::vector<int> schedule =
      o.postures > 0 ? std::vector<int>(static_cast<size_t>(o.subjects), o.postures)
                     : paper_posture_schedule(o.subjects);
  int total = 0;
  for (int k : schedule) total += k;

  // Subject shapes: one stream for the whole population (sample_population is seeded).
  const std::vector<ShapeParameters> people =
      sample_population(o.subjects, o.seed, factory.model(), o.population);
  const bool full = o.resolution == "full";
  const ProxyFit* proxy = nullptr;
  if (!full) {
    if (o.resolution.rfind("proxy:", 0) != 0) {
      throw InvalidInput("database: --resolution must be full or proxy:NAME, not \"" +
                         o.resolution + "\"");
    }
    proxy = &factory.proxy(factory.proxy_path(o.resolution.substr(6)));
  }

  std::vector<std::vector<json>> entries(static_cast<size_t>(o.subjects));
  std::vector<json> subjects_json(static_cast<size_t>(o.subjects));
  std::atomic<int> done{0};
  std::mutex progress_mutex;
  Faces faces;
  Eigen::Index num_vertices = 0;
  std::mutex topo_mutex;
  std::exception_ptr error;

#pragma omp parallel for schedule(dynamic, 1)
  for (int s = 0; s < o.subjects; ++s) {
    try {
      std::mt19937_64 rng(mix(o.seed ^ mix(static_cast<std::uint64_t>(s) + 1)));
      const Subject subject = make_subject(factory, people[static_cast<size_t>(s)]);
      json sj;
      to_json(sj["shape"], subject.parameters);
      sj["id"] = s;
      sj["rest_joints"] = joints_json(subject.skeleton.joints);
      subjects_json[static_cast<size_t>(s)] = sj;
      const int k = schedule[static_cast<size_t>(s)];
      std::uniform_real_distribution<double> u(0, 1);
      int library_cursor = static_cast<int>(rng() % factory.poses().size());
      for (int p = 0; p < k; ++p) {
        SubjectPose pose;
        if (p == 0) {
          pose = standard_pose(factory);
        } else if (u(rng) < o.random_posture_fraction) {
          pose = random_pose(factory, subject, rng);
        } else {
          pose = library_pose(factory, subject, library_cursor);
          library_cursor = (library_cursor + 1) % static_cast<int>(factory.poses().size());
        }
        const PosedSubject posed = pose_subject(factory, subject, pose.pose, o.skinning);
        Mesh m = full ? body_of(factory, posed.V) : posed_proxy(factory, *proxy, subject, posed);
        char name[64];
        std::snprintf(name, sizeof name, "meshes/s%04d_p%02d.ply", s, p);
        write_ply(o.out / name, m);
        {
          std::lock_guard<std::mutex> lock(topo_mutex);
          if (faces.rows() == 0) {
            faces = m.F;
            num_vertices = m.V.rows();
          }
        }
        json e = {{"file", name},
                  {"subject", s},
                  {"posture", p},
                  {"standard", p == 0},
                  {"posture_source", pose.source},
                  {"joints", joints_json(posed.joints)},
                  {"num_vertices", m.V.rows()}};
        entries[static_cast<size_t>(s)].push_back(e);
        const int d = ++done;
        if (o.progress) {
          std::lock_guard<std::mutex> lock(progress_mutex);
          o.progress(d, total);
        }
      }
    } catch (...) {
#pragma omp critical
      if (!error) error = std::current_exception();
    }
  }
  if (error) std::rethrow_exception(error);

  json j;
  j["format"] = "bodyshape-database";
  j["version"] = 1;
  j["units"] = "m";
  j["up"] = "+y";
  j["front"] = "+z";
  j["generator"] = {{"seed", o.seed},
                    {"resolution", o.resolution},
                    {"skinning", enum_name(kSkinningNames, o.skinning)},
                    {"random_posture_fraction", o.random_posture_fraction},
                    {"assets", "MakeHuman CC0 (see data/makehuman/MANIFEST.tsv)"}};
  j["topology"] = {{"name", full ? "makehuman-hm08-body" : o.resolution},
                   {"num_vertices", num_vertices},
                   {"num_faces", faces.rows()}};
  j["joint_names"] = json::array();
  for (auto n : kJointNames) j["joint_names"].push_back(std::string(n));
  j["subjects"] = subjects_json;
  j["meshes"] = json::array();
  for (auto& list : entries) {
    for (auto& e : list) j["meshes"].push_back(std::move(e));
  }
  DatabaseResult r;
  r.json = o.out / "database.json";
  write_text_atomic(r.json, j.dump(1) + "\n");
  r.subjects = o.subjects;
  r.meshes = total;
  r.num_vertices = static_cast<int>(num_vertices);
  r.num_faces = static_cast<int>(faces.rows());
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return r;
}

}  // namespace bodyshape
