// One small database (4 subjects × 3 postures in the 1605-vertex proxy topology) and one model
// trained on it, shared by the model file tests and the training tests (built once per test
// process).
#pragma once

#include <filesystem>
#include <memory>

#include "bodyshape/synth/database.h"
#include "bodyshape/synth/subject.h"
#include "bodyshape/train/train.h"
#include "test_util.h"

namespace bodyshape::testing {

struct SmallTrainedModel {
  TempDir dir;  ///< db/ (the database) and model.npz
  std::unique_ptr<BodyFactory> factory;
  Database db;
  TrainResult trained;
  std::filesystem::path model_file;  ///< trained.model as written
};

/// The options the model is trained with: the tests' MakeHuman assets and few canonical-form
/// sources (fast, enough for 1605 vertices).
TrainOptions small_train_options();

const SmallTrainedModel& small_trained_model();

}  // namespace bodyshape::testing
