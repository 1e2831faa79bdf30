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
  using P = BodyPart;
  // In bone order (skeleton.h): lower_back, upper_back, head, clavicle, upper arm, forearm
  // (left, then right), hip, thigh, shin, foot (left, then right).
  constexpr std::array<P, kNumBones> kOfBone = {
      P::kTorso, P::kTorso,    P::kHead,    P::kTorso, P::kUpperArm, P::kForearm,
      P::kTorso, P::kUpperArm, P::kForearm, P::kTorso, P::kThigh,    P::kShin,
      P::kFoot,  P::kTorso,    P::kThigh,   P::kShin,  P::kFoot};
  const auto joint = [&](int j) -> Eigen::Vector3d { return t.skeleton.joints.row(j).transpose(); };
  const std::vector<int> dominant = dominant_bones(t.weights);
  std::vector<BodyPart> part(static_cast<size_t>(t.V.rows()), BodyPart::kTorso);
  for (Eigen::Index v = 0; v < t.V.rows(); ++v) {
    const int best = dominant[static_cast<size_t>(v)];
    if (best < 0) continue;
    BodyPart p = kOfBone[size_t(best)];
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
