#include "bodyshape/skeleton/makehuman_rig.h"

#include <gtest/gtest.h>

#include <fstream>
#include <iostream>
#include <random>

#include "bodyshape/core/error.h"
#include "bodyshape/io/atomic_file.h"
#include "bodyshape/skeleton/posture_sampling.h"
#include "makehuman_fixture.h"

namespace bodyshape {
namespace {

using testing::kBodyVertices;
using testing::makehuman_data;

void expect_rows_are_partitions_of_unity(const SkinWeights& W) {
  double worst = 0;
  for (Eigen::Index r = 0; r < W.outerSize(); ++r) {
    double sum = 0;
    for (SkinWeights::InnerIterator it(W, r); it; ++it) {
      ASSERT_GE(it.value(), 0.0);
      ASSERT_LE(it.value(), 1.0 + 1e-15);
      sum += it.value();
    }
    worst = std::max(worst, std::abs(sum - 1));
  }
  EXPECT_LE(worst, 1e-12);
}

TEST(MakeHumanRig, ReadsDefaultSkeletonAndWeights) {
  const auto& d = makehuman_data();
  EXPECT_EQ(d.rig.num_bones(), 163);
  EXPECT_EQ(d.rig.bone_names[0], "root");
  EXPECT_EQ(d.rig.parent[0], -1);
  for (int b = 1; b < d.rig.num_bones(); ++b) EXPECT_LT(d.rig.parent[b], b);
  EXPECT_EQ(d.rig.weights.rows(), 19158);
  EXPECT_EQ(d.rig.weights.cols(), 163);
  expect_rows_are_partitions_of_unity(d.rig.weights);
  // Every bone with a rotation plane got three joints.
  int with_plane = 0;
  for (const auto& p : d.rig.plane) with_plane += p[0] >= 0;
  EXPECT_EQ(with_plane, 163);
}

TEST(MakeHumanRig, CollapsedWeightsArePartitionsOfUnity) {
  const auto& d = makehuman_data();
  EXPECT_EQ(d.weights17.rows(), 19158);
  EXPECT_EQ(d.weights17.cols(), 17);
  expect_rows_are_partitions_of_unity(d.weights17);
  const std::vector<int> map = collapse_bone_map(d.rig);
  EXPECT_EQ(map[d.rig.find_bone("finger3-2.L")], bone::kForearmL);
  EXPECT_EQ(map[d.rig.find_bone("toe1-1.R")], bone::kFootR);
  EXPECT_EQ(map[d.rig.find_bone("jaw")], bone::kHead);
  EXPECT_EQ(map[d.rig.find_bone("breast.R")], bone::kUpperBack);
  EXPECT_EQ(map[d.rig.find_bone("shoulder01.R")], bone::kClavicleR);
  // Every 17-bone has influence on the body.
  Eigen::VectorXd total = Eigen::VectorXd::Zero(17);
  for (Eigen::Index r = 0; r < kBodyVertices; ++r) {
    for (SkinWeights::InnerIterator it(d.weights17, r); it; ++it) total(it.col()) += it.value();
  }
  for (int b = 0; b < kNumBones; ++b) EXPECT_GT(total(b), 10.0) << kBoneNames[b];
}

TEST(MakeHumanRig, SkeletonIsSymmetricAndOrdered) {
  const Skeleton& s = makehuman_data().skeleton;
  const std::pair<int, int> pairs[] = {
      {joint::kThighL, joint::kThighR},       {joint::kKneeL, joint::kKneeR},
      {joint::kAnkleL, joint::kAnkleR},       {joint::kFootL, joint::kFootR},
      {joint::kShoulderL, joint::kShoulderR}, {joint::kElbowL, joint::kElbowR},
      {joint::kHandL, joint::kHandR}};
  for (auto [l, r] : pairs) {
    EXPECT_GT(s.joints(l, 0), 0.02) << kJointNames[l];  // left is +X
    EXPECT_NEAR(s.joints(l, 0), -s.joints(r, 0), 1e-6);
    EXPECT_NEAR(s.joints(l, 1), s.joints(r, 1), 1e-6);
    EXPECT_NEAR(s.joints(l, 2), s.joints(r, 2), 1e-6);
  }
  // Head over shoulders over back over hips over knees over ankles (metres, Y up).
  EXPECT_GT(s.joints(joint::kHead, 1), s.joints(joint::kShoulders, 1));
  EXPECT_GT(s.joints(joint::kShoulders, 1), s.joints(joint::kBack, 1));
  EXPECT_GT(s.joints(joint::kBack, 1), s.joints(joint::kHips, 1));
  EXPECT_GT(s.joints(joint::kHips, 1), s.joints(joint::kKneeL, 1));
  EXPECT_GT(s.joints(joint::kKneeL, 1), s.joints(joint::kAnkleL, 1));
  EXPECT_GT(s.joints(joint::kFootL, 2), s.joints(joint::kAnkleL, 2));  // the foot points forward
  const double height = s.joints(joint::kHead, 1) - s.joints(joint::kAnkleL, 1);
  EXPECT_GT(height, 1.3);
  EXPECT_LT(height, 2.0);
}

TEST(MakeHumanRig, JointsLieInsideTheClosedBody) {
  const auto& d = makehuman_data();
  for (int j = 0; j < kNumJoints; ++j) {
    const double w = winding_number(d.V, d.body_faces, d.skeleton.joints.row(j).transpose());
    if (j == joint::kHead) {
      // DESIGN §3's head joint is the tail of MakeHuman's head bone, which sits on the crown,
      // 3 mm above the scalp of base.obj: it is an end point, not a pivot. Check it is there.
      EXPECT_LT(w, 0.5);
      double nearest = 1e9;
      for (Eigen::Index i = 0; i < kBodyVertices; ++i) {
        nearest = std::min(nearest, (d.V.row(i) - d.skeleton.joints.row(j)).norm());
      }
      EXPECT_LT(nearest, 0.02);
      continue;
    }
    EXPECT_GT(w, 0.99) << kJointNames[j];
    EXPECT_LT(w, 1.01) << kJointNames[j];
  }
  // And the rig's own joints (bone heads) of the main skeleton bones.
  const PointRows J = makehuman_joint_positions(d.rig, d.V);
  for (const char* name :
       {"spine05", "spine01", "neck02", "upperarm02.L", "lowerleg02.R", "wrist.R"}) {
    const int b = d.rig.find_bone(name);
    const double w = winding_number(d.V, d.body_faces, J.row(d.rig.head[b]).transpose());
    EXPECT_GT(w, 0.99) << name;
  }
  // A point beside the body is outside (the test can fail).
  EXPECT_LT(std::abs(winding_number(d.V, d.body_faces, Eigen::Vector3d(0.9, 0.5, 0))), 1e-6);
}

TEST(MakeHumanRig, RestFramesFollowMakeHumanConvention) {
  const auto& d = makehuman_data();
  const MakeHumanRest rest = makehuman_rest(d.rig, d.V);
  for (int b = 0; b < d.rig.num_bones(); ++b) {
    const Eigen::Matrix3d& F = rest.frame[b];
    EXPECT_LE((F.transpose() * F - Eigen::Matrix3d::Identity()).norm(), 1e-12)
        << d.rig.bone_names[b];
    EXPECT_NEAR(F.determinant(), 1.0, 1e-12);
    const Eigen::Vector3d dir = (rest.tail.row(b) - rest.head.row(b)).transpose();
    if (dir.norm() > 0)
      EXPECT_LE((F.col(1) - dir.normalized()).norm(), 1e-12) << d.rig.bone_names[b];
  }
  // A bone's local rotation about its own Y axis spins it in place: its tail stays put.
  const int b = d.rig.find_bone("lowerarm01.L");
  MakeHumanPose pose = makehuman_identity_pose(d.rig);
  pose.rotation[b] = local_to_world_rotation(
      rest, b, Eigen::AngleAxisd(0.8, Eigen::Vector3d::UnitY()).toRotationMatrix());
  const BoneTransforms B = makehuman_bone_transforms(d.rig, rest, pose);
  EXPECT_LE((B[b] * rest.tail.row(b).transpose() - rest.tail.row(b).transpose()).norm(), 1e-12);
}

TEST(MakeHumanRig, IdentityPoseGivesTheRestMeshExactly) {
  const auto& d = makehuman_data();
  const Vertices full = pose_makehuman(d.rig, d.V, makehuman_identity_pose(d.rig));
  EXPECT_LE((full - d.V).cwiseAbs().maxCoeff(), 1e-12);
  const Vertices v17 =
      skin_vertices(d.V, d.weights17, bone_transforms(d.skeleton, identity_posture()));
  EXPECT_LE((v17 - d.V).cwiseAbs().maxCoeff(), 1e-12);
}

TEST(MakeHumanRig, PureRootRotationIsRigid) {
  const auto& d = makehuman_data();
  Posture p;
  p.root_rotation = Eigen::Vector3d(0.3, -1.1, 0.5);
  p.translation = Eigen::Vector3d(0.2, -0.1, 0.4);
  const Vertices v17 = skin_vertices(d.V, d.weights17, bone_transforms(d.skeleton, p));
  const Vertices full =
      pose_makehuman(d.rig, d.V, makehuman_pose_from_posture(d.rig, d.skeleton, p));
  std::mt19937_64 rng(7);
  std::uniform_int_distribution<int> pick(0, kBodyVertices - 1);
  std::vector<int> idx(300);
  for (int& i : idx) i = pick(rng);
  double worst = 0;
  for (size_t a = 0; a < idx.size(); ++a) {
    for (size_t b = a + 1; b < idx.size(); ++b) {
      const double rest = (d.V.row(idx[a]) - d.V.row(idx[b])).norm();
      worst = std::max(worst, std::abs((v17.row(idx[a]) - v17.row(idx[b])).norm() - rest));
      worst = std::max(worst, std::abs((full.row(idx[a]) - full.row(idx[b])).norm() - rest));
    }
  }
  EXPECT_LE(worst, 1e-9);
}

// Rotating one 17-bone moves exactly the body part it should (checked against x sign, height).
// default_weights.mhw has two stray weights across the midline (vertex 4672 of the right shin:
// 0.005 on lowerleg02.L; vertex 6535 of the right foot: 0.002 on toe2-3.L, and their mirror
// images); they are allowed, as long as such vertices are few and move less than 2 mm.
TEST(MakeHumanRig, EachBoneMovesOnlyItsBodyPart) {
  const auto& d = makehuman_data();
  const Skeleton& s = d.skeleton;
  const double hips_y = s.joints(joint::kHips, 1);
  const double shoulders_y = s.joints(joint::kShoulders, 1);
  const double waist_y = 0.5 * (s.joints(joint::kBack, 1) + shoulders_y);
  auto expected = [&](int b, double x, double y) {
    switch (b) {
      case bone::kClavicleL:
      case bone::kUpperarmL:  // reach the sternum midline (x = 0)
        return x >= 0 && y > hips_y;
      case bone::kForearmL:
        return x > s.joints(joint::kShoulderL, 0) && y > hips_y;
      case bone::kClavicleR:
      case bone::kUpperarmR:
        return x <= 0 && y > hips_y;
      case bone::kForearmR:
        return x < s.joints(joint::kShoulderR, 0) && y > hips_y;
      case bone::kHipL:
      case bone::kThighL:
        return x >= 0 && y < waist_y;
      case bone::kShinL:
      case bone::kFootL:
        return x > 0 && y < s.joints(joint::kThighL, 1) - 0.1;
      case bone::kHipR:
      case bone::kThighR:
        return x <= 0 && y < waist_y;
      case bone::kShinR:
      case bone::kFootR:
        return x < 0 && y < s.joints(joint::kThighR, 1) - 0.1;
      case bone::kHead:
        return y > shoulders_y - 0.15;
      case bone::kUpperBack:
        return y > 0.5 * (hips_y + s.joints(joint::kKneeL, 1));  // legs static
      default:
        return true;
    }
  };
  for (int b = 1; b < kNumBones; ++b) {
    Posture p;
    p.rotation[b] = Eigen::Vector3d(0.4, 0.3, -0.2);
    const Vertices v = skin_vertices(d.V, d.weights17, bone_transforms(s, p));
    int moved = 0, stray = 0;
    double stray_max = 0;
    for (Eigen::Index i = 0; i < kBodyVertices; ++i) {
      const double disp = (v.row(i) - d.V.row(i)).norm();
      if (disp < 1e-12) continue;
      ++moved;
      if (!expected(b, d.V(i, 0), d.V(i, 1))) {
        ++stray;
        stray_max = std::max(stray_max, disp);
      }
    }
    EXPECT_GT(moved, 50) << kBoneNames[b];
    EXPECT_LE(stray, 2) << kBoneNames[b];
    EXPECT_LT(stray_max, 2e-3) << kBoneNames[b];
  }
}

TEST(MakeHumanRig, FullSkeletonFollowsTheSeventeenBonePosture) {
  const auto& d = makehuman_data();
  std::mt19937_64 rng(8);
  PostureSamplingOptions o;
  o.range_fraction = 0.5;
  const Posture p = sample_posture(d.skeleton, rng, o);
  const Vertices v17 = skin_vertices(d.V, d.weights17, bone_transforms(d.skeleton, p));
  const MakeHumanPose mp = makehuman_pose_from_posture(d.rig, d.skeleton, p);
  const Vertices full = pose_makehuman(d.rig, d.V, mp);
  double mean = 0, moved = 0;
  for (Eigen::Index i = 0; i < kBodyVertices; ++i) {
    mean += (full.row(i) - v17.row(i)).norm();
    moved += (v17.row(i) - d.V.row(i)).norm();
  }
  mean /= kBodyVertices;
  moved /= kBodyVertices;
  std::cout << "[ measured ] full vs 17-bone posing: mean distance " << mean * 1000
            << " mm (mean displacement from rest " << moved * 1000 << " mm)\n";
  EXPECT_GT(moved, 0.02);
  EXPECT_LT(mean, 0.25 * moved);
  // The posed 17-bone joints and the MakeHuman joints they come from agree (rigid chains).
  const MakeHumanRest rest = makehuman_rest(d.rig, d.V);
  const BoneTransforms B = makehuman_bone_transforms(d.rig, rest, mp);
  const auto J17 = posed_joints(d.skeleton, bone_transforms(d.skeleton, p));
  const int wrist = d.rig.find_bone("wrist.L");
  const Eigen::Vector3d hand = B[wrist] * rest.head.row(wrist).transpose();
  EXPECT_LE((hand - J17.row(joint::kHandL).transpose()).norm(), 0.03);
}

// ---- Validation of the rig files. ----

class RigFiles : public ::testing::Test {
 protected:
  void write(const std::string& name, const std::string& text) {
    write_text_atomic(dir_ / name, text);
  }
  std::string error(const std::string& skel, const std::string& weights) {
    write("a.mhskel", skel);
    write("a.mhw", weights);
    try {
      read_makehuman_rig(dir_ / "a.mhskel", dir_ / "a.mhw", 10);
    } catch (const IOError& e) {
      return e.what();
    }
    return "";
  }
  testing::TempDir dir_;
};

const char* kGoodSkel = R"({"bones": {
  "root": {"head": "r_h", "tail": "r_t", "parent": null, "rotation_plane": "p"},
  "child": {"head": "r_t", "tail": "c_t", "parent": "root"}},
  "joints": {"r_h": [0, 1], "r_t": [2], "c_t": [3, 4]},
  "planes": {"p": ["r_h", "r_t", "c_t"]}})";
const char* kGoodWeights =
    R"({"weights": {"root": [[0, 1.0], [1, 0.5]], "child": [[1, 0.5], [1, 0.5], [3, 2]]}})";

TEST_F(RigFiles, ReadsASmallRigAndNormalisesWeights) {
  write("a.mhskel", kGoodSkel);
  write("a.mhw", kGoodWeights);
  const MakeHumanRig rig = read_makehuman_rig(dir_ / "a.mhskel", dir_ / "a.mhw", 10);
  ASSERT_EQ(rig.num_bones(), 2);
  EXPECT_EQ(rig.bone_names[1], "child");
  EXPECT_DOUBLE_EQ(rig.weights.coeff(1, 0), 0.5 / 1.5);  // duplicates summed, then normalised
  EXPECT_DOUBLE_EQ(rig.weights.coeff(1, 1), 1.0 / 1.5);
  EXPECT_DOUBLE_EQ(rig.weights.coeff(3, 1), 1.0);
  EXPECT_DOUBLE_EQ(rig.weights.coeff(5, 0), 1.0);  // unweighted → root
  Vertices V = Vertices::Zero(10, 3);
  V.row(0) << 1, 0, 0;
  V.row(1) << 3, 0, 0;
  const PointRows J = makehuman_joint_positions(rig, V);
  const auto r_h =
      std::find(rig.joint_names.begin(), rig.joint_names.end(), "r_h") - rig.joint_names.begin();
  EXPECT_EQ(J(r_h, 0), 2.0);                           // mean of vertices 0 and 1
  EXPECT_THROW(collapse_bone_map(rig), InvalidInput);  // not a MakeHuman default rig
}

TEST_F(RigFiles, RejectsBrokenFilesNamingThem) {
  const std::string bad_json = error("{\"bones\": ", kGoodWeights);
  EXPECT_NE(bad_json.find("a.mhskel"), std::string::npos);
  EXPECT_NE(bad_json.find("invalid JSON"), std::string::npos);
  EXPECT_NE(error(R"({"joints": {"a": [0]}})", kGoodWeights).find("missing field \"bones\""),
            std::string::npos);
  std::string s = kGoodSkel;
  EXPECT_NE(error(std::string(s).replace(s.find("[3, 4]"), 6, "[3, 44]"), kGoodWeights)
                .find("vertex 44 out of range"),
            std::string::npos);
  EXPECT_NE(
      error(std::string(s).replace(s.find("\"parent\": \"root\""), 16, "\"parent\": \"nope\""),
            kGoodWeights)
          .find("unknown parent"),
      std::string::npos);
  EXPECT_NE(error(std::string(s).replace(s.find("\"c_t\"]}"), 5, "\"zz\""), kGoodWeights)
                .find("unknown joint"),
            std::string::npos);
  const std::string w = error(kGoodSkel, R"({"weights": {"root": [[12, 1.0]]}})");
  EXPECT_NE(w.find("a.mhw"), std::string::npos);
  EXPECT_NE(w.find("vertex 12 out of range"), std::string::npos);
  EXPECT_NE(
      error(kGoodSkel, R"({"weights": {"ghost": [[1, 1.0]]}})").find("unknown bone \"ghost\""),
      std::string::npos);
  EXPECT_NE(error(kGoodSkel, R"({"weights": {"root": [[1, -1.0]]}})").find("not finite and >= 0"),
            std::string::npos);
  // A missing file is an IOError too.
  EXPECT_THROW(read_makehuman_rig(dir_ / "none.mhskel", dir_ / "a.mhw", 10), IOError);
}

}  // namespace
}  // namespace bodyshape
