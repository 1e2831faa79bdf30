// The training-database generator (DESIGN §8): registered meshes of many subjects in many
// postures, all in one topology, with their shape parameters and joints — what the paper trains
// on (the MPI database: 520 meshes of over 100 subjects, up to 35 postures per subject, §6).
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "bodyshape/skeleton/skinning.h"
#include "bodyshape/synth/population.h"

namespace bodyshape {

class BodyFactory;

struct DatabaseOptions {
  std::filesystem::path out;  ///< output folder (created); database.json and meshes/ inside
  /// Number of subjects. The paper's database has 114.
  int subjects = 114;
  /// Postures per subject including the standard one. 0 = the paper-like schedule: subject 0 in
  /// 35 postures, subjects 1–9 in 12, the others in 3 or 4, 520 meshes in all for 114 subjects
  /// (scaled proportionally for other subject counts).
  int postures = 0;
  std::uint64_t seed = 1;
  /// "full" (the hm08 body, 13380 vertices) or "proxy:NAME" (a MakeHuman proxy topology, the
  /// same for every subject, e.g. proxy:female1605 with 1605 vertices... as the proxy has).
  std::string resolution = "full";
  /// Share of the non-standard postures drawn at random within joint limits; the others cycle
  /// through the CC0 pose library (poses/*.bvh, the T pose excluded).
  double random_posture_fraction = 0.5;
  /// How the bodies are posed from the MakeHuman bones (`--skinning`): linear blend skinning,
  /// MakeHuman's own, or dual quaternion skinning, a posing model none of the methods assumes.
  Skinning skinning = Skinning::kLinearBlend;
  PopulationOptions population;
  /// Called after each mesh (done, total); may be called from worker threads, serialised.
  std::function<void(int done, int total)> progress;
};

struct DatabaseResult {
  int subjects = 0;
  int meshes = 0;
  int num_vertices = 0;  ///< of the topology
  int num_faces = 0;
  double seconds = 0;
  std::filesystem::path json;  ///< database.json
  std::string summary() const;
};

/// One mesh of a database as database.json lists it.
struct DatabaseEntry {
  std::filesystem::path file;  ///< absolute or relative to the working folder
  int subject = 0;
  int posture = 0;
  bool standard = false;                                 ///< the standard posture (the rest pose)
  Eigen::Matrix<double, 18, 3, Eigen::RowMajor> joints;  ///< the 18 joints of DESIGN §3
};

/// A database's index (meshes are read on demand with read_mesh(entry.file)).
struct Database {
  std::filesystem::path dir;
  std::string topology;
  int num_vertices = 0;
  std::vector<DatabaseEntry> meshes;
  std::vector<ShapeParameters> shapes;  ///< per subject
};

/// Reads DIR/database.json; IOError naming the file and the problem.
Database read_database(const std::filesystem::path& dir);

/// Postures per subject of the default schedule (see DatabaseOptions::postures).
std::vector<int> paper_posture_schedule(int subjects);

/// Generates the database; deterministic for a seed (each subject has its own random stream,
/// so the result does not depend on thread scheduling). Files are written atomically.
DatabaseResult generate_database(const BodyFactory& factory, const DatabaseOptions& options);

}  // namespace bodyshape
