#include "bodyshape/skeleton/bvh.h"

#include <gtest/gtest.h>

#include <iostream>
#include <numbers>
#include <random>

#include "bodyshape/core/error.h"
#include "bodyshape/io/atomic_file.h"
#include "bodyshape/skeleton/posture_sampling.h"
#include "makehuman_fixture.h"

namespace bodyshape {
namespace {

using testing::kBodyVertices;
using testing::makehuman_data;

std::vector<std::filesystem::path> pose_files() {
  std::vector<std::filesystem::path> files;
  for (const auto& e : std::filesystem::directory_iterator(testing::makehuman_dir() / "poses")) {
    if (e.path().extension() == ".bvh") files.push_back(e.path());
  }
  std::sort(files.begin(), files.end());
  return files;
}

const char* kSmall = R"(HIERARCHY
ROOT hips
{
  OFFSET 0 1 0
  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
  JOINT knee
  {
    OFFSET 0 -0.5 0
    CHANNELS 3 Yrotation Xrotation Zrotation
    End Site
    {
      OFFSET 0 -0.4 0
    }
  }
}
MOTION
Frames: 2
Frame Time: 0.5
1 2 3 10 20 30 40 50 60
0 0 0 0 0 0 0 0 0
)";

TEST(Bvh, ParsesChannelsAndComposesInDeclaredOrder) {
  testing::TempDir dir;
  write_text_atomic(dir / "a.bvh", kSmall);
  const BvhMotion m = read_bvh(dir / "a.bvh");
  ASSERT_EQ(m.joints.size(), 2u);
  EXPECT_EQ(m.joints[1].parent, 0);
  EXPECT_EQ(m.num_frames(), 2);
  EXPECT_EQ(m.num_channels(), 9);
  EXPECT_DOUBLE_EQ(m.frame_time, 0.5);
  ASSERT_TRUE(m.joints[1].end_site.has_value());
  EXPECT_EQ(*m.joints[1].end_site, Eigen::Vector3d(0, -0.4, 0));
  EXPECT_EQ(bvh_position(m, 0, 0), Eigen::Vector3d(1, 2, 3));
  const double d = std::numbers::pi / 180;
  using A = Eigen::AngleAxisd;
  const Eigen::Matrix3d root =
      (A(10 * d, Eigen::Vector3d::UnitZ()) * A(20 * d, Eigen::Vector3d::UnitX()) *
       A(30 * d, Eigen::Vector3d::UnitY()))
          .toRotationMatrix();
  const Eigen::Matrix3d knee =
      (A(40 * d, Eigen::Vector3d::UnitY()) * A(50 * d, Eigen::Vector3d::UnitX()) *
       A(60 * d, Eigen::Vector3d::UnitZ()))
          .toRotationMatrix();
  EXPECT_LE((bvh_rotation(m, 0, 0) - root).norm(), 1e-14);
  EXPECT_LE((bvh_rotation(m, 0, 1) - knee).norm(), 1e-14);
  EXPECT_LE((bvh_rotation(m, 1, 1) - Eigen::Matrix3d::Identity()).norm(), 0.0);
  // Euler extraction inverts the composition for that order.
  const Eigen::Vector3d e = rotation_to_bvh_euler(knee, m.joints[1].channels);
  EXPECT_LE((e - Eigen::Vector3d(40, 50, 60)).norm(), 1e-9);
  // The generic writer round-trips the file.
  write_bvh(dir / "b.bvh", m);
  const BvhMotion m2 = read_bvh(dir / "b.bvh");
  EXPECT_EQ(m2.frames, m.frames);
  EXPECT_EQ(m2.joints[1].offset, m.joints[1].offset);
  EXPECT_EQ(m2.joints[0].channels, m.joints[0].channels);
}

TEST(Bvh, MalformedFilesGetSpecificErrors) {
  testing::TempDir dir;
  auto error = [&](const std::string& text) -> std::string {
    write_text_atomic(dir / "bad.bvh", text);
    try {
      read_bvh(dir / "bad.bvh");
    } catch (const IOError& e) {
      return e.what();
    }
    return "no error";
  };
  const std::string s = kSmall;
  auto with = [&](const std::string& from, const std::string& to) {
    std::string t = s;
    t.replace(t.find(from), from.size(), to);
    return t;
  };
  auto expect_error = [&](const std::string& text, const std::string& message) {
    const std::string e = error(text);
    EXPECT_NE(e.find("bad.bvh"), std::string::npos) << e;
    EXPECT_NE(e.find(message), std::string::npos) << "expected \"" << message << "\" in: " << e;
  };
  expect_error("", "empty file");
  expect_error(with("HIERARCHY", "HIERARCH"), "expected \"HIERARCHY\"");
  expect_error(with("Yrotation Xrotation Zrotation", "Yrotation Xrotation Wrotation"),
               "unknown channel \"Wrotation\"");
  expect_error(with("CHANNELS 3 Yrotation", "CHANNELS 2 Yrotation"),
               "expected JOINT, End Site or }");
  expect_error(with("CHANNELS 3 Yrotation Xrotation", "CHANNELS 3 Yrotation Yrotation"),
               "given twice");
  expect_error(with("OFFSET 0 -0.5 0", "OFFSET 0 -0.5x 0"), ":8: expected a number");
  expect_error(with("Frames: 2", "Frames: 3"), "truncated");
  expect_error(with("Frames: 2", "Frames: 1"), "more frame lines");
  expect_error(with("40 50 60\n", "40 50\n"), ":19: frame 0 has 8 values");
  expect_error(with("1 2 3", "1 nan 3"), "finite number");
  expect_error(with("Frame Time: 0.5", "Frame Time: 0"), "frame time must be > 0");
  expect_error(with("MOTION", "MOTIONS"), "");  // must fail somewhere, naming the file
  expect_error(with("JOINT knee", "JOINT hips"), "duplicate joint name");
  expect_error(s.substr(0, s.find("MOTION")), "missing MOTION");
  expect_error(s.substr(0, s.find("End Site")), "unexpected end of file");
  EXPECT_THROW(read_bvh(dir / "missing.bvh"), IOError);
}

TEST(Bvh, EveryMakeHumanPoseLoads) {
  const auto files = pose_files();
  EXPECT_GE(files.size(), 17u);
  for (const auto& f : files) {
    SCOPED_TRACE(f.string());
    const BvhMotion m = read_bvh(f);
    EXPECT_GE(m.joints.size(), 160u);
    EXPECT_GE(m.num_frames(), 1);
    EXPECT_EQ(m.joints[0].name, "root");
    EXPECT_TRUE(m.frames.allFinite());
  }
}

// Poses the full-resolution body with every pose file: bones keep their lengths, the body
// stays finite, and (retargeting) every posed bone points where the file's posed bone points.
TEST(Bvh, MakeHumanPosesKeepBoneLengthsAndMatchTheFileDirections) {
  const auto& d = makehuman_data();
  const MakeHumanRest rest = makehuman_rest(d.rig, d.V);
  double worst_len = 0, worst_dir = 0, worst_unretargeted = 0;
  for (const auto& f : pose_files()) {
    SCOPED_TRACE(f.string());
    const BvhMotion m = read_bvh(f);
    const MakeHumanPose pose = makehuman_pose_from_bvh(m, d.rig, rest);
    const BoneTransforms B = makehuman_bone_transforms(d.rig, rest, pose);
    // Reference: the file's own forward kinematics (Z-up → Y-up by (x, y, z) → (x, z, −y)).
    Eigen::Matrix3d C;
    C << 1, 0, 0, 0, 0, 1, 0, -1, 0;
    std::vector<Eigen::Matrix3d> G(m.joints.size());
    const PointRows P = m.rest_positions();
    for (size_t j = 0; j < m.joints.size(); ++j) {
      const Eigen::Matrix3d R = C * bvh_rotation(m, 0, static_cast<int>(j)) * C.transpose();
      G[j] = m.joints[j].parent < 0
                 ? R
                 : Eigen::Matrix3d(G[static_cast<size_t>(m.joints[j].parent)] * R);
    }
    for (int b = 0; b < d.rig.num_bones(); ++b) {
      const Eigen::Vector3d h = rest.head.row(b).transpose(), t = rest.tail.row(b).transpose();
      const Eigen::Vector3d ph = B[b] * h, pt = B[b] * t;
      worst_len = std::max(worst_len, std::abs((pt - ph).norm() - (t - h).norm()));
      // Compare with the file's posed direction towards the child at this bone's tail.
      const int j = m.find_joint(d.rig.bone_names[b]);
      ASSERT_GE(j, 0);
      for (size_t c = 0; c < m.joints.size(); ++c) {
        if (m.joints[c].parent != j) continue;
        const int cb = d.rig.find_bone(m.joints[c].name);
        if (cb < 0 || (rest.head.row(cb).transpose() - t).norm() > 1e-9) continue;
        const Eigen::Vector3d file_dir = G[j] * (C * (P.row(c) - P.row(j)).transpose());
        if (file_dir.norm() < 1e-9 || (t - h).norm() < 1e-9) continue;
        const double angle =
            std::acos(std::clamp(file_dir.normalized().dot((pt - ph).normalized()), -1.0, 1.0));
        worst_dir = std::max(worst_dir, angle);
        const double plain = std::acos(
            std::clamp(file_dir.normalized().dot((G[j] * (t - h)).normalized()), -1.0, 1.0));
        worst_unretargeted = std::max(worst_unretargeted, plain);
      }
    }
    const Vertices posed = skin_vertices(d.V, d.rig.weights, B);
    EXPECT_TRUE(posed.allFinite());
    // The posed body keeps its size (no explosion): bounding diagonal within 30 % of the rest's.
    const double rest_diag = (d.V.topRows(kBodyVertices).colwise().maxCoeff() -
                              d.V.topRows(kBodyVertices).colwise().minCoeff())
                                 .norm();
    const double diag = (posed.topRows(kBodyVertices).colwise().maxCoeff() -
                         posed.topRows(kBodyVertices).colwise().minCoeff())
                            .norm();
    EXPECT_GT(diag, 0.5 * rest_diag);
    EXPECT_LT(diag, 1.3 * rest_diag);
  }
  std::cout << "[ measured ] BVH posing: worst bone length change " << worst_len
            << " m, worst direction error " << worst_dir * 180 / std::numbers::pi
            << " deg (without retargeting it would be "
            << worst_unretargeted * 180 / std::numbers::pi << " deg)\n";
  EXPECT_LE(worst_len, 1e-12);
  EXPECT_LE(worst_dir, 1e-6);
  EXPECT_GT(worst_unretargeted, 1e-3);  // retargeting matters for some pose files
}

TEST(Bvh, RetargetingIsANoOpWhenTheFileRestIsTheBody) {
  // fight01.bvh was made on the base mesh's own rest skeleton.
  const auto& d = makehuman_data();
  const MakeHumanRest rest = makehuman_rest(d.rig, d.V);
  const BvhMotion m = read_bvh(testing::makehuman_dir() / "poses" / "fight01.bvh");
  BvhPoseOptions plain;
  plain.retarget_rest_directions = false;
  const MakeHumanPose a = makehuman_pose_from_bvh(m, d.rig, rest);
  const MakeHumanPose b = makehuman_pose_from_bvh(m, d.rig, rest, plain);
  double worst = 0;
  for (int k = 0; k < d.rig.num_bones(); ++k)
    worst = std::max(worst, (a.rotation[k] - b.rotation[k]).norm());
  EXPECT_LE(worst, 1e-4);  // the files give offsets to 6 decimals
  // Root translation: off by default; on, it moves the root by the scaled channel values.
  BvhPoseOptions moved;
  moved.apply_root_translation = true;
  const MakeHumanPose c = makehuman_pose_from_bvh(m, d.rig, rest, moved);
  EXPECT_EQ(a.global.translation(), Eigen::Vector3d::Zero());
  EXPECT_GT(c.global.translation().norm(), 0.01);
  EXPECT_THROW(makehuman_pose_from_bvh(m, d.rig, rest, BvhPoseOptions{.frame = 1}), InvalidInput);
}

TEST(Bvh, PostureMotionRoundTrip) {
  const Skeleton& s = makehuman_data().skeleton;
  std::mt19937_64 rng(11);
  PostureSamplingOptions o;
  o.root_yaw_deg = 170;
  std::vector<Posture> motion;
  for (int f = 0; f < 5; ++f) {
    Posture p = sample_posture(s, rng, o);
    p.translation = Eigen::Vector3d(0.1 * f, -0.05, 0.3);
    p.root_rotation = Eigen::Vector3d(0.2, p.root_rotation.y(), -0.1);
    motion.push_back(p);
  }
  motion.push_back(identity_posture());
  testing::TempDir dir;
  write_posture_bvh(dir / "motion.bvh", s, motion, 1.0 / 25);
  ASSERT_TRUE(std::filesystem::exists(dir / "motion.bvh"));
  EXPECT_EQ(std::distance(std::filesystem::directory_iterator(dir.path()),
                          std::filesystem::directory_iterator()),
            1);
  const BvhMotion m = read_bvh(dir / "motion.bvh");
  EXPECT_EQ(m.joints[0].channels.size(), 6u);
  EXPECT_EQ(m.joints[5].channels.size(), 3u);
  EXPECT_NEAR(m.frame_time, 0.04, 1e-12);
  Skeleton back;
  const std::vector<Posture> read = postures_from_bvh(m, &back, (dir / "motion.bvh").string());
  ASSERT_EQ(read.size(), motion.size());
  EXPECT_LE((back.joints - s.joints).cwiseAbs().maxCoeff(), 1e-6);  // offsets: 6 decimals
  for (size_t f = 0; f < motion.size(); ++f) {
    EXPECT_LE((read[f].translation - motion[f].translation).norm(), 1e-6);
    EXPECT_LE((axis_angle_to_matrix(read[f].root_rotation) -
               axis_angle_to_matrix(motion[f].root_rotation))
                  .norm(),
              1e-7);
    for (int b = 1; b < kNumBones; ++b) {
      EXPECT_LE(
          (axis_angle_to_matrix(read[f].rotation[b]) - axis_angle_to_matrix(motion[f].rotation[b]))
              .norm(),
          1e-7)
          << "frame " << f << " bone " << kBoneNames[b];
    }
    // Same posed joints.
    const auto a = posed_joints(s, bone_transforms(s, motion[f]));
    const auto b = posed_joints(back, bone_transforms(back, read[f]));
    EXPECT_LE((a - b).cwiseAbs().maxCoeff(), 1e-5);
  }
  // A file that is not a 17-bone motion is rejected with its name.
  const BvhMotion other = read_bvh(testing::makehuman_dir() / "poses" / "sit01.bvh");
  EXPECT_THROW(postures_from_bvh(other, nullptr, "sit01.bvh"), IOError);
}

}  // namespace
}  // namespace bodyshape
