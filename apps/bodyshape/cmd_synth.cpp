// `bodyshape synth ...`: generated data with ground truth — training databases, dressed scans
// and motion sequences.
#include <iostream>
#include <numeric>

#include "bodyshape/core/error.h"
#include "bodyshape/io/assets.h"
#include "bodyshape/io/output_folder.h"
#include "bodyshape/synth/database.h"
#include "bodyshape/synth/makehuman.h"
#include "bodyshape/synth/scan_set.h"
#include "bodyshape/synth/subject.h"
#include "commands.h"
#include "progress.h"

namespace bodyshape::cli {
namespace {

// The bytes `synth database` will write, from the sizes of its parts: a binary PLY per mesh (a
// double triple per vertex, a uchar count and three ints per face, the header) and the mesh's
// entry in database.json (its joints, about 1 kB), plus the subjects' entries.
std::uintmax_t database_bytes(const BodyFactory& factory, const DatabaseOptions& o,
                              std::uintmax_t* meshes, std::uintmax_t* vertices) {
  const std::vector<int> schedule = o.postures > 0
                                        ? std::vector<int>(size_t(o.subjects), o.postures)
                                        : paper_posture_schedule(o.subjects);
  *meshes = std::accumulate(schedule.begin(), schedule.end(), std::uintmax_t{0});
  std::uintmax_t faces = 0;
  if (o.resolution == "full") {
    *vertices = kMakeHumanBodyVertexCount;
    faces = 2 * *vertices;  // a closed triangle mesh has about twice as many faces as vertices
  } else if (o.resolution.rfind("proxy:", 0) == 0) {
    const Mesh& proxy = factory.proxy(factory.proxy_path(o.resolution.substr(6))).mesh;
    *vertices = std::uintmax_t(proxy.V.rows());
    faces = std::uintmax_t(proxy.F.rows());
  } else {
    throw InvalidInput("synth database: --resolution must be full or proxy:NAME, not \"" +
                       o.resolution + "\"");
  }
  const std::uintmax_t per_mesh = 24 * *vertices + 13 * faces + 300 + 1000;
  return *meshes * per_mesh + std::uintmax_t(o.subjects) * 2000;
}

const CommandRegistrar kSynth(200, [](CLI::App& app) {
  auto* synth =
      app.add_subcommand("synth", "Generate data with ground truth from the MakeHuman assets");
  synth->require_subcommand(1);

  struct Args {
    DatabaseOptions db;
    std::string out, assets, skinning = "lbs";
  };
  auto a = std::make_shared<Args>();
  auto* db = synth->add_subcommand(
      "database",
      "Generate a registered training database: many subjects in many postures, one topology");
  db->add_option("--out,-o", a->out,
                 "Output folder (database.json and meshes/*.ply); refused before anything is "
                 "generated if its disk cannot hold the estimated size")
      ->required();
  db->add_option("--subjects", a->db.subjects, "Number of subjects")
      ->capture_default_str()
      ->check(CLI::Range(1, 100000));
  db->add_option(
        "--postures", a->db.postures,
        "Postures per subject incl. the standard one; 0 = the paper-like schedule (520 meshes for "
        "114 subjects, up to 35 per subject)")
      ->capture_default_str()
      ->check(CLI::Range(0, 1000));
  db->add_option("--seed", a->db.seed, "Random seed")->capture_default_str();
  db->add_option("--resolution", a->db.resolution,
                 "full (hm08 body, 13380 vertices) or proxy:NAME (e.g. proxy:female1605)")
      ->capture_default_str();
  db->add_option(
        "--random-fraction", a->db.random_posture_fraction,
        "Share of non-standard postures drawn at random within joint limits (the rest: CC0 poses)")
      ->capture_default_str()
      ->check(finite_range(0.0, 1.0));
  db->add_option("--skinning", a->skinning,
                 "How the bodies are posed: lbs (linear blend skinning, MakeHuman's) or dqs "
                 "(dual quaternion skinning)")
      ->capture_default_str()
      ->check(CLI::IsMember({"lbs", "dqs"}));
  db->add_option("--assets", a->assets,
                 "MakeHuman assets folder (default: search, see `bodyshape assets`)");
  db->callback([a] {
    AssetsOptions ao;
    ao.dir = a->assets;
    const BodyFactory factory(assets_dir(ao));
    a->db.out = a->out;
    a->db.skinning = parse_enum(kSkinningNames, a->skinning, "skinning");
    std::uintmax_t meshes = 0, vertices = 0;
    const std::uintmax_t bytes = database_bytes(factory, a->db, &meshes, &vertices);
    require_free_space(a->out, bytes,
                       std::to_string(meshes) + " meshes of " + std::to_string(vertices) +
                           " vertices (--subjects " + std::to_string(a->db.subjects) +
                           ", --postures " + std::to_string(a->db.postures) + ")");
    // The bar is made on the first report, when the total is known.
    bool started = false;
    std::unique_ptr<Progress> bar;
    a->db.progress = [&](int done, int total) {
      if (!started) {
        bar = std::make_unique<Progress>("synth database", total);
        started = true;
      }
      bar->update(done);
    };
    const DatabaseResult r = generate_database(factory, a->db);
    if (bar) bar->finish();
    std::cout << r.summary() << "\n";
  });

  // Options shared by `synth scan` and `synth sequence`.
  struct ScanArgs {
    ScanSetOptions o;
    std::string out, assets, motion = "squat", skinning = "lbs";
    int count = 1, frames = 31;
    double voxel = 0.005;
  };
  auto add_scan_options = [](CLI::App* c, ScanArgs& s) {
    c->add_option("--out,-o", s.out, "Output folder (scans/, truth/)")->required();
    c->add_option("--seed", s.o.seed, "Random seed (subject, postures, noise)")
        ->capture_default_str();
    c->add_option(
         "--clothes", s.o.clothes,
         "Garments, comma-separated clothes folder names (e.g. male_casualsuit01,shoes03); "
         "none = minimal clothing")
        ->delimiter(',');
    c->add_option("--noise", s.o.noise, "Noise spec, e.g. gaussian=0.01,outliers=0.02,holes=5");
    c->add_option("--resolution", s.o.resolution,
                  "Topology of the truth bodies: full or proxy:NAME")
        ->capture_default_str();
    c->add_option("--voxel", s.voxel, "Scanner resolution (TSDF voxel size), metres")
        ->capture_default_str()
        ->check(finite_range(0.001, 0.05));
    c->add_option("--decimate", s.o.scanner.max_vertices,
                  "Decimate every scan to at most N vertices (quadric edge collapse), as a capture "
                  "system exports them (real captures: 5 000-20 000); 0 = the fused mesh")
        ->capture_default_str()
        ->check(decimation_target());
    c->add_option("--skinning", s.skinning,
                  "How the body and its garments are posed: lbs (linear blend skinning, "
                  "MakeHuman's) or dqs (dual quaternion skinning)")
        ->capture_default_str()
        ->check(CLI::IsMember({"lbs", "dqs"}));
    c->add_option("--assets", s.assets, "MakeHuman assets folder (default: search)");
  };
  auto run_scan = [](ScanArgs& s, bool sequence) {
    AssetsOptions ao;
    ao.dir = s.assets;
    const BodyFactory factory(assets_dir(ao));
    s.o.out = s.out;
    s.o.skinning = parse_enum(kSkinningNames, s.skinning, "skinning");
    s.o.scanner.voxel_size = s.voxel;
    std::unique_ptr<Progress> bar;
    s.o.progress = [&](int done, int total) {
      if (!bar) bar = std::make_unique<Progress>(sequence ? "synth sequence" : "synth scan", total);
      bar->update(done);
    };
    const ScanSetResult r = sequence
                                ? generate_sequence(factory, parse_motion(s.motion), s.frames, s.o)
                                : generate_scan_set(factory, s.count, s.o);
    if (bar) bar->finish();
    std::cout << r.summary() << "\n";
  };
  auto sa = std::make_shared<ScanArgs>();
  auto* sc = synth->add_subcommand(
      "scan",
      "Static scans of one dressed subject in K postures (posture 0 standard) with ground truth");
  add_scan_options(sc, *sa);
  sc->add_option("--postures", sa->count, "Number of scans/postures")
      ->capture_default_str()
      ->check(CLI::Range(1, 100));
  sc->callback([sa, run_scan] { run_scan(*sa, false); });

  auto qa = std::make_shared<ScanArgs>();
  auto* sq = synth->add_subcommand(
      "sequence", "A motion sequence of scans of one dressed subject with ground truth");
  add_scan_options(sq, *qa);
  sq->add_option("--motion", qa->motion, "squat (the paper's), walk, kick or dance")
      ->capture_default_str();
  sq->add_option("--frames", qa->frames, "Number of frames")
      ->capture_default_str()
      ->check(CLI::Range(1, 10000));
  sq->callback([qa, run_scan] { run_scan(*qa, true); });
});

}  // namespace
}  // namespace bodyshape::cli
