// The MakeHuman default skeleton (rigs/default.mhskel, 163 bones) with its skinning weights
// (rigs/default_weights.mhw), posing with it, and its collapse to the 17-bone skeleton of
// DESIGN §3.
//
// Units: the rig's joints are means of mesh vertices, so they come in whatever units the
// vertices are in (metres once base.obj is read with scale 0.1) and follow any shaped body.
//
// Rest frames (MakeHuman skeleton.py, Bone.build / getMatrix / get_normal): each bone has a
// local frame at its head with y = the unit bone direction (tail − head), x ≈ the normal of its
// "rotation plane" (three joints p1 p2 p3 named in the file's "planes": n = normalize((p3 − p2) ×
// (p2 − p1))), made orthonormal as z = normalize(n × y), x = y × z. Without a plane (or with a
// degenerate one) the normal is +Y, as in MakeHuman. There is no separate "roll" number in
// the file: the plane is the roll.
//
// Posing (MakeHuman skeleton.py, Skeleton.setPose + Bone.update): a pose gives per bone a
// rotation R_k in a world-aligned frame at the bone's head (that is what a BVH joint rotation
// is); MakeHuman conjugates it into the bone's local frame, matPose = F_kᵀ R_k F_k, and chains
// matPoseGlobal = parent · matRestRelative · matPose. Multiplying out, the skinning matrix of
// bone k is
//     B_k = B_parent(k) · T(h_k) · R_k · T(−h_k),    B_root = G · T(h_root) · R_root · T(−h_root)
// (G a global transform: the BVH root translation, or the 17-bone root transform), the same
// convention as the 17-bone Skeleton. A rotation given in the bone's own local frame (as a
// Blender pose bone has it) is R_k = F_k · R_local · F_kᵀ (local_to_world_rotation).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include "bodyshape/mesh/mesh.h"
#include "bodyshape/skeleton/skeleton.h"
#include "bodyshape/skeleton/skinning.h"

namespace bodyshape {

/// Per-joint or per-bone points, one row each.
using PointRows = Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>;

struct MakeHumanRig {
  std::vector<std::string> joint_names;          ///< as in the file's "joints"
  std::vector<std::vector<int>> joint_vertices;  ///< per joint, its vertex indices (mean = joint)
  /// Bones in depth-first order from the root, children in the order of the file (so parents
  /// precede children, and the order is that of the BVH files of the same skeleton).
  std::vector<std::string> bone_names;
  std::vector<int> parent;                ///< per bone; −1 for the root (bone 0)
  std::vector<int> head, tail;            ///< per bone, index into joint_names
  std::vector<std::array<int, 3>> plane;  ///< per bone, roll-plane joints; {−1,−1,−1} if none
  SkinWeights weights;                    ///< #V × #bones, rows sum to 1
  Eigen::Index num_vertices = 0;

  int num_bones() const { return static_cast<int>(bone_names.size()); }
  /// Index of a bone name; −1 if absent.
  int find_bone(std::string_view name) const;
};

/// Reads a .mhskel and its .mhw. `num_vertices` is the vertex count of the mesh the rig refers
/// to (19158 for base.obj). Weights are merged per (vertex, bone), normalised per vertex, and
/// vertices without any weight get weight 1 on the root (as MakeHuman's VertexBoneWeights
/// does). IOError naming the file for bad JSON, a missing field, an unknown parent / joint /
/// plane / bone name, a cyclic hierarchy, a vertex index out of range, or a weight that is not
/// finite and ≥ 0.
MakeHumanRig read_makehuman_rig(const std::filesystem::path& mhskel,
                                const std::filesystem::path& mhw, Eigen::Index num_vertices);

/// Positions of all joints of the rig for the given vertices (#joints × 3): each is the mean
/// of its vertex list. InvalidInput if V has fewer rows than the rig needs.
PointRows makehuman_joint_positions(const MakeHumanRig& rig, const Vertices& V);

/// The rest pose of the rig on one body.
struct MakeHumanRest {
  PointRows head, tail;                ///< #bones × 3
  std::vector<Eigen::Matrix3d> frame;  ///< per bone, columns x y z of its local rest frame
};
MakeHumanRest makehuman_rest(const MakeHumanRig& rig, const Vertices& V);

/// A pose of the MakeHuman skeleton (see the file comment).
struct MakeHumanPose {
  std::vector<Eigen::Matrix3d> rotation;  ///< per bone, world-aligned, about its head
  Eigen::Affine3d global = Eigen::Affine3d::Identity();  ///< G, applied on top of the root
};
MakeHumanPose makehuman_identity_pose(const MakeHumanRig& rig);

/// R_k = F_k · R_local · F_kᵀ: a rotation given in bone k's local rest frame, in world axes.
Eigen::Matrix3d local_to_world_rotation(const MakeHumanRest& rest, int bone,
                                        const Eigen::Matrix3d& local);

/// Skinning transforms B_k of all bones (file comment).
BoneTransforms makehuman_bone_transforms(const MakeHumanRig& rig, const MakeHumanRest& rest,
                                         const MakeHumanPose& pose);

/// Posed vertices: linear blend skinning of `V` with the rig's weights (rest from V itself).
Vertices pose_makehuman(const MakeHumanRig& rig, const Vertices& V, const MakeHumanPose& pose);

// ---- The collapse to the 17-bone skeleton (DESIGN §3). ----

/// Per MakeHuman bone, the 17-bone index of its nearest ancestor-or-self in DESIGN §3's list.
/// IOError-free: InvalidInput if a bone named in the list is missing from the rig.
std::vector<int> collapse_bone_map(const MakeHumanRig& rig);

/// The 17-bone rest skeleton of the body V: hips = head of spine05, back = head of spine03,
/// shoulders = head of neck01, head = tail of head, thigh = head of upperleg01, knee = head of
/// lowerleg01, ankle = head of foot, foot = tail of foot, shoulder = head of upperarm01,
/// elbow = head of lowerarm01, hand = head of wrist (.L for _l, .R for _r).
Skeleton makehuman_skeleton(const MakeHumanRig& rig, const Vertices& V);

/// #V × 17 weights: the sum of the mapped MakeHuman weights, renormalised per vertex.
SkinWeights collapse_weights(const MakeHumanRig& rig);

/// Per 17-bone, the first MakeHuman bone of its group: the bone a 17-bone rotation is applied
/// to when posing the full skeleton (root for lower_back; spine03, neck01, clavicle.L,
/// upperarm01.L, lowerarm01.L, pelvis.L, upperleg01.L, lowerleg01.L, foot.L and the .R ones).
std::array<int, kNumBones> collapse_first_bones(const MakeHumanRig& rig);

/// A MakeHuman pose reproducing a 17-bone posture: G = the 17-bone root transform
/// T(hips + t)·s·R_0·T(−hips), each bone's rotation on the first MakeHuman bone of its group,
/// identity elsewhere. Since rotations are world-aligned, every group then has the global
/// rotation of its 17-bone counterpart.
MakeHumanPose makehuman_pose_from_posture(const MakeHumanRig& rig, const Skeleton& skeleton,
                                          const Posture& posture);

}  // namespace bodyshape
