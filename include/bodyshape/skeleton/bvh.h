// BVH motion files: a reader and writer of the format (HIERARCHY / MOTION), posing the MakeHuman
// skeleton with a frame of a MakeHuman pose file, and writing / reading a motion of 17-bone
// Postures (the motion.bvh of the fitting output, opened in Blender).
//
// Format semantics used here (Biovision BVH as Blender reads and writes it):
//  - A joint's rest frame is world-aligned, at the sum of the OFFSETs from the root.
//  - Rotation channels are in degrees; a joint's rotation is the product of the elementary
//    rotations in the order the CHANNELS line lists them, R = R_c1 · R_c2 · R_c3 (so
//    "Zrotation Xrotation Yrotation" is Rz·Rx·Ry, applied to a column vector Y first).
//  - Posing: global G_j = G_parent · T(offset_j) · R_j, the same convention as the 17-bone
//    Skeleton (skeleton.h).
//  - Position channels: the value is returned as read (bvh_position); what it means is up to
//    the caller: Blender treats the root's as the absolute position (write_posture_bvh writes it
//    so), MakeHuman's pose files (poses/*.bvh) add them to the rest position (and carry zeros on
//    every non-root joint).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "bodyshape/skeleton/makehuman_rig.h"
#include "bodyshape/skeleton/skeleton.h"

namespace bodyshape {

enum class BvhChannel { kXposition, kYposition, kZposition, kXrotation, kYrotation, kZrotation };

struct BvhJoint {
  std::string name;
  int parent = -1;                                   ///< index into BvhMotion::joints, −1 root
  Eigen::Vector3d offset = Eigen::Vector3d::Zero();  ///< from the parent, file units
  std::vector<BvhChannel> channels;                  ///< in file order
  std::optional<Eigen::Vector3d> end_site;           ///< "End Site" OFFSET, if any
  int first_channel = 0;                             ///< column in BvhMotion::frames of channels[0]
};

struct BvhMotion {
  std::vector<BvhJoint> joints;    ///< in file (depth-first) order; parents precede children
  double frame_time = 1.0 / 30.0;  ///< seconds
  Eigen::MatrixXd frames;          ///< #frames × #channels, values as in the file (degrees)

  int num_frames() const { return static_cast<int>(frames.rows()); }
  int num_channels() const;
  int find_joint(const std::string& name) const;  ///< −1 if absent
  /// Rest position of every joint (sum of offsets), #joints × 3, file units.
  PointRows rest_positions() const;
};

/// Reads a BVH file. IOError naming the file and line for: a missing keyword, a bad number,
/// an unknown channel name or a channel count that does not match, a duplicate joint name,
/// unbalanced braces, a wrong frame count / frame time, a frame line with the wrong number of
/// values, non-finite values.
BvhMotion read_bvh(const std::filesystem::path& path);

/// Writes a BVH file (atomically, through write_file_atomic), 6 decimals for offsets and
/// 9 significant digits for channel values.
void write_bvh(const std::filesystem::path& path, const BvhMotion& motion);

/// Rotation of `joint` at `frame` from its rotation channels (identity if it has none).
Eigen::Matrix3d bvh_rotation(const BvhMotion& motion, int frame, int joint);
/// Values of the position channels of `joint` at `frame` (zero for missing ones), file units.
Eigen::Vector3d bvh_position(const BvhMotion& motion, int frame, int joint);

/// Euler angles (degrees) for the rotation channels `order` (3 distinct axes, file order) with
/// R = R_c1 · R_c2 · R_c3; the inverse of what bvh_rotation composes.
Eigen::Vector3d rotation_to_bvh_euler(const Eigen::Matrix3d& R,
                                      const std::vector<BvhChannel>& order);

// ---- MakeHuman pose files on the MakeHuman skeleton. ----

enum class BvhUpAxis { kAuto, kY, kZ };

struct BvhPoseOptions {
  int frame = 0;
  /// kAuto: Z-up when the rest skeleton's extent along Z exceeds its extent along Y (the
  /// MakeHuman pose files are Z-up, in decimetres). Z-up data is turned to Y-up by
  /// (x, y, z) → (x, z, −y), rotations conjugated by the same matrix.
  BvhUpAxis up_axis = BvhUpAxis::kAuto;
  /// Retarget to the body's rest pose: the pose files were made on rest skeletons whose bone
  /// directions differ from a given body's by a few degrees, and a BVH rotation is about a
  /// world-aligned frame, so applying it verbatim (what MakeHuman itself does) points each
  /// bone off by that rest difference. With this on, each bone's global rotation is G_k·A_k
  /// with A_k the smallest rotation taking the body's rest bone direction onto the BVH's rest
  /// bone direction, so every posed bone points exactly where the BVH's posed bone points.
  bool retarget_rest_directions = true;
  /// Add the root's position channels (MakeHuman semantics: relative to the rest position,
  /// scaled by the ratio of the body's to the file's upperleg02.L length, as MakeHuman's pose
  /// library does). Off: the root's head stays in place.
  bool apply_root_translation = false;
};

/// The MakeHuman pose of one BVH frame for the rig on the body whose rest is `rest`. Joints are
/// matched to bones by name; bones absent from the BVH keep their parent's global rotation,
/// BVH joints absent from the rig are ignored. InvalidInput for a frame out of range or a BVH
/// without any joint of the rig.
MakeHumanPose makehuman_pose_from_bvh(const BvhMotion& motion, const MakeHumanRig& rig,
                                      const MakeHumanRest& rest,
                                      const BvhPoseOptions& options = {});

// ---- Motions of 17-bone Postures. ----

/// The BVH of a motion of the 17-bone skeleton: one joint per bone at its head joint, named as
/// the bone ("lower_back", ...), End Sites at the leaf bones' tails; the root with channels
/// "Xposition Yposition Zposition Zrotation Xrotation Yrotation" (its position channels = the
/// posed hips, absolute, as Blender reads them), the others "Zrotation Xrotation Yrotation";
/// metres, Y up, degrees. BVH has no scale channel: the offsets are the rest skeleton scaled
/// about the hips by the mean of the postures' scales (exact when all are equal).
BvhMotion posture_motion_to_bvh(const Skeleton& skeleton, const std::vector<Posture>& postures,
                                double frame_time = 1.0 / 30.0);

/// write_bvh(path, posture_motion_to_bvh(...)).
void write_posture_bvh(const std::filesystem::path& path, const Skeleton& skeleton,
                       const std::vector<Posture>& postures, double frame_time = 1.0 / 30.0);

/// Reads back what posture_motion_to_bvh wrote: the rest skeleton (from the offsets and End
/// Sites) and one Posture per frame (scale 1). IOError if the joints are not the 17 bones in
/// order with the expected channels.
std::vector<Posture> postures_from_bvh(const BvhMotion& motion, Skeleton* skeleton = nullptr,
                                       const std::string& path_for_errors = "BVH");

}  // namespace bodyshape
