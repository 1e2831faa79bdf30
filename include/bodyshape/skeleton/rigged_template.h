// The rigged template T of the paper (§5.2): the mean standard-posture body, its 17-bone
// skeleton, skinning weights and the 14 landmark vertices.
#pragma once

#include <array>
#include <string_view>
#include <vector>

#include "bodyshape/landmarks/landmarks.h"
#include "bodyshape/mesh/mesh.h"
#include "bodyshape/skeleton/skeleton.h"
#include "bodyshape/skeleton/skinning.h"

namespace bodyshape {

struct RiggedTemplate {
  Vertices V;           ///< #V × 3 rest (standard posture) vertices, metres
  Faces F;              ///< #F × 3
  Skeleton skeleton;    ///< rest joint positions
  SkinWeights weights;  ///< #V × 17, rows sum to 1
  std::array<int, kNumLandmarks> landmark_vertex{};  ///< template landmark vertices l_j^(T)

  /// InvalidInput naming the inconsistency (sizes, ranges, weights) if the parts disagree.
  void validate() const;
};

/// The template posed by `posture` (linear blend skinning, paper §5.2).
Vertices pose_template(const RiggedTemplate& t, const Posture& posture);

/// The body parts per-part errors are reported for (docs/EVAL.md), left and right together.
enum class BodyPart { kHead, kTorso, kUpperArm, kForearm, kHand, kThigh, kShin, kFoot };
inline constexpr int kNumBodyParts = 8;
/// "head", "torso", "upper_arm", "forearm", "hand", "thigh", "shin", "foot".
extern const std::array<std::string_view, kNumBodyParts> kBodyPartNames;

/// Each vertex's body part, from its dominant bone: head (the head bone, neck included); torso
/// (lower_back, upper_back, the clavicles and the pelvis-internal hip bones); upper arm;
/// forearm and hand (the forearm bone, split at the plane through the hand joint normal to the
/// forearm); thigh; shin; foot.
std::vector<BodyPart> body_parts(const RiggedTemplate& t);

}  // namespace bodyshape
