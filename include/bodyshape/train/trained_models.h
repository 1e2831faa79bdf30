// Both methods trained on one database, optionally through a folder that caches them: the
// training half of the end-to-end chain (generate → train → scan → fit → compare) that the demo,
// `bench fit` and `eval` share.
#pragma once

#include <filesystem>
#include <functional>
#include <optional>
#include <string>

#include <nlohmann/json.hpp>

#include "bodyshape/model/model.h"
#include "bodyshape/model/sscape_model.h"
#include "bodyshape/train/train.h"

namespace bodyshape {

struct Database;

struct TrainedModelsOptions {
  /// Both trainers' options (subjects, assets, landmark model, progress). The progress stages
  /// are prefixed "ours: " and "sscape: ".
  TrainOptions train;
  /// Also train the S-SCAPE baseline (train/sscape_train.h).
  bool sscape = true;
  /// A folder for the models: `ours.npz`, `sscape.npz` and `key.json`. They are read when
  /// key.json holds `key`, else trained and written, key.json last (so an interrupted run never
  /// looks finished). Empty: train, write nothing.
  std::filesystem::path cache;
  /// Everything the models depend on (the database, the training options, the code's version):
  /// the caller's to fill, compared as a whole together with the model file formats.
  nlohmann::json key;
};

struct TrainedModels {
  Model ours;
  std::optional<SscapeModelFile> sscape;  ///< when TrainedModelsOptions::sscape
  bool cached = false;                    ///< read from the cache folder
  /// The models' files in the cache folder (empty without one).
  std::filesystem::path ours_file, sscape_file;
  /// Training summaries for people (empty when read from the cache).
  std::string ours_summary, sscape_summary;
  /// Wall seconds of each training (0 when read from the cache).
  double ours_seconds = 0, sscape_seconds = 0;
};

/// The models of `options`, trained on `database()` (called only when they are trained) or read
/// from the cache. Errors of training, reading or writing propagate (InvalidInput, IoError);
/// cached files of another topology for the two methods are an InvalidInput naming the folder.
TrainedModels train_models(const std::function<const Database&()>& database,
                           const TrainedModelsOptions& options);

}  // namespace bodyshape
