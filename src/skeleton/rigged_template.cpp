#include "bodyshape/skeleton/rigged_template.h"

#include <cmath>
#include <string>

#include "bodyshape/core/error.h"

namespace bodyshape {

void RiggedTemplate::validate() const {
  const auto n = V.rows();
  if (n == 0 || F.rows() == 0) throw InvalidInput("rigged template: empty mesh");
  if (F.minCoeff() < 0 || F.maxCoeff() >= n)
    throw InvalidInput("rigged template: face index out of range");
  if (!V.allFinite() || !skeleton.joints.allFinite())
    throw InvalidInput("rigged template: non-finite positions");
  if (weights.rows() != n || weights.cols() != kNumBones) {
    throw InvalidInput("rigged template: weights are " + std::to_string(weights.rows()) + " × " +
                       std::to_string(weights.cols()) + ", expected " + std::to_string(n) +
                       " × 17");
  }
  for (Eigen::Index v = 0; v < n; ++v) {
    double s = 0;
    for (SkinWeights::InnerIterator it(weights, v); it; ++it) s += it.value();
    if (std::abs(s - 1.0) > 1e-6) {
      throw InvalidInput("rigged template: weights of vertex " + std::to_string(v) + " sum to " +
                         std::to_string(s) + ", not 1");
    }
  }
  for (int k = 0; k < kNumLandmarks; ++k) {
    const int lv = landmark_vertex[static_cast<size_t>(k)];
    if (lv < 0 || lv >= n) {
      throw InvalidInput("rigged template: landmark " +
                         std::string(kLandmarkNames[static_cast<size_t>(k)]) +
                         " vertex out of range");
    }
  }
}

Vertices pose_template(const RiggedTemplate& t, const Posture& posture) {
  return skin_vertices(t.V, t.weights, bone_transforms(t.skeleton, posture));
}

}  // namespace bodyshape
