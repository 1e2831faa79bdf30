// Random 17-bone postures within anatomical joint limits (the "random joint angles within
// anatomical limits" postures of the training database, DESIGN §8), and a test that rejects
// postures that push a limb through the torso.
//
// Joint angles. Each bone k gets an anatomical frame F_k from the rest skeleton (columns):
//   e2 = the unit bone direction (twist axis),
//   e1 = the component of a reference axis orthogonal to e2 (flexion axis); the reference is
//        +X (lateral) for the spine, head, arms and legs and +Z (forward) for the clavicles and
//        the hip bones, which themselves point sideways,
//   e3 = e1 × e2 (abduction / lateral-bending axis).
// For bones of the right side the frame is the mirror image (x → −x) of the frame the same
// construction gives on the mirrored bone, so the same angles give the mirror-image rotation
// and one table of limits serves both sides. The bone's rotation relative to its parent
// (skeleton.h) is
//   R_k = F_k · R_1(flex) · R_3(abduct) · R_2(twist) · F_kᵀ      (R_i = rotation about e_i).
// Signs, checked on the MakeHuman A pose (arms down at ~45°, feet forward): for a bone pointing
// down (legs) positive flexion swings it backwards and positive abduction swings it inwards
// (adduction); for the spine and head positive flexion
// bends forward; for the arms positive flexion swings backwards, positive abduction lowers
// the arm toward the body, negative elbow flexion folds the forearm towards the upper arm; for the
// foot positive flexion is plantar flexion (toes down); for the clavicle positive flexion raises
// the shoulder.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <functional>
#include <random>
#include <vector>

#include "bodyshape/mesh/mesh.h"
#include "bodyshape/skeleton/skeleton.h"
#include "bodyshape/skeleton/skinning.h"

namespace bodyshape {

/// Limits of one bone, degrees: {min, max} of flexion (about e1), twist (e2), abduction (e3).
struct JointLimit {
  std::array<double, 2> flex{0, 0}, twist{0, 0}, abduct{0, 0};
};

/// Default anatomical limits (degrees) measured from the MakeHuman A pose, per bone:
///   lower_back: 0 (it is the root: its rotation is the global orientation, see root_yaw_deg)
///   upper_back: flex −10..25, twist ±15, lateral bend ±10            (spine: small)
///   head:       flex −20..30, twist ±40, lateral bend ±20            (neck: small)
///   clavicle:   elevation −10..30, twist ±5, protraction/retraction ±15
///   upperarm:   flex −100..40 (forward..backward), twist ±45, abduct −80..40 (up..down)
///   forearm:    elbow flexion −145..0, twist (pronation/supination) ±45, abduct ±5
///   hip:        ±5 on each axis (the pelvis bone; the hip joint is the thigh's)
///   thigh:      flex −110..20 (forward..backward), twist ±30, abduct −45..25 (out..in)
///   shin:       knee flexion 0..140, twist ±10, abduct ±2
///   foot:       flex −20..50 (dorsal..plantar), twist (inversion/eversion) ±20, abduct ±15
std::array<JointLimit, kNumBones> default_joint_limits();

/// Anatomical frames F_k of the skeleton (file comment); right-side frames are improper.
std::array<Eigen::Matrix3d, kNumBones> joint_frames(const Skeleton& skeleton);

/// R = F · R_1(flex) · R_3(abduct) · R_2(twist) · Fᵀ from (flex, twist, abduct) in degrees.
Eigen::Matrix3d joint_rotation(const Eigen::Matrix3d& frame, const Eigen::Vector3d& angles_deg);
/// The inverse: (flex, twist, abduct) in degrees with |abduct| ≤ 90.
Eigen::Vector3d joint_angles(const Eigen::Matrix3d& frame, const Eigen::Matrix3d& R);

struct PostureSamplingOptions {
  std::array<JointLimit, kNumBones> limits = default_joint_limits();
  /// Each angle is drawn uniformly from its range scaled about the rest angle 0 by this
  /// factor (1 = the full anatomical range; smaller gives milder postures).
  double range_fraction = 1.0;
  /// Global rotation about the vertical: uniform in ±root_yaw_deg (0 = facing +Z).
  double root_yaw_deg = 0.0;
};

/// A random posture: scale 1, translation 0, root rotation a yaw, each other bone's angles
/// uniform within its (scaled) limits. Deterministic for the state of `rng`.
Posture sample_posture(const Skeleton& skeleton, std::mt19937_64& rng,
                       const PostureSamplingOptions& options = {});

/// How far a bone's rotation r (axis-angle relative to its parent, skeleton.h) lies outside
/// `limit`: per angle (flex, twist, abduct), the radians beyond its range (0 inside), and with
/// `jacobian` its 3 × 3 derivative with respect to r (central differences).
struct LimitExcess {
  Eigen::Vector3d excess = Eigen::Vector3d::Zero();
  Eigen::Matrix3d jacobian = Eigen::Matrix3d::Zero();
};
LimitExcess limit_excess(const Eigen::Matrix3d& frame, const JointLimit& limit,
                         const Eigen::Vector3d& r, bool jacobian);

/// True if every bone's rotation decomposes into angles within `limits` (± tolerance_deg).
bool within_limits(const Skeleton& skeleton, const Posture& posture,
                   const std::array<JointLimit, kNumBones>& limits, double tolerance_deg = 1e-6);

/// "No limb through the torso". Precomputes, on the rest body (a closed mesh, e.g. the body
/// group of base.obj), the torso surface (faces whose three vertices have their dominant
/// collapsed bone in lower_back, upper_back, head, hip_l, hip_r) and a deterministic sample of
/// limb vertices (dominant bone in the upper arms, forearms, thighs, shins, feet, with less
/// than 5 % torso weight, and clearly outside the rest torso: winding number < 0.1). A posed
/// body penetrates when a sampled limb vertex has generalised winding number (Jacobson et al.
/// 2013, which is robust to the open sockets of the torso surface) > `threshold` with respect
/// to the posed torso surface, evaluated with the far-field (dipole) approximation of Barill et
/// al. 2018 for distant clusters of torso faces and exactly for near ones. Hand-written: no Debian
/// package computes winding numbers of an open mesh (Embree's ray parity needs a closed surface).
struct PenetrationOptions {
  double threshold = 0.5;  ///< winding number counted as inside
  int max_samples = 1500;  ///< limb vertices tested (evenly strided)
};

class TorsoPenetrationCheck {
 public:
  /// `rest` and `faces`: the closed rest body; `weights`: its #V × 17 collapsed weights.
  TorsoPenetrationCheck(const Vertices& rest, const Faces& faces, const SkinWeights& weights,
                        const PenetrationOptions& options = {});
  /// Number of sampled limb vertices inside the posed torso (0 = no penetration). `posed` has
  /// the rows of `rest` (same topology).
  int count_inside(const Vertices& posed) const;
  bool penetrates(const Vertices& posed) const { return count_inside(posed) > 0; }
  /// Winding number of each sample (in samples() order) w.r.t. the posed torso surface.
  std::vector<double> sample_winding_numbers(const Vertices& posed) const;
  const std::vector<int>& samples() const { return samples_; }
  const Faces& torso_faces() const { return torso_; }

 private:
  Faces torso_;                     ///< sorted by cluster
  std::vector<int> cluster_begin_;  ///< cluster c is torso_ rows [begin[c], begin[c + 1])
  std::vector<int> samples_;
  PenetrationOptions options_;
};

/// Generalised winding number of point p with respect to the triangles F over V (sum of
/// signed solid angles / 4π; 1 inside a closed outward-oriented surface, 0 outside).
double winding_number(const Vertices& V, const Faces& F, const Eigen::Vector3d& p);

struct PostureSampleResult {
  Posture posture;
  int attempts = 0;       ///< postures drawn, including the accepted one
  bool accepted = false;  ///< false if every attempt penetrated (posture = the last one drawn)
};

/// Draws postures until `pose(posture)` (e.g. 17-bone LBS or the full MakeHuman skeleton)
/// gives a body without torso penetration, at most `max_attempts` times.
PostureSampleResult sample_posture_without_penetration(
    const Skeleton& skeleton, const TorsoPenetrationCheck& check,
    const std::function<Vertices(const Posture&)>& pose, std::mt19937_64& rng,
    const PostureSamplingOptions& options = {}, int max_attempts = 50);

}  // namespace bodyshape
