// The quality flags (fit/quality.h): mirrored landmarks are detected in any orientation, and each
// flag is raised by the condition it names and not without it.
#include "bodyshape/fit/quality.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <random>

#include "bodyshape/skeleton/skinning.h"
#include "fit_fixtures.h"
#include "model_fixtures.h"

namespace bodyshape {
namespace {

// Left and right landmarks swapped (the pairs follow each other in kLandmarkNames from index 4).
LandmarkPositions mirrored(const LandmarkPositions& l) {
  LandmarkPositions m = l;
  for (int k = 4; k < kNumLandmarks; k += 2) {
    m.row(k) = l.row(k + 1);
    m.row(k + 1) = l.row(k);
  }
  return m;
}

TEST(Quality, MirroredLandmarksAreDetectedInAnyOrientation) {
  const RiggedTemplate& t = testing::makehuman_base_template();
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(-1, 1);
  for (int trial = 0; trial < 6; ++trial) {
    Mesh scan;
    scan.V = pose_template(t, testing::random_test_posture(20 + trial, 0.2));
    scan.F = t.F;
    // A random rotation and translation of the scan and its landmarks (none for trial 0).
    const Eigen::Matrix3d R =
        trial == 0
            ? Eigen::Matrix3d::Identity()
            : Eigen::AngleAxisd(3.0 * u(rng), Eigen::Vector3d(u(rng), u(rng), u(rng)).normalized())
                  .toRotationMatrix();
    const Eigen::RowVector3d shift(u(rng), u(rng), u(rng));
    scan.V = (scan.V * R.transpose()).rowwise() + shift;
    const ScanIndex index(scan);
    const LandmarkPositions lm = landmark_positions(scan.V, hm08_landmarks());
    EXPECT_FALSE(landmarks_mirrored(lm, index)) << trial;
    EXPECT_TRUE(landmarks_mirrored(mirrored(lm), index)) << trial;
  }
}

TEST(Quality, EachFlagIsRaisedByItsConditionOnly) {
  const Model& model = testing::proxy_test_model();
  const Fitter fitter(model, FitOptions{});
  // One frame whose body is the template itself and whose scan is the template: nothing doubtful.
  Mesh scan;
  scan.V = model.rigged.V;
  scan.F = model.rigged.F;
  FitRun run;
  FrameFit f;
  f.ok = true;
  f.landmarks_given = true;
  f.posture = identity_posture();
  f.body = model.rigged.V;
  for (int k = 0; k < kNumLandmarks; ++k)
    f.landmarks.row(k) = f.body.row(model.rigged.landmark_vertex[size_t(k)]);
  f.fitted_landmarks = f.landmarks;
  run.frames = {f};
  FitQuality q = assess_fit(fitter, run, {scan});
  EXPECT_TRUE(q.warnings().empty()) << q.warnings().front();
  EXPECT_LT(q.outside_share, 0.01);

  // The shape bound.
  run.shape.bounded = true;
  q = assess_fit(fitter, run, {scan});
  EXPECT_TRUE(q.shape_bounded);
  EXPECT_EQ(q.warnings().size(), 1u);
  EXPECT_TRUE(quality_json(q)["flags"]["shape_bounded"].get<bool>());
  run.shape.bounded = false;

  // A body 10 % larger than its scan: most of it lies outside.
  FitRun big = run;
  const Eigen::RowVector3d c = f.body.colwise().mean();
  big.frames[0].body = ((f.body.rowwise() - c) * 1.1).rowwise() + c;
  q = assess_fit(fitter, big, {scan});
  EXPECT_TRUE(q.outside_flag);
  EXPECT_GT(q.outside_share, 0.5);
  EXPECT_EQ(q.outside_frame, 0);

  // Fitted landmarks 5 cm from the given ones.
  FitRun far = run;
  far.frames[0].fitted_landmarks.col(0).array() += 0.05;
  q = assess_fit(fitter, far, {scan});
  EXPECT_TRUE(q.landmark_flag);
  EXPECT_NEAR(q.landmark_distance, 0.05, 1e-9);

  // Two frames whose bodies differ in height by 6 cm.
  FitRun two = run;
  two.frames.push_back(f);
  two.frames[1].index = 1;
  two.frames[1].body = f.body * 1.04;
  q = assess_fit(fitter, two, {scan, scan});
  EXPECT_TRUE(q.spread_flag);
  EXPECT_GT(q.measurement_spread, 0.03);

  // Mirrored given landmarks.
  FitRun swapped = run;
  swapped.frames[0].landmarks = mirrored(f.landmarks);
  swapped.frames[0].fitted_landmarks = swapped.frames[0].landmarks;
  q = assess_fit(fitter, swapped, {scan});
  EXPECT_EQ(q.mirrored_frames, std::vector<int>{0});
  EXPECT_FALSE(q.warnings().empty());

  // A knee bent backwards: 20° is within the fit's widened limits (flexion from −30°), 90° is
  // 60° beyond them.
  const auto shin = size_t(bone::kShinL);
  const Eigen::Matrix3d frame = joint_frames(model.rigged.skeleton)[shin];
  FitRun bent = run;
  bent.frames[0].posture.rotation[shin] = matrix_to_axis_angle(joint_rotation(frame, {-20, 0, 0}));
  q = assess_fit(fitter, bent, {scan});
  EXPECT_FALSE(q.limit_flag);
  EXPECT_TRUE(q.warnings().empty());
  bent.frames[0].posture.rotation[shin] = matrix_to_axis_angle(joint_rotation(frame, {-90, 0, 0}));
  q = assess_fit(fitter, bent, {scan});
  EXPECT_TRUE(q.limit_flag);
  EXPECT_NEAR(q.limit_excess, 60, 1e-6);
  EXPECT_EQ(q.limit_bone, "shin_l");
  EXPECT_EQ(q.limit_frame, 0);
  EXPECT_EQ(q.warnings().size(), 1u);
  EXPECT_TRUE(quality_json(q)["flags"]["posture_beyond_limits"].get<bool>());
}

}  // namespace
}  // namespace bodyshape
