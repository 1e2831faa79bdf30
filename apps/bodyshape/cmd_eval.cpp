// `bodyshape eval E1|E2|E3|E4 --out DIR [--quick]`: the paper's evaluation protocols (§6,
// DESIGN §11) on generated data, both methods (ours and the S-SCAPE baseline) trained and fitted
// on identical work; metrics.json, CSV tables and plots (SVG, data as CSV) in DIR (eval/eval.h).
#include <iostream>
#include <memory>

#include "bodyshape/eval/eval.h"
#include "bodyshape/io/assets.h"
#include "bodyshape/synth/subject.h"
#include "commands.h"
#include "progress.h"

namespace bodyshape::cli {
namespace {

const CommandRegistrar kEval(950, [](CLI::App& app) {
  struct Args {
    std::string experiment, out, assets, resolution = "proxy:female1605", model_cache,
                                         skinning = "lbs";
    bool quick = false;
    EvalSizes sizes;
    std::uint64_t draw = 0;
  };
  auto a = std::make_shared<Args>();
  auto* cmd = app.add_subcommand(
      "eval",
      "The paper's evaluation (E1 minimal clothing, E2 dressed static scans, E3 noisy squat, "
      "E4 dressed motion) and the error budget (the truth in place of one step at a time): both "
      "methods, metrics.json, CSV tables, SVG plots with their data as CSV");
  cmd->add_option("experiment", a->experiment, "E1, E2, E3, E4 or budget")->required();
  cmd->add_option("--out,-o", a->out, "Output folder")->required();
  cmd->add_flag("--quick", a->quick,
                "Reduced version (few subjects and frames, coarse scans; minutes)");
  cmd->add_option("--resolution", a->resolution,
                  "Template topology of both methods: proxy:NAME or full (slower)")
      ->capture_default_str();
  cmd->add_option("--skinning", a->skinning,
                  "How the generated bodies are posed: lbs (linear blend skinning, the methods' "
                  "own posture model) or dqs (dual quaternion skinning, which neither assumes)")
      ->capture_default_str()
      ->check(CLI::IsMember({"lbs", "dqs"}));
  cmd->add_option("--model-cache", a->model_cache,
                  "Reuse trained models from this folder across runs (default: train into "
                  "OUT/models)");
  cmd->add_option("--database-subjects", a->sizes.database_subjects,
                  "Override: subjects of the training database (E1: half train, half test)")
      ->check(CLI::Range(4, 1000));
  cmd->add_option("--database-postures", a->sizes.database_postures,
                  "Override: postures per database subject")
      ->check(CLI::Range(1, 100));
  cmd->add_option("--subjects", a->sizes.test_subjects,
                  "Override: held-out subjects (E2; budget: per population)")
      ->check(CLI::Range(1, 100));
  cmd->add_option("--postures", a->sizes.test_postures,
                  "Override: postures per test subject (E1: meshes per subject; E2, budget: "
                  "scans)")
      ->check(CLI::Range(1, 20));
  cmd->add_option("--frames", a->sizes.frames, "Override: frames per sequence (E3, E4)")
      ->check(CLI::Range(2, 1000));
  cmd->add_option("--voxel", a->sizes.voxel, "Override: scanner voxel size, metres")
      ->check(finite_range(0.002, 0.05));
  cmd->add_option("--decimate", a->sizes.scan_vertices,
                  "Scans decimated to at most N vertices, as real captures come (E2-E4, budget); "
                  "0 = the fused scans")
      ->check(decimation_target());
  cmd->add_option("--draw", a->draw,
                  "Which draw of the held-out subjects, motions and noise (E2-E4, budget): 0 is "
                  "the recorded one, N adds 100000 N to their seeds; the training database and "
                  "E1's split keep theirs")
      ->check(CLI::Range(0, 1000))
      ->capture_default_str();
  cmd->add_option("--assets", a->assets, "MakeHuman assets folder (default: search)");
  cmd->footer(
      "Sizes (full / --quick): training database 114 subjects x 4 postures / 8 x 2; E1 fits\n"
      "every mesh / the standard one of the held-out half; E2 4 subjects x 5 postures at 5 mm /\n"
      "1 x 2 at 20 mm; E3 31 frames at 10 mm / 3 at 20 mm; E4 4 sequences x 15 frames at 10 mm\n"
      "/ 4 x 2 at 20 mm; budget 4 populations x 10 subjects x 5 postures at 5 mm / 2 x 1 x 2 at\n"
      "20 mm. --quick also caps the fits' iterations (docs/EVAL.md). Seeds are fixed\n"
      "(metrics.json records them); --draw picks other test subjects.");
  cmd->callback([a] {
    const Experiment e = parse_experiment(a->experiment);
    AssetsOptions ao;
    ao.dir = a->assets;
    const auto dir = assets_dir(ao);
    std::cerr << "bodyshape eval " << to_string(e) << (a->quick ? " (quick)" : "") << ": assets at "
              << dir.string() << "\n";
    const BodyFactory factory(dir);
    EvalOptions o;
    o.out = a->out;
    o.quick = a->quick;
    o.resolution = a->resolution;
    o.skinning = parse_enum(kSkinningNames, a->skinning, "skinning");
    o.sizes = a->sizes;
    o.model_cache = a->model_cache;
    for (std::uint64_t* seed :
         {&o.seeds.e2, &o.seeds.e3, &o.seeds.e4, &o.seeds.noise, &o.seeds.budget})
      *seed += 100000 * a->draw;
    std::unique_ptr<Progress> bar;
    std::string stage;
    o.progress = [&](const std::string& s, int done, int total) {
      if (s != stage) {
        if (bar) bar->finish();
        bar = std::make_unique<Progress>(s, total);
        stage = s;
      }
      bar->update(done);
    };
    const EvalResult r = run_experiment(e, factory, o);
    if (bar) bar->finish();
    std::cout << r.summary() << "\nresults in " << a->out << " (metrics.json, "
              << r.files.size() - 1 << " tables and plots)\n";
    if (r.status == EvalResult::Status::kPartial)
      std::cout << "warning: " << r.failed_fits << " of " << r.fits
                << " fits failed (metrics.json \"failures\")\n";
  });
});

}  // namespace
}  // namespace bodyshape::cli
