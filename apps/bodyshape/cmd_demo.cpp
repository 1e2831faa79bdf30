// `bodyshape demo`: the embedded default main job, end to end on generated data: a small
// training database, a picture of one of its subjects with the 14 landmarks, a model trained on
// the database, a held-out dressed subject's short squat sequence, its fit, and the estimate
// against the truth (measurements, body error, time) and the accuracy targets.
#include <cmath>
#include <cstdio>
#include <iostream>

#include "bodyshape/eval/eval.h"
#include "bodyshape/fit/fit_io.h"
#include "bodyshape/fit/quality.h"
#include "bodyshape/io/assets.h"
#include "bodyshape/io/mesh_io.h"
#include "bodyshape/landmarks/landmarks.h"
#include "bodyshape/model/model.h"
#include "bodyshape/render/render.h"
#include "bodyshape/synth/database.h"
#include "bodyshape/synth/population.h"
#include "bodyshape/synth/scan_set.h"
#include "bodyshape/synth/subject.h"
#include "bodyshape/train/trained_models.h"
#include "commands.h"
#include "progress.h"
#include "train_progress.h"

namespace bodyshape::cli {
namespace {

const CommandRegistrar kDemo(100, [](CLI::App& app) {
  struct Args {
    std::string out = "out/demo", assets;
    int subjects = 40, postures = 3, frames = 5;
    double voxel = 0.01;
    std::string resolution = "proxy:female1605";
    std::uint64_t seed = 1;
  };
  auto a = std::make_shared<Args>();
  auto* cmd = app.add_subcommand(
      "demo", "Run the default main job on generated data and write its results");
  cmd->add_option("--out,-o", a->out, "Output folder")->capture_default_str();
  cmd->add_option("--subjects", a->subjects, "Subjects in the generated database")
      ->capture_default_str()
      ->check(CLI::Range(1, 1000));
  cmd->add_option("--postures", a->postures, "Postures per subject")
      ->capture_default_str()
      ->check(CLI::Range(1, 100));
  cmd->add_option("--seed", a->seed, "Random seed")->capture_default_str();
  cmd->add_option("--resolution", a->resolution,
                  "Template topology: full (hm08 body, 13380 vertices; slower) or proxy:NAME")
      ->capture_default_str();
  cmd->add_option("--frames", a->frames,
                  "Frames fitted: the first ones of the paper's 31-frame squat")
      ->capture_default_str()
      ->check(CLI::Range(1, 31));
  cmd->add_option("--voxel", a->voxel, "Scanner resolution of the sequence, metres")
      ->capture_default_str()
      ->check(finite_range(0.002, 0.05));
  cmd->add_option("--assets", a->assets, "MakeHuman assets folder (default: search)");
  cmd->callback([a] {
    AssetsOptions ao;
    ao.dir = a->assets;
    const std::filesystem::path out = a->out;
    std::cout << "bodyshape demo: assets at " << assets_dir(ao).string() << "\n";
    const BodyFactory factory(assets_dir(ao));

    // 1. A training database (DESIGN §8).
    DatabaseOptions o;
    o.out = out / "database";
    o.subjects = a->subjects;
    o.postures = a->postures;
    o.seed = a->seed;
    o.resolution = a->resolution;
    std::unique_ptr<Progress> bar;
    o.progress = [&](int done, int total) {
      if (!bar) bar = std::make_unique<Progress>("database", total);
      bar->update(done);
    };
    const DatabaseResult r = generate_database(factory, o);
    if (bar) bar->finish();
    std::cout << "1. database: " << r.summary() << "\n";

    // 2. A picture of the first subject in its first two postures, landmarks marked.
    const Database db = read_database(o.out);
    std::vector<RenderItem> items;
    std::vector<RenderMarker> markers;
    const Mesh standard = read_mesh(db.meshes[0].file);
    items.push_back({standard.V, standard.F, Eigen::Vector3f(0.85f, 0.68f, 0.55f), 1.0f});
    const LandmarkPositions lm =
        landmark_positions(standard.V, topology_data(factory, a->resolution).landmarks);
    for (int k = 0; k < kNumLandmarks; ++k) {
      markers.push_back({lm.row(k).transpose(), Eigen::Vector3f(0.9f, 0.1f, 0.1f),
                         std::string(kLandmarkNames[size_t(k)])});
    }
    RenderOptions ro;
    ro.title = "subject 0, standard posture, 14 landmarks";
    write_png(out / "subject0_landmarks.png", render_meshes(items, markers, ro));
    write_landmarks(out / "subject0_landmarks.json", {lm});
    std::cout << "2. picture: " << (out / "subject0_landmarks.png").string() << "\n";

    // 3. A small model trained on the database (paper §4), default options.
    TrainedModelsOptions tm;
    tm.train.assets_dir = factory.assets_dir();
    tm.sscape = false;
    TrainProgress train_bar(tm.train);
    const TrainedModels tr = train_models([&]() -> const Database& { return db; }, tm);
    train_bar.finish();
    write_model(tr.ours, out / "model.npz");
    std::cout << "3. model: " << (out / "model.npz").string() << "\n" << tr.ours_summary << "\n";
    // 4. A held-out subject (its own seed, not in the database), dressed, in a short squat
    //    sequence scanned by the virtual scanner (DESIGN §9).
    const std::vector<ShapeParameters> person =
        sample_population(1, 9000 + a->seed, factory.model());
    const bool male = person[0].macro.gender >= 0.5;
    ScanSetOptions so;
    so.out = out / "sequence";
    so.seed = 9000 + a->seed;
    so.shape = person[0];
    so.clothes = {male ? "male_casualsuit01" : "female_casualsuit01", "shoes03"};
    so.resolution = tr.ours.topology;
    so.scanner.voxel_size = a->voxel;
    std::unique_ptr<Progress> sbar;
    so.progress = [&](int done, int total) {
      if (!sbar) sbar = std::make_unique<Progress>("scans", total);
      sbar->update(done);
    };
    so.max_frames = a->frames;  // the start of the paper's slow 31-frame squat
    generate_sequence(factory, Motion::kSquat, 31, so);
    if (sbar) sbar->finish();
    const ScanSetFiles set = read_scan_set(so.out);
    std::cout << "4. sequence: the first " << a->frames << " frames of a 31-frame squat, "
              << so.clothes[0] << " + " << so.clothes[1] << ", scans in "
              << (so.out / "scans").string() << "\n";

    // 5. The fit (paper §5): landmarks given on the first frame only, tracked on the others.
    const std::vector<Mesh> scans = read_meshes(set.scans);
    const FitOptions fit_options;
    const Fitter fitter(tr.ours, fit_options);
    Progress fbar("fit", a->frames);
    FitCallbacks cb;
    cb.finished = [&](const FrameFit& f, bool) { fbar.update(f.index + 1); };
    const FitRun run = fit_scans(fitter, scans, {set.landmarks.front()}, cb);
    fbar.finish();
    const std::filesystem::path fit_dir = out / "fit";
    FitOutputInfo info;
    info.model = out / "model.npz";
    info.clothing = fitter.options().clothing;
    for (const auto& f : set.scans) info.scans.push_back(f.string());
    const FitQuality quality = assess_fit(fitter, run, scans);
    info.quality = quality_json(quality);
    write_fit_result(fit_dir, run, tr.ours.rigged.F, info);
    std::cout << "5. fit: " << run.summary() << "\n   results in " << fit_dir.string() << "\n";
    for (const std::string& w : quality.warnings()) std::cout << "   warning: " << w << "\n";

    // 6. Against the truth: the body under the clothes, per frame, and the measurements.
    const std::vector<double> body_errors = finite_entries(truth_errors(run, set).body);
    const int ok = static_cast<int>(body_errors.size());
    const double err = ok ? finite_mean(body_errors) : 0.0;
    // The truth: the subject's own body in the standard posture, measured by the same code.
    const Vertices truth =
        subject_template(factory, make_subject(factory, person[0]), tr.ours.topology).V;
    const Measurements t = measure_standard_posture(truth, tr.ours.measurement);
    const Measurements& e = run.shape.measurements;
    std::printf(
        "6. estimate vs truth: mean vertex error %.1f mm over %d frames\n"
        "   height %.3f m (true %.3f)  chest %.3f m (true %.3f)  waist %.3f m (true %.3f)  "
        "hip %.3f m (true %.3f)\n",
        err * 1000, ok, e.height, t.height, e.chest, t.chest, e.waist, t.waist, e.hip, t.hip);
    // The accuracy targets for dressed subjects (docs/EVAL.md, the budget): |error| of height
    // ≤ 10 mm, chest and waist ≤ 15 mm, hip ≤ 20 mm. One subject is one sample; the budget's
    // population is the measure.
    const struct {
      const char* name;
      double error_mm, target_mm;
    } checks[] = {{"height", (e.height - t.height) * 1000, 10},
                  {"chest", (e.chest - t.chest) * 1000, 15},
                  {"waist", (e.waist - t.waist) * 1000, 15},
                  {"hip", (e.hip - t.hip) * 1000, 20}};
    int met = 0;
    std::printf("   targets (dressed, |error|):");
    for (const auto& c : checks) {
      const bool in = std::abs(c.error_mm) <= c.target_mm;
      met += in ? 1 : 0;
      std::printf("  %s %+.0f mm %s (<= %.0f)", c.name, c.error_mm, in ? "met" : "NOT met",
                  c.target_mm);
    }
    std::printf("\n   %s\n", met == 4 ? "all four targets met on this subject"
                                      : "the targets are not met on this subject; "
                                        "docs/RESULTS.md (Budget) has the population's errors");
    std::cout << "demo done: results in " << out.string() << "\n";
  });
});

}  // namespace
}  // namespace bodyshape::cli
