#include "bodyshape/skeleton/posture_sampling.h"

#include <gtest/gtest.h>

#include <iostream>
#include <numbers>
#include <random>

#include "bodyshape/core/error.h"
#include "makehuman_fixture.h"

namespace bodyshape {
namespace {

using testing::makehuman_data;

TEST(PostureSampling, JointAnglesInvertJointRotation) {
  const auto F = joint_frames(makehuman_data().skeleton);
  std::mt19937_64 rng(21);
  std::uniform_real_distribution<double> u(-170, 170), m(-85, 85);
  for (int b = 1; b < kNumBones; ++b) {
    EXPECT_LE((F[b].transpose() * F[b] - Eigen::Matrix3d::Identity()).norm(), 1e-12);
    for (int i = 0; i < 20; ++i) {
      const Eigen::Vector3d a(u(rng), u(rng), m(rng));
      const Eigen::Matrix3d R = joint_rotation(F[b], a);
      EXPECT_NEAR(R.determinant(), 1.0, 1e-12);
      EXPECT_LE((joint_angles(F[b], R) - a).norm(), 1e-8) << kBoneNames[b];
    }
  }
}

TEST(PostureSampling, RightSideMirrorsLeftSide) {
  const Skeleton& s = makehuman_data().skeleton;
  const auto F = joint_frames(s);
  const Eigen::Matrix3d M = Eigen::Vector3d(-1, 1, 1).asDiagonal();
  const std::pair<int, int> pairs[] = {
      {bone::kClavicleL, bone::kClavicleR}, {bone::kUpperarmL, bone::kUpperarmR},
      {bone::kForearmL, bone::kForearmR},   {bone::kHipL, bone::kHipR},
      {bone::kThighL, bone::kThighR},       {bone::kShinL, bone::kShinR},
      {bone::kFootL, bone::kFootR}};
  const Eigen::Vector3d a(30, -20, 15);
  for (auto [l, r] : pairs) {
    EXPECT_LE((M * joint_rotation(F[l], a) * M - joint_rotation(F[r], a)).norm(), 1e-6)
        << kBoneNames[l];
  }
}

// The documented signs, checked on the posed joints of the MakeHuman skeleton.
TEST(PostureSampling, AngleSignsMeanWhatTheHeaderSays) {
  const Skeleton& s = makehuman_data().skeleton;
  const auto F = joint_frames(s);
  auto posed = [&](int b, const Eigen::Vector3d& a) {
    Posture p;
    p.rotation[b] = matrix_to_axis_angle(joint_rotation(F[b], a));
    return posed_joints(s, bone_transforms(s, p));
  };
  const auto& J = s.joints;
  // Knee flexion (positive) takes the ankle backwards (−Z); hip flexion (negative) the knee
  // forwards.
  EXPECT_LT(posed(bone::kShinL, {90, 0, 0})(joint::kAnkleL, 2), J(joint::kAnkleL, 2) - 0.2);
  EXPECT_LT(posed(bone::kShinR, {90, 0, 0})(joint::kAnkleR, 2), J(joint::kAnkleR, 2) - 0.2);
  EXPECT_GT(posed(bone::kThighL, {-90, 0, 0})(joint::kKneeL, 2), J(joint::kKneeL, 2) + 0.2);
  // Thigh abduction (negative) takes the knee outwards on both sides, adduction inwards.
  EXPECT_GT(posed(bone::kThighL, {0, 0, -40})(joint::kKneeL, 0), J(joint::kKneeL, 0) + 0.1);
  EXPECT_LT(posed(bone::kThighR, {0, 0, -40})(joint::kKneeR, 0), J(joint::kKneeR, 0) - 0.1);
  EXPECT_LT(posed(bone::kThighL, {0, 0, 20})(joint::kKneeL, 0), J(joint::kKneeL, 0) - 0.05);
  // Elbow flexion (negative) folds the hand towards the shoulder; arm abduction (negative)
  // raises the elbow.
  for (auto [fa, hand, sh] : {std::tuple{bone::kForearmL, joint::kHandL, joint::kShoulderL},
                              std::tuple{bone::kForearmR, joint::kHandR, joint::kShoulderR}}) {
    const double rest = (J.row(hand) - J.row(sh)).norm();
    EXPECT_LT((posed(fa, {-90, 0, 0}).row(hand) - J.row(sh)).norm(), rest - 0.1);
    EXPECT_GT((posed(fa, {20, 0, 0}).row(hand) - J.row(sh)).norm(), rest);  // hyperextension
  }
  EXPECT_GT(posed(bone::kUpperarmL, {0, 0, -60})(joint::kElbowL, 1), J(joint::kElbowL, 1) + 0.1);
  EXPECT_GT(posed(bone::kUpperarmR, {0, 0, -60})(joint::kElbowR, 1), J(joint::kElbowR, 1) + 0.1);
  // Spine flexion (positive) bends forward; plantar flexion (positive) takes the toes down.
  EXPECT_GT(posed(bone::kUpperBack, {25, 0, 0})(joint::kHead, 2), J(joint::kHead, 2) + 0.05);
  EXPECT_LT(posed(bone::kFootL, {40, 0, 0})(joint::kFootL, 1), J(joint::kFootL, 1) - 0.03);
  // Clavicle elevation (positive) raises the shoulder on both sides.
  EXPECT_GT(posed(bone::kClavicleL, {25, 0, 0})(joint::kShoulderL, 1),
            J(joint::kShoulderL, 1) + 0.03);
  EXPECT_GT(posed(bone::kClavicleR, {25, 0, 0})(joint::kShoulderR, 1),
            J(joint::kShoulderR, 1) + 0.03);
}

TEST(PostureSampling, RandomPosturesAreWithinLimitsAndDeterministic) {
  const Skeleton& s = makehuman_data().skeleton;
  const auto limits = default_joint_limits();
  std::mt19937_64 a(5), b(5), c(6);
  double widest = 0;
  for (int i = 0; i < 200; ++i) {
    const Posture p = sample_posture(s, a);
    EXPECT_TRUE(within_limits(s, p, limits));
    EXPECT_EQ(to_vector(p), to_vector(sample_posture(s, b)));  // same seed, same posture
    EXPECT_NE(to_vector(p), to_vector(sample_posture(s, c)));
    EXPECT_TRUE(p.root_rotation.isZero(0));
    widest = std::max(widest, p.rotation[bone::kShinL].norm());
  }
  EXPECT_GT(widest, 100 * std::numbers::pi / 180);  // the knee range is actually used
  // Narrowed ranges stay within the narrowed limits; tighter limits reject full-range postures.
  PostureSamplingOptions half;
  half.range_fraction = 0.5;
  auto narrow = limits;
  for (auto& l : narrow) {
    for (auto* r : {&l.flex, &l.twist, &l.abduct}) (*r) = {0.5 * (*r)[0], 0.5 * (*r)[1]};
  }
  int rejected = 0;
  for (int i = 0; i < 50; ++i) {
    EXPECT_TRUE(within_limits(s, sample_posture(s, a, half), narrow));
    rejected += !within_limits(s, sample_posture(s, a), narrow);
  }
  EXPECT_GT(rejected, 40);
  // A knee bent the wrong way is out of limits.
  Posture bad;
  bad.rotation[bone::kShinL] =
      matrix_to_axis_angle(joint_rotation(joint_frames(s)[bone::kShinL], {-30, 0, 0}));
  EXPECT_FALSE(within_limits(s, bad, limits));
}

TEST(PostureSampling, LimitExcessIsTheRadiansBeyondEachRangeWithItsDerivative) {
  const auto F = joint_frames(makehuman_data().skeleton);
  const auto limits = default_joint_limits();
  constexpr double kDeg = std::numbers::pi / 180;
  // The left forearm: flexion −145..0, twist ±45, abduction ±5 (degrees).
  const auto b = size_t(bone::kForearmL);
  const auto rot = [&](double flex, double twist, double abduct) {
    return matrix_to_axis_angle(joint_rotation(F[b], {flex, twist, abduct}));
  };
  EXPECT_TRUE(limit_excess(F[b], limits[b], rot(-90, 20, 3), true).excess.isZero());
  EXPECT_TRUE(limit_excess(F[b], limits[b], rot(-90, 20, 3), true).jacobian.isZero());
  // 20° hyperextended, 30° over-pronated, 7° under the abduction range.
  const LimitExcess e = limit_excess(F[b], limits[b], rot(20, 75, -12), true);
  EXPECT_NEAR(e.excess(0), 20 * kDeg, 1e-9);
  EXPECT_NEAR(e.excess(1), 30 * kDeg, 1e-9);
  EXPECT_NEAR(e.excess(2), -7 * kDeg, 1e-9);
  // The Jacobian against differences of a wider step.
  const Eigen::Vector3d r = rot(20, 75, -12);
  for (int k = 0; k < 3; ++k) {
    Eigen::Vector3d rp = r, rm = r;
    rp(k) += 1e-4;
    rm(k) -= 1e-4;
    const Eigen::Vector3d d = (limit_excess(F[b], limits[b], rp, false).excess -
                               limit_excess(F[b], limits[b], rm, false).excess) /
                              2e-4;
    EXPECT_LT((d - e.jacobian.col(k)).norm(), 1e-5) << "column " << k;
  }
}

TEST(PostureSampling, TorsoPenetrationCheck) {
  const auto& d = makehuman_data();
  const TorsoPenetrationCheck check(d.V, d.body_faces, d.weights17);
  EXPECT_GT(check.samples().size(), 1000u);
  EXPECT_GT(check.torso_faces().rows(), 5000);
  EXPECT_EQ(check.count_inside(d.V), 0);  // the rest pose is clean
  // Swing the left upper arm so it points at the chest: the arm goes through the torso.
  const Skeleton& s = d.skeleton;
  const Eigen::Vector3d shoulder = s.joints.row(joint::kShoulderL).transpose();
  const Eigen::Vector3d elbow = s.joints.row(joint::kElbowL).transpose();
  const Eigen::Vector3d chest(0.0, shoulder.y() - 0.15, s.joints(joint::kBack, 2));
  Posture p;
  p.rotation[bone::kUpperarmL] = matrix_to_axis_angle(
      Eigen::Quaterniond::FromTwoVectors(elbow - shoulder, chest - shoulder).toRotationMatrix());
  const Vertices through = skin_vertices(d.V, d.weights17, bone_transforms(s, p));
  const int inside = check.count_inside(through);
  std::cout << "[ measured ] arm through the chest: " << inside << " of " << check.samples().size()
            << " limb samples inside the torso\n";
  EXPECT_GT(inside, 10);
  // The clustered (far-field) winding numbers match the exact sum over the torso faces.
  const std::vector<double> fast = check.sample_winding_numbers(through);
  double worst = 0, worst_culled = 0;
  for (size_t i = 0; i < fast.size(); i += 7) {
    const double exact =
        winding_number(through, check.torso_faces(), through.row(check.samples()[i]).transpose());
    if (fast[i] == 0.0) {  // culled by the bounding box: outside, at least not near inside
      worst_culled = std::max(worst_culled, exact);
    } else {
      worst = std::max(worst, std::abs(fast[i] - exact));
    }
  }
  std::cout << "[ measured ] fast vs exact winding number: worst difference " << worst
            << ", largest exact value of a box-culled sample " << worst_culled << "\n";
  EXPECT_LT(worst, 0.02);
  EXPECT_LT(worst_culled, 0.25);
  // Rejection sampling returns clean postures, deterministically.
  auto pose = [&](const Posture& q) {
    return skin_vertices(d.V, d.weights17, bone_transforms(s, q));
  };
  std::mt19937_64 r1(9), r2(9);
  int total_attempts = 0;
  for (int i = 0; i < 2; ++i) {
    const PostureSampleResult a = sample_posture_without_penetration(s, check, pose, r1);
    const PostureSampleResult b = sample_posture_without_penetration(s, check, pose, r2);
    ASSERT_TRUE(a.accepted);
    EXPECT_EQ(check.count_inside(pose(a.posture)), 0);
    EXPECT_EQ(to_vector(a.posture), to_vector(b.posture));
    EXPECT_EQ(a.attempts, b.attempts);
    total_attempts += a.attempts;
  }
  std::cout << "[ measured ] rejection sampling: " << total_attempts
            << " attempts for 2 postures\n";
}

}  // namespace
}  // namespace bodyshape
