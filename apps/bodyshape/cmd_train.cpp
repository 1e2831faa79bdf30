// `bodyshape train`: trains the whole model (rigged template, joint regressor, shape space,
// landmark model, measurement template; paper §4) on a database and writes one model file
// (docs/MODEL.md); with --method sscape the S-SCAPE baseline's model (DESIGN §7) instead, with
// the same template stage.
#include <iostream>
#include <optional>
#include <sstream>

#include "bodyshape/core/error.h"
#include "bodyshape/model/model.h"
#include "bodyshape/model/sscape_model.h"
#include "bodyshape/synth/database.h"
#include "bodyshape/train/sscape_train.h"
#include "bodyshape/train/train.h"
#include "commands.h"
#include "train_progress.h"

namespace bodyshape::cli {
namespace {

std::string shortest(double x) {
  std::ostringstream s;
  s << x;
  return s.str();
}

const CommandRegistrar kTrain(300, [](CLI::App& app) {
  struct Args {
    std::string database, out, subjects, assets;
    std::optional<double> variance;  // unset: the method's default
    std::string weights = "assets", method = "ours";
  };
  auto a = std::make_shared<Args>();
  auto* cmd = app.add_subcommand(
      "train",
      "Train the model (rigged template, joint regressor, posture-invariant shape space, "
      "landmark model, measurement template) on a database and write one model file; "
      "--method sscape trains the S-SCAPE baseline instead");
  cmd->add_option("--database,-d", a->database,
                  "Database folder (with database.json, e.g. from `bodyshape synth database`)")
      ->required()
      ->check(CLI::ExistingDirectory);
  cmd->add_option("--out,-o", a->out, "Model file to write (.npz; see docs/MODEL.md)")->required();
  cmd->add_option("--method", a->method,
                  "ours: the paper's model; sscape: the S-SCAPE baseline (DESIGN §7: PCA of the "
                  "standard-posture vertex positions, with the same joint regressor, weights, "
                  "landmarks and measurement template as ours)")
      ->capture_default_str()
      ->check(CLI::IsMember({"ours", "sscape"}));
  cmd->add_option("--weights", a->weights,
                  "Skinning weights of the template: assets (MakeHuman's, collapsed to the 17 "
                  "bones; measured better on held-out bodies) or bone-heat (Baran-Popovic)")
      ->capture_default_str()
      ->check(CLI::IsMember({"assets", "bone-heat"}));
  cmd->add_option("--variance", a->variance,
                  "Fraction of the shape variance the kept components explain, in (0, 1] "
                  "(default " +
                      shortest(TrainOptions{}.variance_kept) +
                      " for ours, DESIGN §5, the paper keeps 0.7; " +
                      shortest(SscapeTrainOptions{}.variance_kept) + " for sscape, §7)")
      ->check(finite_range(0.0, 1.0));
  cmd->add_option("--subjects", a->subjects,
                  "Training subjects, e.g. \"0-9,12\" (default: all subjects of the database)");
  cmd->add_option("--assets", a->assets,
                  "MakeHuman assets folder for the topology's weights and landmarks "
                  "(default: search)");
  cmd->callback([a] {
    const bool sscape = a->method == "sscape";
    const double variance = a->variance.value_or(sscape ? SscapeTrainOptions{}.variance_kept
                                                        : TrainOptions{}.variance_kept);
    if (!(variance > 0 && variance <= 1))
      throw InvalidInput("train: --variance must be in (0, 1], not " + std::to_string(variance));
    TrainOptions o;
    o.variance_kept = variance;
    o.weights = parse_weights_method(a->weights);
    if (!a->subjects.empty()) o.subjects = parse_subject_list(a->subjects);
    o.assets_dir = a->assets;
    const Database db = read_database(a->database);
    std::cout << "bodyshape train: " << db.meshes.size() << " meshes in " << a->database
              << " (topology " << db.topology << ")\n";
    TrainProgress progress(o);
    if (sscape) {
      SscapeTrainOptions so;
      so.variance_kept = variance;
      const SscapeTrainResult r = train_sscape_model(db, o, so);
      progress.finish();
      write_sscape_model(r.model, a->out);
      std::cout << r.summary() << "\nS-SCAPE model written to " << a->out << "\n";
      return;
    }
    const TrainResult r = train_model(db, o);
    progress.finish();
    write_model(r.model, a->out);
    std::cout << r.summary() << "\nmodel written to " << a->out << "\n";
  });
});

}  // namespace
}  // namespace bodyshape::cli
