#include "bodyshape/synth/scan_set.h"

#include <gtest/gtest.h>

#include "bodyshape/core/error.h"
#include "bodyshape/io/mesh_io.h"
#include "bodyshape/skeleton/posture_sampling.h"
#include "bodyshape/synth/subject.h"
#include "test_util.h"

namespace bodyshape {
namespace {

const BodyFactory& factory() {
  static const BodyFactory f(testing::makehuman_dir());
  return f;
}

TEST(Motion, SquatIsSymmetricAboutFrame16AndSmooth) {
  const Subject s = make_subject(factory(), ShapeParameters{});
  const int n = 31;
  std::vector<Vertices> bodies;
  for (int i = 0; i < n; ++i) {
    const Posture p = motion_posture(Motion::kSquat, i, n, s.skeleton);
    EXPECT_TRUE(within_limits(s.skeleton, p, default_joint_limits(), 1e-3)) << "frame " << i + 1;
    bodies.push_back(
        pose_subject(factory(), s, makehuman_pose_from_posture(factory().rig(), s.skeleton, p)).V);
  }
  // Frames i and 32 − i (1-based) are the same posture; frame 16 is the deepest (lowest head).
  for (int i = 1; i <= 15; ++i) {
    EXPECT_LT((bodies[size_t(i - 1)] - bodies[size_t(31 - i)]).cwiseAbs().maxCoeff(), 1e-9) << i;
  }
  const int head = hm08_landmarks().vertex[0];
  for (int i = 0; i < n; ++i) EXPECT_GE(bodies[size_t(i)](head, 1), bodies[15](head, 1) - 1e-12);
  // Smooth: no vertex moves more than 8 cm between consecutive frames (a deep squat in 15 steps).
  for (int i = 1; i < n; ++i) {
    EXPECT_LT((bodies[size_t(i)] - bodies[size_t(i - 1)]).rowwise().norm().maxCoeff(), 0.08) << i;
  }
}

// The two posing models agree wherever the bones agree: in the standard posture, and on the
// vertices bound to one bone (the head top); where bones blend at a bent joint they differ.
TEST(Motion, DualQuaternionPosingDiffersOnlyWhereBonesBlend) {
  const Subject s = make_subject(factory(), ShapeParameters{});
  const MakeHumanPose deep = makehuman_pose_from_posture(
      factory().rig(), s.skeleton, motion_posture(Motion::kSquat, 15, 31, s.skeleton));
  const MakeHumanPose rest = standard_pose(factory()).pose;
  for (const MakeHumanPose* pose : {&rest, &deep}) {
    const PosedSubject lbs = pose_subject(factory(), s, *pose, Skinning::kLinearBlend);
    const PosedSubject dqs = pose_subject(factory(), s, *pose, Skinning::kDualQuaternion);
    EXPECT_LT((lbs.joints - dqs.joints).cwiseAbs().maxCoeff(), 1e-12);
    const int head = hm08_landmarks().vertex[0];
    EXPECT_LT((lbs.V.row(head) - dqs.V.row(head)).norm(), 1e-9);
    const double most = (lbs.V - dqs.V).rowwise().norm().maxCoeff();
    if (pose == &rest) {
      EXPECT_LT(most, 1e-9);
    } else {
      EXPECT_GT(most, 0.005);
      EXPECT_LT(most, 0.1);
    }
  }
}

TEST(Motion, CyclicMotionsAreSmoothAndWithinLimits) {
  const Subject s = make_subject(factory(), ShapeParameters{});
  for (Motion m : {Motion::kWalk, Motion::kKick, Motion::kDance}) {
    Vertices prev;
    for (int i = 0; i < 40; ++i) {
      const Posture p = motion_posture(m, i, 40, s.skeleton);
      EXPECT_TRUE(within_limits(s.skeleton, p, default_joint_limits(), 1e-3))
          << to_string(m) << " " << i;
      const Vertices v =
          skin_vertices(s.rest.topRows(kMakeHumanBodyVertexCount),
                        factory().collapsed_weights().topRows(kMakeHumanBodyVertexCount),
                        bone_transforms(s.skeleton, p));
      // At 40 frames per motion no vertex jumps more than 20 cm between frames (the snapping
      // foot of the kick moves fastest, ~16 cm a frame; at 30 fps that is a real kick's ~5 m/s).
      if (prev.rows())
        EXPECT_LT((v - prev).rowwise().norm().maxCoeff(), 0.20) << to_string(m) << " " << i;
      prev = v;
    }
  }
  EXPECT_THROW(parse_motion("jump"), InvalidInput);
}

TEST(ScanSet, WritesScansTruthAndLandmarks) {
  testing::TempDir dir;
  ScanSetOptions o;
  o.out = dir.path();
  o.seed = 2;
  o.scanner.voxel_size = 0.01;  // coarse: fast
  o.noise = "gaussian=0.002,holes=2";
  const ScanSetResult r = generate_sequence(factory(), Motion::kSquat, 2, o);
  EXPECT_EQ(r.frames, 2);
  EXPECT_GT(r.truth.height, 1.4);
  EXPECT_LT(r.truth.height, 2.1);
  for (const char* f :
       {"scans/000.ply", "scans/001.ply", "truth/clean/001.ply", "truth/bodies/001.ply",
        "truth/body_standard.ply", "truth/measurements.json", "truth/subject.json"}) {
    EXPECT_TRUE(std::filesystem::exists(dir / f)) << f;
  }
  const auto lm = read_landmarks(dir / "truth/landmarks.json");
  ASSERT_EQ(lm.size(), 2u);
  // Each landmark lies on its scan and within a few cm of the true landmark vertex.
  const Mesh body = read_mesh(dir / "truth/bodies/000.ply");
  EXPECT_EQ(body.V.rows(), kMakeHumanBodyVertexCount);
  const LandmarkPositions truth = landmark_positions(body.V, hm08_landmarks());
  EXPECT_LT((lm[0] - truth).rowwise().norm().maxCoeff(), 0.05);
  EXPECT_THROW(generate_scan_set(factory(), 1,
                                 [] {
                                   ScanSetOptions bad;
                                   bad.out = "/tmp/never";
                                   bad.clothes = {"no_such_suit"};
                                   return bad;
                                 }()),
               InvalidInput);
}

}  // namespace
}  // namespace bodyshape
