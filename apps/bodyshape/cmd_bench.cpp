// `bodyshape bench fit`: the end-to-end timing of the fit: a generated squat
// sequence (31 frames by default) fitted with the four steps, time per stage per frame, template
// and scan sizes and peak memory, as a table on stdout and as bench.json / bench.csv; the
// S-SCAPE baseline fitted to the same frames and timed in the same run (DESIGN §12).
#include <omp.h>
#include <sys/resource.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>

#include "bodyshape/core/error.h"
#include "bodyshape/eval/eval.h"
#include "bodyshape/fit/pipeline.h"
#include "bodyshape/fit/quality.h"
#include "bodyshape/io/assets.h"
#include "bodyshape/io/atomic_file.h"
#include "bodyshape/io/mesh_io.h"
#include "bodyshape/model/sscape_model.h"
#include "bodyshape/sscape/pipeline.h"
#include "bodyshape/synth/database.h"
#include "bodyshape/synth/scan_set.h"
#include "bodyshape/synth/subject.h"
#include "bodyshape/train/trained_models.h"
#include "commands.h"
#include "progress.h"
#include "train_progress.h"

namespace bodyshape::cli {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

double peak_rss_mib() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return static_cast<double>(u.ru_maxrss) / 1024.0;  // Linux: kilobytes
}

const CommandRegistrar kBench(900, [](CLI::App& app) {
  auto* bench = app.add_subcommand("bench", "End-to-end timings on generated data");
  bench->require_subcommand(1);
  struct Args {
    std::string out = "out/bench", model, sscape_model, assets, resolution = "full",
                motion = "squat";
    bool sscape = true;
    std::vector<std::string> clothes;
    int frames = 31, subjects = 12, postures = 3;
    std::uint64_t seed = 7;
  };
  auto a = std::make_shared<Args>();
  auto* fit = bench->add_subcommand(
      "fit", "Fit a generated motion sequence; time per stage per frame, sizes, peak memory");
  fit->add_option("--out,-o", a->out, "Working folder (database, model, sequence, fit, tables)")
      ->capture_default_str();
  fit->add_option("--model", a->model,
                  "Use this model (default: train one on a generated database in --out)");
  fit->add_option("--frames", a->frames, "Frames of the sequence")
      ->capture_default_str()
      ->check(CLI::Range(1, 1000));
  fit->add_option("--motion", a->motion, "squat, walk, kick or dance")->capture_default_str();
  fit->add_option("--clothes", a->clothes, "Garments of the subject (default: bare body)")
      ->delimiter(',');
  fit->add_option("--resolution", a->resolution, "Template topology: full or proxy:NAME")
      ->capture_default_str();
  fit->add_option("--subjects", a->subjects, "Subjects of the generated training database")
      ->capture_default_str()
      ->check(CLI::Range(1, 1000));
  fit->add_option("--postures", a->postures, "Postures per training subject")
      ->capture_default_str()
      ->check(CLI::Range(1, 100));
  fit->add_option("--seed", a->seed, "Seed of the test subject")->capture_default_str();
  fit->add_option("--sscape-model", a->sscape_model,
                  "S-SCAPE model for the baseline's timing (default: trained with the model)");
  fit->add_flag("!--no-sscape", a->sscape, "Do not time the S-SCAPE baseline");
  fit->add_option("--assets", a->assets, "MakeHuman assets folder (default: search)");
  fit->callback([a] {
    const fs::path out = a->out;
    AssetsOptions ao;
    ao.dir = a->assets;
    const BodyFactory factory(assets_dir(ao));

    // The model: given, or trained on a generated database (its time is reported too).
    double train_seconds = 0, sscape_train_seconds = 0;
    Model model;
    std::optional<SscapeModelFile> sscape;
    if (a->sscape && !a->sscape_model.empty()) sscape = read_sscape_model(a->sscape_model);
    if (!a->model.empty()) {
      model = read_model(a->model);
      if (a->sscape && !sscape)
        throw InvalidInput("bench fit: with --model give --sscape-model too (or --no-sscape)");
    } else {
      DatabaseOptions d;
      d.out = out / "database";
      d.subjects = a->subjects;
      d.postures = a->postures;
      d.resolution = a->resolution;
      d.seed = 1000 + a->seed;  // never the test subject's stream
      generate_database(factory, d);
      TrainedModelsOptions tm;
      tm.train.assets_dir = factory.assets_dir();
      tm.sscape = a->sscape && !sscape;
      TrainProgress bar(tm.train);
      const Database db = read_database(d.out);
      TrainedModels tr = train_models([&]() -> const Database& { return db; }, tm);
      bar.finish();
      train_seconds = tr.ours_seconds;
      sscape_train_seconds = tr.sscape_seconds;
      std::cerr << tr.ours_summary << "\n";
      model = std::move(tr.ours);
      write_model(model, out / "model.npz");
      if (tr.sscape) sscape = std::move(tr.sscape);
    }

    ScanSetOptions so;
    so.out = out / "sequence";
    so.seed = a->seed;
    so.clothes = a->clothes;
    so.resolution = model.topology;
    generate_sequence(factory, parse_motion(a->motion), a->frames, so);
    const ScanSetFiles set = read_scan_set(so.out);
    const std::vector<Mesh> scans = read_meshes(set.scans);

    const FitOptions fit_options;
    const Fitter fitter(model, fit_options);
    Progress bar("fit", a->frames);
    FitCallbacks cb;
    cb.finished = [&](const FrameFit& f, bool) { bar.update(f.index + 1); };
    const FitRun run = fit_scans(fitter, scans, {set.landmarks.front()}, cb);
    bar.finish();

    // The baseline on the same scans and landmarks (DESIGN §12: timed in the same run).
    std::optional<FitRun> base;
    if (sscape) {
      std::cerr << "bench: S-SCAPE baseline on the same frames...\n";
      base = fit_sscape_scans(*sscape, scans, {set.landmarks.front()});
    }

    // Accuracy against the generator's truth (the tracking checks, eval.h truth_errors): per
    // frame the step-1 landmarks and the fitted T_i's landmark vertices against the true
    // landmarks (frames 2..n) and the body's vertices against the true body's; their means over
    // the frames and their drift, the largest |e(i) − e(n+1−i)| (the squat is symmetric about
    // its middle frame).
    const auto summary_json = [](const TruthErrors& e) {
      const auto mean_mm = [](const std::vector<double>& v) { return 1000 * finite_mean(v); };
      const auto drift_mm = [](const std::vector<double>& v) {
        const std::vector<double> d = drift_pairs(v);
        return d.empty() ? std::nan("") : 1000 * *std::max_element(d.begin(), d.end());
      };
      return json{{"landmark_error_mm", mean_mm(e.landmarks)},
                  {"fitted_landmark_error_mm", mean_mm(e.fitted_landmarks)},
                  {"body_error_mm", mean_mm(e.body)},
                  {"landmark_drift_mm", drift_mm(e.landmarks)},
                  {"fitted_landmark_drift_mm", drift_mm(e.fitted_landmarks)},
                  {"body_drift_mm", drift_mm(e.body)}};
    };
    const TruthErrors acc = truth_errors(run, set);
    // The flags `bodyshape fit` would raise on this run (docs/FIT.md, "Quality flags"): a bench
    // whose fit went wrong says so next to its timings.
    const FitQuality quality = assess_fit(fitter, run, scans);

    // Per-frame table.
    std::ostringstream csv;
    csv << "frame,scan_vertices,landmarks_s,posture_s,shape_s,restriction_s,total_s,"
           "mean_distance_m,landmark_error_m,fitted_landmark_error_m,body_error_m,status\n";
    StageSeconds sum;
    json frames = json::array();
    std::cout << "frame  scan V   landmarks  posture   shape  restrict   total  dist(mm)\n";
    for (const FrameFit& f : run.frames) {
      const auto nv = scans[size_t(f.index)].num_vertices();
      csv << f.index << ',' << nv << ',' << f.seconds.landmarks << ',' << f.seconds.posture << ','
          << f.seconds.shape << ',' << f.seconds.restriction << ',' << f.seconds.total() << ','
          << f.mean_distance << ',' << acc.landmarks[size_t(f.index)] << ','
          << acc.fitted_landmarks[size_t(f.index)] << ',' << acc.body[size_t(f.index)] << ','
          << (f.ok ? "ok" : "failed") << "\n";
      std::cout << std::setw(5) << f.index << std::setw(8) << nv << std::fixed
                << std::setprecision(3) << std::setw(11) << f.seconds.landmarks << std::setw(9)
                << f.seconds.posture << std::setw(8) << f.seconds.shape << std::setw(10)
                << f.seconds.restriction << std::setw(8) << f.seconds.total() << std::setw(10)
                << std::setprecision(2) << f.mean_distance * 1000 << (f.ok ? "" : "  FAILED")
                << "\n";
      sum.landmarks += f.seconds.landmarks;
      sum.posture += f.seconds.posture;
      sum.shape += f.seconds.shape;
      sum.restriction += f.seconds.restriction;
    }
    const double n = static_cast<double>(run.frames.size());
    std::cout << std::setprecision(3) << "mean per frame: landmarks " << sum.landmarks / n
              << " s, posture " << sum.posture / n << " s, shape " << sum.shape / n
              << " s, restriction " << sum.restriction / n << " s, total " << sum.total() / n
              << " s\n"
              << "template " << model.num_vertices() << " vertices, " << model.rigged.F.rows()
              << " faces; peak RSS " << peak_rss_mib() << " MiB; threads " << omp_get_max_threads()
              << "\n"
              << "accuracy vs truth: " << summary_json(acc).dump() << "\n";
    for (const std::string& w : quality.warnings()) std::cout << "warning: " << w << "\n";
    json jb = nullptr;
    if (base) {
      StageSeconds bs;
      for (const FrameFit& f : base->frames) {
        bs.landmarks += f.seconds.landmarks;
        bs.posture += f.seconds.posture;
        bs.shape += f.seconds.shape;
      }
      const double m = static_cast<double>(base->frames.size());
      std::cout << "S-SCAPE baseline: per frame " << bs.total() / m << " s (tracking "
                << bs.landmarks / m << " s, joint fit " << bs.shape / m << " s); training "
                << sscape_train_seconds << " s; " << base->summary() << "\n";
      const json ba = summary_json(truth_errors(*base, set));
      std::cout << "S-SCAPE accuracy vs truth: " << ba.dump() << "\n";
      jb = {{"mean_seconds_per_frame", bs.total() / m},
            {"accuracy", ba},
            {"train_seconds", sscape_train_seconds},
            {"failed", base->failed},
            {"summary", base->summary()}};
    }
    const json j = {{"frames", run.frames.size()},
                    {"sscape", jb},
                    {"failed", run.failed},
                    {"motion", a->motion},
                    {"template_vertices", model.num_vertices()},
                    {"topology", model.topology},
                    {"mean_seconds_per_frame",
                     {{"landmarks", sum.landmarks / n},
                      {"posture", sum.posture / n},
                      {"shape", sum.shape / n},
                      {"restriction", sum.restriction / n},
                      {"total", sum.total() / n}}},
                    {"train_seconds", train_seconds},
                    {"accuracy", summary_json(acc)},
                    {"quality", quality_json(quality)},
                    {"peak_rss_mib", peak_rss_mib()},
                    {"summary", run.summary()}};
    write_text_atomic(out / "bench.json", j.dump(2) + "\n");
    write_text_atomic(out / "bench.csv", csv.str());
    std::cout << run.summary() << "\n";
  });
});

}  // namespace
}  // namespace bodyshape::cli
