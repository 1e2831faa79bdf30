// Landmark prediction on frame F_i of a sequence (paper §5.1): label sets are the vertices of
// F_i nearest to each landmark of F_{i−1}; exact max-product inference on the landmark tree
// with the trained node and edge potentials picks one label per landmark.
#pragma once

#include <string>

#include "bodyshape/landmarks/landmark_model.h"

namespace bodyshape {

struct LandmarkPredictionOptions {
  int labels = 200;  ///< label set size per landmark (paper §5.1: 200)
  /// Sources of the frame's canonical form (DESIGN §4: a few hundred). Its cost is one full
  /// fast march per source, about half of a prediction at 300; fewer sources are proportionally
  /// cheaper. Measured (LandmarkModel.TrueLandmarksRankHighOnHeldOutSubjects, model trained with
  /// 150, 1605-vertex proxy squat): mean tracking error 14.4 / 13.3 / 13.1 / 13.1 / 14.0 mm with
  /// 300 / 150 / 100 / 50 / 25 sources at prediction.
  int canonical_landmarks = 100;
  std::uint64_t seed = 0;
  /// Frames whose mean edge is longer (metres) are Loop-subdivided for the node descriptors, as
  /// the training meshes are (LandmarkModelOptions::descriptor_max_edge; 0 = never).
  double descriptor_max_edge = 0.006;
};

struct LandmarkPredictionResult {
  LandmarkPositions landmarks;              ///< predicted positions (vertices of F_i)
  std::array<int, kNumLandmarks> vertex{};  ///< their vertex indices on F_i
  double log_potential = 0;                 ///< the maximised log joint potential
  double seconds = 0;                       ///< wall time of the whole prediction
  double descriptor_seconds = 0;            ///< of which: node potentials (disk descriptors)
  double canonical_seconds = 0;             ///< of which: the frame's canonical form
  double inference_seconds = 0;             ///< of which: max-product on the tree
  std::string summary() const;
};

/// Predicts the 14 landmarks on `frame` from those of the previous frame.
LandmarkPredictionResult predict_landmarks(const LandmarkModel& model, const Mesh& frame,
                                           const LandmarkPositions& previous,
                                           const LandmarkPredictionOptions& options = {});

}  // namespace bodyshape
