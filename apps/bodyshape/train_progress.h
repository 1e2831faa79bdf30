// Progress bars for train_model's stages, shared by `bodyshape train` and `bodyshape demo`.
#pragma once

#include <memory>
#include <string>

#include "bodyshape/train/train.h"
#include "progress.h"

namespace bodyshape::cli {

/// Sets options.progress to one bar per stage (each finished when the next stage starts);
/// the returned holder must outlive the training call. finish() ends the last bar.
class TrainProgress {
 public:
  explicit TrainProgress(TrainOptions& options) {
    options.progress = [this](const std::string& stage, int done, int total) {
      if (stage != stage_) {
        finish();
        stage_ = stage;
        bar_ = std::make_unique<Progress>(stage, total);
      }
      bar_->update(done);
    };
  }
  void finish() {
    if (bar_) bar_->finish();
    bar_.reset();
  }

 private:
  std::string stage_;
  std::unique_ptr<Progress> bar_;
};

}  // namespace bodyshape::cli
