#include "bodyshape/train/sscape_train.h"

#include <chrono>
#include <sstream>

#include "bodyshape/core/clock.h"
#include "bodyshape/core/error.h"
#include "bodyshape/synth/database.h"

namespace bodyshape {
std::string SscapeTrainResult::summary() const {
  std::ostringstream o;
  o.setf(std::ios::fixed);
  const SscapeModel& s = model.sscape;
  o << "S-SCAPE trained on " << subjects << " subjects (" << standard_meshes
    << " standard-posture meshes; " << meshes << " meshes for the joint regressor), topology "
    << model.topology << " (" << model.num_vertices() << " vertices)\n";
  o.precision(1);
  o << "PCA: " << s.num_components() << " components explain "
    << 100 * s.variances.sum() / s.total_variance << " % of the variance\n";
  o << "time per stage:";
  for (const auto& [stage, sec] : stage_seconds) o << " " << stage << " " << sec << " s,";
  o << " total " << seconds << " s";
  return o.str();
}

SscapeTrainResult train_sscape_model(const Database& db, const TrainOptions& options,
                                     const SscapeTrainOptions& sscape) {
  const auto t_all = Clock::now();
  if (!(sscape.variance_kept > 0 && sscape.variance_kept <= 1))
    throw InvalidInput("train (S-SCAPE): variance kept must be in (0, 1], not " +
                       std::to_string(sscape.variance_kept));
  auto report = [&](const std::string& stage, int done, int total) {
    if (options.progress) options.progress(stage, done, total);
  };
  // The same meshes, joint regressor, weights and landmark vertices as the main method's model.
  const TemplateStage stage = train_template(db, options);
  SscapeTrainResult result;
  result.stage_seconds = stage.stage_seconds;

  auto t0 = Clock::now();
  report("pca", 0, 1);
  std::vector<Vertices> standard;
  for (size_t i = 0; i < stage.entries.size(); ++i) {
    if (stage.entries[i]->standard) standard.push_back(stage.meshes[i].V);
  }
  SscapeModelFile& m = result.model;
  m.topology = stage.topology;
  m.sscape = train_sscape(standard, stage.rigged.F, stage.rigged.weights,
                          stage.rigged.landmark_vertex, stage.joint_regressor, sscape);
  report("pca", 1, 1);
  result.stage_seconds.emplace_back("pca", seconds_since(t0));

  // Built from the same topology data as train_model's, so both report the same measurements.
  t0 = Clock::now();
  m.measurement = measurement_template(stage.topo);
  report("measurement", 1, 1);
  result.stage_seconds.emplace_back("measurement", seconds_since(t0));

  result.subjects = static_cast<int>(stage.subjects.size());
  result.meshes = static_cast<int>(stage.meshes.size());
  result.standard_meshes = stage.standard_meshes;
  result.seconds = seconds_since(t_all);
  nlohmann::json& tr = m.training;
  tr = training_provenance(db, stage);
  tr["method"] = "sscape";
  tr["options"] = {
      {"variance_kept", sscape.variance_kept},
      {"procrustes_iterations", sscape.procrustes_iterations},
      {"procrustes_tolerance", sscape.procrustes_tolerance},
      {"weights", to_string(options.weights)},
      {"assets_dir", stage.assets.string()},
      {"joint_regressor",
       {{"support", options.joint_regressor.support}, {"ridge", options.joint_regressor.ridge}}}};
  tr["components"] = m.sscape.num_components();
  tr["explained_variance"] = m.sscape.variances.sum() / m.sscape.total_variance;
  nlohmann::json st = nlohmann::json::object();
  for (const auto& [name, sec] : result.stage_seconds) st[name] = sec;
  tr["stage_seconds"] = st;
  tr["seconds"] = result.seconds;
  validate_sscape_model(m);
  return result;
}

}  // namespace bodyshape
