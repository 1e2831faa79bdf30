// The 17-bone skeleton of the paper (Pinocchio's human, DESIGN §3) and its posture parameters
// (paper §5.2: the root has an axis-angle rotation, a uniform scale and a translation; every
// other bone a rotation relative to its parent), with analytic derivatives for the fitting
// energies E_lnd and E_nn (paper eqs. 5, 6).
//
// Conventions (metres, Y up, the body faces +Z; "left" is the subject's left, i.e. +X):
//  - Rest frames are world-aligned: a bone's rotation is about its head joint (its "from" joint)
//    with axes of the world frame, applied in the frame its parent has after posing. So the
//    global transform of a bone is
//        B_root = T(hips + t) · s · R_0 · T(−hips)
//        B_k    = B_parent(k) · T(h_k) · R_k · T(−h_k)
//    with h_k the rest head joint of bone k, R = exp([r]×) the rotation of an axis-angle vector
//    r (axis · angle in radians), s the uniform scale and t the translation. A rest vertex x
//    skinned rigidly to bone k goes to B_k x; the identity posture gives B_k = identity.
//  - This is also the convention of BVH files (each joint rotates about its rest offset with
//    world-aligned channel axes), so a Posture is written to BVH without conversion (bvh.h).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <string_view>

#include "bodyshape/skeleton/skinning.h"

namespace bodyshape {

inline constexpr int kNumJoints = 18;
inline constexpr int kNumBones = 17;
/// Length of the flat posture parameter vector: root rotation (3), scale (1), translation (3),
/// then the rotations of bones 1..16 (3 each) in bone order.
inline constexpr int kNumPostureParams = 3 + 1 + 3 + (kNumBones - 1) * 3;  // 55

/// The 18 joints, in the order DESIGN §3 lists them (this is the row order of Skeleton::joints
/// and of the joint positions written to database.json). In a namespace of their own so the
/// names can be the natural ones (joint::kHead, bone::kHead) without clashing elsewhere.
namespace joint {
enum Index : int {
  kHips,
  kBack,
  kShoulders,
  kHead,
  kThighL,
  kKneeL,
  kAnkleL,
  kFootL,
  kThighR,
  kKneeR,
  kAnkleR,
  kFootR,
  kShoulderL,
  kElbowL,
  kHandL,
  kShoulderR,
  kElbowR,
  kHandR,
};
}  // namespace joint

/// The 17 bones in depth-first order with lower_back the root (parents precede children).
namespace bone {
enum Index : int {
  kLowerBack,
  kUpperBack,
  kHead,
  kClavicleL,
  kUpperarmL,
  kForearmL,
  kClavicleR,
  kUpperarmR,
  kForearmR,
  kHipL,
  kThighL,
  kShinL,
  kFootL,
  kHipR,
  kThighR,
  kShinR,
  kFootR,
};
}  // namespace bone

/// Names as in DESIGN §3 ("hips", ..., "hand_r").
extern const std::array<std::string_view, kNumJoints> kJointNames;
/// Names as in DESIGN §3 ("lower_back", ..., "foot_r").
extern const std::array<std::string_view, kNumBones> kBoneNames;
/// Parent bone of each bone; −1 for the root.
extern const std::array<int, kNumBones> kBoneParent;
/// Head ("from") joint of each bone: the bone rotates about it.
extern const std::array<int, kNumBones> kBoneFrom;
/// Tail ("to") joint of each bone.
extern const std::array<int, kNumBones> kBoneTo;

/// Index of a joint / bone name (DESIGN spelling); −1 if unknown.
int joint_index(std::string_view name);
int bone_index(std::string_view name);

/// Rest joint positions of one body (metres, 18 rows in Joint order).
struct Skeleton {
  Eigen::Matrix<double, kNumJoints, 3, Eigen::RowMajor> joints =
      Eigen::Matrix<double, kNumJoints, 3, Eigen::RowMajor>::Zero();
};

/// Posture parameters of paper §5.2. The root's rotation is `root_rotation`;
/// `rotation[k]` for k = 1..16 is bone k's axis-angle rotation relative to its parent (see the
/// file comment for the exact composition). `rotation[bone::kLowerBack]` is not a parameter and
/// must be zero (bone_transforms rejects anything else, so the root rotation has one home only).
struct Posture {
  Eigen::Vector3d root_rotation = Eigen::Vector3d::Zero();  ///< axis · angle (radians)
  double scale = 1.0;                                       ///< uniform, about the hips, > 0
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();    ///< metres, of the hips
  std::array<Eigen::Vector3d, kNumBones> rotation = zero_rotations();

  static std::array<Eigen::Vector3d, kNumBones> zero_rotations() {
    std::array<Eigen::Vector3d, kNumBones> r;
    r.fill(Eigen::Vector3d::Zero());
    return r;
  }
};

/// The rest posture: every B_k = identity.
Posture identity_posture();

using PostureVector = Eigen::Matrix<double, kNumPostureParams, 1>;

/// Flat parameter vector for optimisers: [root_rotation, scale, translation, rotation[1..16]].
PostureVector to_vector(const Posture& posture);
/// Inverse of to_vector (rotation[0] set to zero).
Posture from_vector(const PostureVector& params);

/// Parameter index of the first of the three rotation components of `bone` (0 for the root).
constexpr int rotation_param_index(int bone) {
  return bone == 0 ? 0 : 7 + 3 * (bone - 1);
}
inline constexpr int kScaleParam = 3;
inline constexpr int kTranslationParam = 4;

/// Rotation matrix of an axis-angle vector (exact, also for tiny and zero angles).
Eigen::Matrix3d axis_angle_to_matrix(const Eigen::Vector3d& r);
/// Axis-angle vector of a rotation matrix, angle in [0, π].
Eigen::Vector3d matrix_to_axis_angle(const Eigen::Matrix3d& R);

/// The 17 global bone transforms B_k (file comment). Throws InvalidInput for a non-finite
/// posture, scale ≤ 0, or a non-zero rotation[0].
BoneTransforms bone_transforms(const Skeleton& skeleton, const Posture& posture);

/// Posed joint positions: joint j goes with the bone it ends (the hips with the root), 18 × 3.
Eigen::Matrix<double, kNumJoints, 3, Eigen::RowMajor> posed_joints(const Skeleton& skeleton,
                                                                   const BoneTransforms& bones);

/// Bone transforms plus what their derivatives need (precomputed once per posture).
///
/// Derivation: write q = B_k x for a rest point x on bone k, and P_i = B_i h_i the posed head of
/// bone i on the chain root..k. A left perturbation of R_i gives
///   ∂q/∂r_i = −[q − P_i]× · Q_parent(i) · J_l(r_i),
/// with Q_parent the global rotation of the parent (identity for the root) and J_l the left
/// Jacobian of SO(3); ∂q/∂s = (q − P_root)/s; ∂q/∂t = I. Bones off the chain contribute zero.
struct PostureDerivatives {
  BoneTransforms bones;                         ///< B_k, as bone_transforms gives them
  std::array<Eigen::Matrix3d, kNumBones> axis;  ///< Q_parent(i) · J_l(r_i), per bone
  std::array<Eigen::Vector3d, kNumBones> head;  ///< P_i, posed head of each bone
  double scale = 1.0;
};

PostureDerivatives bone_transforms_with_jacobian(const Skeleton& skeleton, const Posture& posture);

using PointJacobian = Eigen::Matrix<double, 3, kNumPostureParams>;

/// ∂(B_bone x)/∂(parameters) for a rest point x skinned rigidly to `bone` (3 × 55).
PointJacobian point_jacobian(const PostureDerivatives& d, int bone, const Eigen::Vector3d& x);

/// ∂v'/∂(parameters) of the linear-blend-skinned vertex v' = Σ_k w_k B_k v (paper §5.2), with
/// the weights of `vertex` in `weights` (#V × 17) and rest position v. Accumulates into `J`
/// (which it first zeroes).
void skinned_point_jacobian(const PostureDerivatives& d, const SkinWeights& weights,
                            Eigen::Index vertex, const Eigen::Vector3d& v, PointJacobian& J);

/// The left Jacobian of SO(3): exp([r + δ]×) ≈ exp([J_l(r) δ]×) exp([r]×).
Eigen::Matrix3d so3_left_jacobian(const Eigen::Vector3d& r);

}  // namespace bodyshape
