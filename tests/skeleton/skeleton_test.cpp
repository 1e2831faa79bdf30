#include "bodyshape/skeleton/skeleton.h"

#include <gtest/gtest.h>

#include <random>

#include "bodyshape/core/error.h"

namespace bodyshape {
namespace {

// A synthetic upright skeleton (metres), enough for tests that need no assets.
Skeleton toy_skeleton() {
  Skeleton s;
  auto set = [&](int j, double x, double y, double z) { s.joints.row(j) << x, y, z; };
  set(joint::kHips, 0, 1.0, 0);
  set(joint::kBack, 0, 1.2, -0.01);
  set(joint::kShoulders, 0, 1.45, 0);
  set(joint::kHead, 0, 1.75, 0.02);
  set(joint::kThighL, 0.1, 0.95, 0);
  set(joint::kKneeL, 0.12, 0.5, 0.01);
  set(joint::kAnkleL, 0.13, 0.08, -0.02);
  set(joint::kFootL, 0.15, 0.02, 0.15);
  set(joint::kShoulderL, 0.18, 1.42, 0);
  set(joint::kElbowL, 0.35, 1.2, -0.02);
  set(joint::kHandL, 0.5, 1.0, 0.03);
  for (int j : {joint::kThighL, joint::kKneeL, joint::kAnkleL, joint::kFootL, joint::kShoulderL,
                joint::kElbowL, joint::kHandL}) {
    s.joints.row(j + (j >= joint::kShoulderL ? 3 : 4)) = s.joints.row(j);
    s.joints(j + (j >= joint::kShoulderL ? 3 : 4), 0) *= -1;
  }
  return s;
}

Posture random_posture(std::mt19937_64& rng, double max_angle) {
  std::uniform_real_distribution<double> u(-1, 1);
  auto vec = [&](double s) -> Eigen::Vector3d {
    return Eigen::Vector3d(u(rng), u(rng), u(rng)) * s;
  };
  Posture p;
  p.root_rotation = vec(max_angle);
  p.scale = 1.0 + 0.2 * u(rng);
  p.translation = vec(0.5);
  for (int b = 1; b < kNumBones; ++b) p.rotation[b] = vec(max_angle);
  return p;
}

TEST(Skeleton, TablesAreDepthFirstAndConsistent) {
  EXPECT_EQ(kBoneParent[0], -1);
  for (int b = 1; b < kNumBones; ++b) {
    EXPECT_GE(kBoneParent[b], 0);
    EXPECT_LT(kBoneParent[b], b) << kBoneNames[b];  // parents precede children
    // Depth-first: a bone's parent is the nearest preceding bone that is one of its ancestors
    // or the previous bone itself.
    int a = b - 1;
    while (a >= 0 && a != kBoneParent[b]) a = kBoneParent[a];
    EXPECT_EQ(a, kBoneParent[b]) << kBoneNames[b];
  }
  // Every joint is the tail of exactly one bone, except the hips (head of the root).
  std::array<int, kNumJoints> tails{};
  for (int b = 0; b < kNumBones; ++b) ++tails[kBoneTo[b]];
  for (int j = 0; j < kNumJoints; ++j)
    EXPECT_EQ(tails[j], j == joint::kHips ? 0 : 1) << kJointNames[j];
  // A child's head is its parent's tail, except hip_l/r which start at the hips like the root.
  for (int b = 1; b < kNumBones; ++b) {
    if (b == bone::kHipL || b == bone::kHipR) {
      EXPECT_EQ(kBoneFrom[b], joint::kHips);
    } else {
      EXPECT_EQ(kBoneFrom[b], kBoneTo[kBoneParent[b]]) << kBoneNames[b];
    }
  }
  EXPECT_EQ(bone_index("forearm_l"), bone::kForearmL);
  EXPECT_EQ(joint_index("hand_r"), joint::kHandR);
  EXPECT_EQ(joint_index("nope"), -1);
}

TEST(Skeleton, VectorRoundTrip) {
  std::mt19937_64 rng(1);
  const Posture p = random_posture(rng, 1.0);
  const PostureVector v = to_vector(p);
  EXPECT_EQ(v.size(), 55);
  const Posture q = from_vector(v);
  EXPECT_EQ(to_vector(q), v);
  EXPECT_EQ(q.root_rotation, p.root_rotation);
  EXPECT_EQ(q.rotation[bone::kFootR], p.rotation[bone::kFootR]);
  EXPECT_TRUE(q.rotation[0].isZero(0));
}

TEST(Skeleton, IdentityPostureGivesIdentityTransforms) {
  const BoneTransforms B = bone_transforms(toy_skeleton(), identity_posture());
  ASSERT_EQ(B.size(), 17u);
  for (const auto& b : B)
    EXPECT_LE((b.matrix() - Eigen::Matrix4d::Identity()).cwiseAbs().maxCoeff(), 1e-15);
}

TEST(Skeleton, AxisAngleRoundTrip) {
  std::mt19937_64 rng(2);
  std::uniform_real_distribution<double> u(-1.7, 1.7);
  for (int i = 0; i < 100; ++i) {
    const Eigen::Vector3d r(u(rng), u(rng), u(rng));
    const Eigen::Matrix3d R = axis_angle_to_matrix(r);
    EXPECT_NEAR((R.transpose() * R - Eigen::Matrix3d::Identity()).norm(), 0, 1e-14);
    EXPECT_NEAR(R.determinant(), 1, 1e-14);
    if (r.norm() < 3.1) EXPECT_LE((matrix_to_axis_angle(R) - r).norm(), 1e-10);
  }
}

TEST(Skeleton, PosedJointsKeepBoneLengthsTimesScaleAndPivotAboutHeads) {
  const Skeleton s = toy_skeleton();
  std::mt19937_64 rng(3);
  const Posture p = random_posture(rng, 1.2);
  const BoneTransforms B = bone_transforms(s, p);
  const auto J = posed_joints(s, B);
  EXPECT_LE((J.row(joint::kHips) - (s.joints.row(joint::kHips) + p.translation.transpose())).norm(),
            1e-12);
  for (int b = 0; b < kNumBones; ++b) {
    const double rest = (s.joints.row(kBoneTo[b]) - s.joints.row(kBoneFrom[b])).norm();
    const double posed = (J.row(kBoneTo[b]) - J.row(kBoneFrom[b])).norm();
    EXPECT_NEAR(posed, p.scale * rest, 1e-12) << kBoneNames[b];
    // The head joint of a bone is moved by its own transform as by its parent's (continuity).
    if (b > 0) {
      const Eigen::Vector3d h = s.joints.row(kBoneFrom[b]).transpose();
      EXPECT_LE((B[b] * h - B[kBoneParent[b]] * h).norm(), 1e-12) << kBoneNames[b];
    }
  }
  // Rotating one bone moves exactly its subtree's joints.
  Posture q = identity_posture();
  q.rotation[bone::kShinL] = Eigen::Vector3d(0.7, 0, 0);
  const auto K = posed_joints(s, bone_transforms(s, q));
  for (int j = 0; j < kNumJoints; ++j) {
    const bool moves = j == joint::kAnkleL || j == joint::kFootL;
    EXPECT_EQ((K.row(j) - s.joints.row(j)).norm() > 1e-9, moves) << kJointNames[j];
  }
}

TEST(Skeleton, RejectsInvalidPostures) {
  const Skeleton s = toy_skeleton();
  Posture p;
  p.rotation[0] = Eigen::Vector3d(0.1, 0, 0);
  EXPECT_THROW(bone_transforms(s, p), InvalidInput);
  p = Posture{};
  p.scale = 0;
  EXPECT_THROW(bone_transforms(s, p), InvalidInput);
  p = Posture{};
  p.rotation[5](1) = std::nan("");
  EXPECT_THROW(bone_transforms(s, p), InvalidInput);
}

TEST(Skeleton, LeftJacobianMatchesFiniteDifferences) {
  std::mt19937_64 rng(4);
  std::uniform_real_distribution<double> u(-1.5, 1.5);
  for (const double s : {1.0, 1e-5, 0.0}) {
    const Eigen::Vector3d r = Eigen::Vector3d(u(rng), u(rng), u(rng)) * s;
    const Eigen::Matrix3d R = axis_angle_to_matrix(r);
    const Eigen::Matrix3d J = so3_left_jacobian(r);
    const double h = 1e-6;
    for (int c = 0; c < 3; ++c) {
      const Eigen::Vector3d e = Eigen::Vector3d::Unit(c) * h;
      // exp([r + δ]×) R⁻¹ ≈ exp([J δ]×): read its axis-angle.
      const Eigen::Matrix3d D =
          axis_angle_to_matrix(r + e) * R.transpose() - axis_angle_to_matrix(r - e) * R.transpose();
      const Eigen::Vector3d w(D(2, 1), D(0, 2), D(1, 0));  // skew part of 2h[Jδ]×
      EXPECT_LE((w / (2 * h) - J.col(c)).norm(), 1e-8) << "s=" << s;
    }
  }
}

TEST(Skeleton, PointJacobianMatchesFiniteDifferences) {
  const Skeleton s = toy_skeleton();
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(-0.3, 0.3);
  for (int trial = 0; trial < 3; ++trial) {
    const Posture p = random_posture(rng, trial == 0 ? 0.0 : 1.3);
    const PostureDerivatives d = bone_transforms_with_jacobian(s, p);
    const PostureVector v = to_vector(p);
    for (int b = 0; b < kNumBones; ++b) {
      const Eigen::Vector3d x =
          s.joints.row(kBoneTo[b]).transpose() + Eigen::Vector3d(u(rng), u(rng), u(rng));
      const PointJacobian J = point_jacobian(d, b, x);
      const double h = 1e-6;
      for (int k = 0; k < kNumPostureParams; ++k) {
        PostureVector vp = v, vm = v;
        vp(k) += h;
        vm(k) -= h;
        const Eigen::Vector3d fd = (bone_transforms(s, from_vector(vp))[b] * x -
                                    bone_transforms(s, from_vector(vm))[b] * x) /
                                   (2 * h);
        EXPECT_LE((fd - J.col(k)).norm(), 1e-7) << "bone " << kBoneNames[b] << " param " << k;
      }
    }
  }
}

TEST(Skeleton, SkinnedPointJacobianMatchesFiniteDifferences) {
  const Skeleton s = toy_skeleton();
  std::mt19937_64 rng(6);
  const Posture p = random_posture(rng, 1.0);
  // Three vertices blended over a chain and across the body.
  std::vector<Eigen::Triplet<double>> t = {{0, bone::kUpperarmL, 0.3}, {0, bone::kForearmL, 0.7},
                                           {1, bone::kLowerBack, 0.5}, {1, bone::kThighR, 0.25},
                                           {1, bone::kHead, 0.25},     {2, bone::kFootL, 1.0}};
  SkinWeights W(3, kNumBones);
  W.setFromTriplets(t.begin(), t.end());
  Vertices rest(3, 3);
  rest << 0.4, 1.1, 0.05, 0.02, 1.1, 0.1, 0.14, 0.03, 0.1;
  const PostureDerivatives d = bone_transforms_with_jacobian(s, p);
  const PostureVector v = to_vector(p);
  PointJacobian J;
  for (Eigen::Index i = 0; i < 3; ++i) {
    skinned_point_jacobian(d, W, i, rest.row(i).transpose(), J);
    const double h = 1e-6;
    for (int k = 0; k < kNumPostureParams; ++k) {
      PostureVector vp = v, vm = v;
      vp(k) += h;
      vm(k) -= h;
      const Vertices a = skin_vertices(rest, W, bone_transforms(s, from_vector(vp)));
      const Vertices b = skin_vertices(rest, W, bone_transforms(s, from_vector(vm)));
      const Eigen::Vector3d fd = (a.row(i) - b.row(i)).transpose() / (2 * h);
      EXPECT_LE((fd - J.col(k)).norm(), 1e-7) << "vertex " << i << " param " << k;
    }
  }
}

}  // namespace
}  // namespace bodyshape
