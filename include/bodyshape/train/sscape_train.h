// Training the S-SCAPE baseline from a database (DESIGN §7): the PCA of standard-posture vertex
// positions (train_sscape, sscape/sscape.h) on the same subjects, with the same joint regressor,
// skinning weights, landmark vertices and measurement template as the main method's model
// (train_model, train/train.h), so that both methods compare on identical work.
#pragma once

#include <string>
#include <utility>
#include <vector>

#include "bodyshape/model/sscape_model.h"
#include "bodyshape/sscape/sscape.h"
#include "bodyshape/train/train.h"

namespace bodyshape {

struct SscapeTrainResult {
  SscapeModelFile model;
  int subjects = 0;
  int meshes = 0;           ///< training meshes read (all postures: the regressor uses them)
  int standard_meshes = 0;  ///< of which in the standard posture (the PCA's samples)
  std::vector<std::pair<std::string, double>> stage_seconds;
  double seconds = 0;
  std::string summary() const;
};

/// Trains the baseline on the database (DESIGN §7): the training subjects' meshes are read and
/// the template stage of train_model (train_template: joint regressor on all their meshes,
/// skinning weights, landmark vertices) runs unchanged, so both methods share those parts
/// exactly; then the PCA of their standard-posture meshes (train_sscape) and the measurement
/// template. `options` gives subjects, assets, weights, joint regressor and progress (stages
/// "read", "template", "pca", "measurement"); its variance_kept is NOT used — the baseline's
/// is `sscape.variance_kept` (DESIGN §7: 97 %). Errors as train_model.
SscapeTrainResult train_sscape_model(const Database& db, const TrainOptions& options = {},
                                     const SscapeTrainOptions& sscape = {});

}  // namespace bodyshape
