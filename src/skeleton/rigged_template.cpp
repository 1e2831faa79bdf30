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

const std::array<std::string_view, kNumBodyParts> kBodyPartNames = {
    "head", "torso", "upper_arm", "forearm", "hand", "thigh", "shin", "foot"};

std::vector<BodyPart> body_parts(const RiggedTemplate& t) {
  std::array<BodyPart, kNumBones> of_bone{};
  for (int b = 0; b < kNumBones; ++b) {
    switch (b) {
      case bone::kHead:
        of_bone[size_t(b)] = BodyPart::kHead;
        break;
      case bone::kUpperarmL:
      case bone::kUpperarmR:
        of_bone[size_t(b)] = BodyPart::kUpperArm;
        break;
      case bone::kForearmL:
      case bone::kForearmR:
        of_bone[size_t(b)] = BodyPart::kForearm;
        break;
      case bone::kThighL:
      case bone::kThighR:
        of_bone[size_t(b)] = BodyPart::kThigh;
        break;
      case bone::kShinL:
      case bone::kShinR:
        of_bone[size_t(b)] = BodyPart::kShin;
        break;
      case bone::kFootL:
      case bone::kFootR:
        of_bone[size_t(b)] = BodyPart::kFoot;
        break;
      default:
        of_bone[size_t(b)] = BodyPart::kTorso;
    }
  }
  const auto joint = [&](int j) -> Eigen::Vector3d { return t.skeleton.joints.row(j).transpose(); };
  std::vector<BodyPart> part(static_cast<size_t>(t.V.rows()), BodyPart::kTorso);
  for (Eigen::Index v = 0; v < t.V.rows(); ++v) {
    int best = bone::kLowerBack;
    double w = -1;
    for (SkinWeights::InnerIterator it(t.weights, v); it; ++it) {
      if (it.value() > w) {
        w = it.value();
        best = static_cast<int>(it.col());
      }
    }
    BodyPart p = of_bone[size_t(best)];
    if (p == BodyPart::kForearm) {
      const bool left = best == bone::kForearmL;
      const Eigen::Vector3d hand = joint(left ? joint::kHandL : joint::kHandR);
      const Eigen::Vector3d axis = hand - joint(left ? joint::kElbowL : joint::kElbowR);
      if ((t.V.row(v).transpose() - hand).dot(axis) > 0) p = BodyPart::kHand;
    }
    part[size_t(v)] = p;
  }
  return part;
}

Vertices pose_template(const RiggedTemplate& t, const Posture& posture) {
  return skin_vertices(t.V, t.weights, bone_transforms(t.skeleton, posture));
}

}  // namespace bodyshape
