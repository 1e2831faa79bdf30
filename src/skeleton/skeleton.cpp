#include "bodyshape/skeleton/skeleton.h"

#include <cmath>
#include <string>

#include "bodyshape/core/error.h"

namespace bodyshape {

const std::array<std::string_view, kNumJoints> kJointNames = {
    "hips",       "back",    "shoulders", "head",       "thigh_l", "knee_l",
    "ankle_l",    "foot_l",  "thigh_r",   "knee_r",     "ankle_r", "foot_r",
    "shoulder_l", "elbow_l", "hand_l",    "shoulder_r", "elbow_r", "hand_r"};

const std::array<std::string_view, kNumBones> kBoneNames = {
    "lower_back", "upper_back", "head",      "clavicle_l", "upperarm_l", "forearm_l",
    "clavicle_r", "upperarm_r", "forearm_r", "hip_l",      "thigh_l",    "shin_l",
    "foot_l",     "hip_r",      "thigh_r",   "shin_r",     "foot_r"};

// DESIGN §3 table.
const std::array<int, kNumBones> kBoneParent = {
    -1,                // lower_back (root)
    bone::kLowerBack,  // upper_back
    bone::kUpperBack,  // head
    bone::kUpperBack,
    bone::kClavicleL,
    bone::kUpperarmL,  // left arm
    bone::kUpperBack,
    bone::kClavicleR,
    bone::kUpperarmR,  // right arm
    bone::kLowerBack,
    bone::kHipL,
    bone::kThighL,
    bone::kShinL,  // left leg
    bone::kLowerBack,
    bone::kHipR,
    bone::kThighR,
    bone::kShinR,  // right leg
};

const std::array<int, kNumBones> kBoneFrom = {
    joint::kHips,   joint::kBack,      joint::kShoulders, joint::kShoulders, joint::kShoulderL,
    joint::kElbowL, joint::kShoulders, joint::kShoulderR, joint::kElbowR,    joint::kHips,
    joint::kThighL, joint::kKneeL,     joint::kAnkleL,    joint::kHips,      joint::kThighR,
    joint::kKneeR,  joint::kAnkleR};

const std::array<int, kNumBones> kBoneTo = {
    joint::kBack,   joint::kShoulders, joint::kHead,   joint::kShoulderL, joint::kElbowL,
    joint::kHandL,  joint::kShoulderR, joint::kElbowR, joint::kHandR,     joint::kThighL,
    joint::kKneeL,  joint::kAnkleL,    joint::kFootL,  joint::kThighR,    joint::kKneeR,
    joint::kAnkleR, joint::kFootR};

int joint_index(std::string_view name) {
  for (int j = 0; j < kNumJoints; ++j) {
    if (kJointNames[j] == name) return j;
  }
  return -1;
}

int bone_index(std::string_view name) {
  for (int b = 0; b < kNumBones; ++b) {
    if (kBoneNames[b] == name) return b;
  }
  return -1;
}

Posture identity_posture() {
  return Posture{};
}

PostureVector to_vector(const Posture& posture) {
  PostureVector p;
  p.segment<3>(0) = posture.root_rotation;
  p(kScaleParam) = posture.scale;
  p.segment<3>(kTranslationParam) = posture.translation;
  for (int b = 1; b < kNumBones; ++b) p.segment<3>(rotation_param_index(b)) = posture.rotation[b];
  return p;
}

Posture from_vector(const PostureVector& params) {
  Posture posture;
  posture.root_rotation = params.segment<3>(0);
  posture.scale = params(kScaleParam);
  posture.translation = params.segment<3>(kTranslationParam);
  for (int b = 1; b < kNumBones; ++b)
    posture.rotation[b] = params.segment<3>(rotation_param_index(b));
  return posture;
}

Eigen::Matrix3d axis_angle_to_matrix(const Eigen::Vector3d& r) {
  const double angle = r.norm();
  if (angle == 0.0) return Eigen::Matrix3d::Identity();
  // Eigen's AngleAxis is Rodrigues' formula, accurate for small angles too once the axis is unit.
  return Eigen::AngleAxisd(angle, r / angle).toRotationMatrix();
}

Eigen::Vector3d matrix_to_axis_angle(const Eigen::Matrix3d& R) {
  const Eigen::AngleAxisd aa(R);
  return aa.angle() * aa.axis();
}

Eigen::Matrix3d so3_left_jacobian(const Eigen::Vector3d& r) {
  // J_l(r) = I + (1 − cos φ)/φ² [r]× + (φ − sin φ)/φ³ [r]×², φ = |r|; Taylor series near 0
  // (the closed-form coefficients lose all precision there).
  const double phi2 = r.squaredNorm();
  Eigen::Matrix3d K;
  K << 0, -r.z(), r.y(), r.z(), 0, -r.x(), -r.y(), r.x(), 0;
  double a, b;
  if (phi2 < 1e-8) {
    a = 0.5 - phi2 / 24.0;
    b = 1.0 / 6.0 - phi2 / 120.0;
  } else {
    const double phi = std::sqrt(phi2);
    a = (1.0 - std::cos(phi)) / phi2;
    b = (phi - std::sin(phi)) / (phi2 * phi);
  }
  return Eigen::Matrix3d::Identity() + a * K + b * K * K;
}

namespace {

void validate(const Posture& posture) {
  auto finite = [](const Eigen::Vector3d& v) { return v.allFinite(); };
  if (!finite(posture.root_rotation) || !finite(posture.translation) ||
      !std::isfinite(posture.scale)) {
    throw InvalidInput("Posture: non-finite root rotation, scale or translation");
  }
  if (!(posture.scale > 0.0)) {
    throw InvalidInput("Posture: scale must be > 0, got " + std::to_string(posture.scale));
  }
  if (!posture.rotation[0].isZero(0.0)) {
    throw InvalidInput(
        "Posture: rotation[0] must be zero (the root's rotation is Posture::root_rotation)");
  }
  for (int b = 1; b < kNumBones; ++b) {
    if (!finite(posture.rotation[b])) {
      throw InvalidInput("Posture: non-finite rotation of bone " + std::string(kBoneNames[b]));
    }
  }
}

}  // namespace

BoneTransforms bone_transforms(const Skeleton& skeleton, const Posture& posture) {
  return bone_transforms_with_jacobian(skeleton, posture).bones;
}

PostureDerivatives bone_transforms_with_jacobian(const Skeleton& skeleton, const Posture& posture) {
  validate(posture);
  PostureDerivatives d;
  d.bones.resize(kNumBones);
  d.scale = posture.scale;
  const Eigen::Vector3d hips = skeleton.joints.row(joint::kHips).transpose();
  // Global rotation Q_k (without the scale) of each bone, for the Jacobian's axes.
  std::array<Eigen::Matrix3d, kNumBones> Q;
  for (int b = 0; b < kNumBones; ++b) {
    const Eigen::Vector3d& r = b == 0 ? posture.root_rotation : posture.rotation[b];
    const Eigen::Matrix3d R = axis_angle_to_matrix(r);
    const Eigen::Vector3d h = skeleton.joints.row(kBoneFrom[b]).transpose();
    Eigen::Affine3d local = Eigen::Affine3d::Identity();
    if (b == 0) {
      // B_root = T(hips + t) · s · R_0 · T(−hips)
      local.linear() = posture.scale * R;
      local.translation() = hips + posture.translation - posture.scale * (R * hips);
      d.bones[0] = local;
      Q[0] = R;
      d.axis[0] = so3_left_jacobian(r);
      d.head[0] = hips + posture.translation;
    } else {
      // B_k = B_parent · T(h_k) · R_k · T(−h_k)
      local.linear() = R;
      local.translation() = h - R * h;
      const int p = kBoneParent[b];
      d.bones[b] = d.bones[p] * local;
      Q[b] = Q[p] * R;
      d.axis[b] = Q[p] * so3_left_jacobian(r);
      d.head[b] = d.bones[p] * h;
    }
  }
  return d;
}

Eigen::Matrix<double, kNumJoints, 3, Eigen::RowMajor> posed_joints(const Skeleton& skeleton,
                                                                   const BoneTransforms& bones) {
  if (bones.size() != static_cast<size_t>(kNumBones)) {
    throw InvalidInput("posed_joints: expected 17 bone transforms, got " +
                       std::to_string(bones.size()));
  }
  Eigen::Matrix<double, kNumJoints, 3, Eigen::RowMajor> out;
  out.row(joint::kHips) = (bones[0] * skeleton.joints.row(joint::kHips).transpose()).transpose();
  for (int b = 0; b < kNumBones; ++b) {
    out.row(kBoneTo[b]) = (bones[b] * skeleton.joints.row(kBoneTo[b]).transpose()).transpose();
  }
  return out;
}

namespace {

// Adds w · ∂(B_bone x)/∂p to J, where q = B_bone x is the posed point.
void add_point_jacobian(const PostureDerivatives& d, int b, const Eigen::Vector3d& q, double w,
                        PointJacobian& J) {
  J.block<3, 3>(0, kTranslationParam) += w * Eigen::Matrix3d::Identity();
  J.col(kScaleParam) += w * (q - d.head[0]) / d.scale;
  for (int i = b; i >= 0; i = kBoneParent[i]) {
    const Eigen::Vector3d u = q - d.head[i];
    // −[u]× A = columns u × ... : −u × a_c for each column a_c of A.
    Eigen::Matrix3d cross;
    for (int c = 0; c < 3; ++c) cross.col(c) = -u.cross(d.axis[i].col(c));
    J.block<3, 3>(0, rotation_param_index(i)) += w * cross;
  }
}

}  // namespace

PointJacobian point_jacobian(const PostureDerivatives& d, int bone, const Eigen::Vector3d& x) {
  if (bone < 0 || bone >= kNumBones) {
    throw InvalidInput("point_jacobian: bone index " + std::to_string(bone) + " out of range");
  }
  PointJacobian J = PointJacobian::Zero();
  add_point_jacobian(d, bone, d.bones[bone] * x, 1.0, J);
  return J;
}

void skinned_point_jacobian(const PostureDerivatives& d, const SkinWeights& weights,
                            Eigen::Index vertex, const Eigen::Vector3d& v, PointJacobian& J) {
  if (weights.cols() != kNumBones || vertex < 0 || vertex >= weights.rows()) {
    throw InvalidInput("skinned_point_jacobian: need #V × 17 weights and a vertex in range");
  }
  J.setZero();
  for (SkinWeights::InnerIterator it(weights, vertex); it; ++it) {
    const int b = static_cast<int>(it.col());
    add_point_jacobian(d, b, d.bones[b] * v, it.value(), J);
  }
}

}  // namespace bodyshape
