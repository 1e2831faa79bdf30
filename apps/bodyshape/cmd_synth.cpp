// `bodyshape synth ...`: generated data with ground truth — training databases (and, later,
// dressed scans and motion sequences).
#include <iostream>

#include "bodyshape/io/assets.h"
#include "bodyshape/synth/database.h"
#include "bodyshape/synth/subject.h"
#include "commands.h"
#include "progress.h"

namespace bodyshape::cli {
namespace {

const CommandRegistrar kSynth(200, [](CLI::App& app) {
  auto* synth =
      app.add_subcommand("synth", "Generate data with ground truth from the MakeHuman assets");
  synth->require_subcommand(1);

  struct Args {
    DatabaseOptions db;
    std::string out, assets;
  };
  auto a = std::make_shared<Args>();
  auto* db = synth->add_subcommand(
      "database",
      "Generate a registered training database: many subjects in many postures, one topology");
  db->add_option("--out,-o", a->out, "Output folder (database.json and meshes/*.ply)")->required();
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
      ->check(CLI::Range(0.0, 1.0));
  db->add_option("--assets", a->assets,
                 "MakeHuman assets folder (default: search, see `bodyshape assets`)");
  db->callback([a] {
    AssetsOptions ao;
    ao.dir = a->assets;
    const BodyFactory factory(assets_dir(ao));
    a->db.out = a->out;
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
});

}  // namespace
}  // namespace bodyshape::cli
