// Un-posing with the template's 17-bone skinning: a subject posed by its own skinning is brought
// back to the standard posture exactly.
#include "bodyshape/fit/unpose.h"

#include <gtest/gtest.h>

#include <cstdio>
#include <numeric>
#include <random>

#include "bodyshape/core/error.h"
#include "bodyshape/fit/posture_fit.h"
#include "bodyshape/measure/measurements.h"
#include "bodyshape/skeleton/joint_regressor.h"
#include "bodyshape/skeleton/posture_sampling.h"
#include "bodyshape/synth/population.h"
#include "bodyshape/synth/subject.h"
#include "test_util.h"

namespace bodyshape {
namespace {

const BodyFactory& factory() {
  static const BodyFactory f(testing::makehuman_dir());
  return f;
}

TEST(Measure, UnposingA17BonePostureRestoresTheMeasurements) {
  // A subject posed with its own 17-bone skinning is un-posed exactly (the fit recovers the
  // posture from the known correspondence, the blended matrices are inverted), so its
  // measurements are those of the standard posture. Bodies posed with the full MakeHuman
  // skeleton are un-posed with the MakeHuman rig instead (tests/synth/unpose_makehuman_test.cpp):
  // the 17-bone skinning cannot represent their postures.
  ShapeParameters p;
  p.macro.gender = 0.8;
  p.macro.height = 0.6;
  const Subject s = make_subject(factory(), p);
  const RiggedTemplate t = subject_template(factory(), s);
  const MeasurementTemplate mt = make_measurement_template(t.F, t.weights, hm08_landmarks());
  const Measurements truth = measure_standard_posture(t.V, mt);
  // Height of a generated subject is its bounding box (standing straight).
  EXPECT_NEAR(truth.height, t.V.col(1).maxCoeff() - t.V.col(1).minCoeff(), 1e-12);
  std::mt19937_64 rng(5);
  for (int k = 0; k < 3; ++k) {
    PostureSamplingOptions so;
    so.range_fraction = 0.5;
    Posture posture = sample_posture(t.skeleton, rng, so);
    posture.translation = Eigen::Vector3d(0.1 * k, 0, -0.2);
    const UnposeResult u = unpose(pose_template(t, posture), t);
    const Measurements m = measure_standard_posture(u.V, mt);
    EXPECT_LT(u.fit_rms, 1e-5) << u.summary;
    EXPECT_NEAR(m.height, truth.height, 1e-4) << u.summary;
    EXPECT_NEAR(m.chest, truth.chest, 1e-4);
    EXPECT_NEAR(m.waist, truth.waist, 1e-4);
    EXPECT_NEAR(m.hip, truth.hip, 1e-4);
  }
  EXPECT_THROW(unpose(t.V.topRows(100), t), InvalidInput);
}

TEST(Measure, UnskinningOnTheSubjectsSkeletonKeepsItsHeightAndHips) {
  // A tall subject posed by its own skinning (the template's weights on its own skeleton),
  // un-skinned by postures fitted on the template's proportions, as step 2 gives them: on the
  // template's skeleton the compensating joint angles change the height and the hips by
  // centimetres; on the subject's rig (its joints regressed from the posed bodies) they return.
  const auto people = sample_population(100, 11, factory().model());
  const RiggedTemplate t = subject_template(factory(), make_subject(factory(), ShapeParameters{}));
  std::vector<Vertices> meshes;
  std::vector<Skeleton> joints;
  for (const ShapeParameters& p : people) {
    const Subject s = make_subject(factory(), p);
    meshes.push_back(s.rest.topRows(t.V.rows()));
    joints.push_back(s.skeleton);
  }
  const JointRegressor R = train_joint_regressor(meshes, joints, t.V, t.skeleton);
  ShapeParameters tall;
  tall.macro.gender = 1;
  tall.macro.height = 0.9;
  const RiggedTemplate own = subject_template(factory(), make_subject(factory(), tall));
  ASSERT_EQ(testing::dense(own.weights), testing::dense(t.weights));
  const MeasurementTemplate mt = make_measurement_template(t.F, t.weights, hm08_landmarks());
  const Measurements truth = measure_standard_posture(own.V, mt);
  std::vector<int> all(static_cast<size_t>(t.V.rows()));
  std::iota(all.begin(), all.end(), 0);
  std::mt19937_64 rng(3);
  std::vector<Vertices> posed;
  std::vector<Posture> fitted;
  Measurements on_template;  // mean |error| over the bodies
  for (int k = 0; k < 4; ++k) {
    PostureSamplingOptions so;
    so.range_fraction = 0.4;
    const Posture truth_posture =
        k == 0 ? identity_posture() : sample_posture(own.skeleton, rng, so);
    posed.push_back(pose_template(own, truth_posture));
    LandmarkPositions lm;
    for (int q = 0; q < kNumLandmarks; ++q)
      lm.row(q) = posed.back().row(t.landmark_vertex[size_t(q)]);
    fitted.push_back(
        fit_posture_to_points(t, all, posed.back(), initial_posture_from_landmarks(t, lm)).posture);
    const Vertices U = unskin_vertices(posed[size_t(k)], t.weights,
                                       bone_transforms(t.skeleton, fitted[size_t(k)]));
    const Eigen::RowVector3d hips = t.skeleton.joints.row(joint::kHips);
    const Measurements m = measure_standard_posture(
        ((U.rowwise() - hips) * fitted[size_t(k)].scale).rowwise() + hips, mt);
    on_template.height += std::abs(m.height - truth.height) / 4;
    on_template.hip += std::abs(m.hip - truth.hip) / 4;
  }
  const SubjectRig rig = fit_subject_rig(t, R, posed, fitted, {});
  const Measurements m = measure_standard_posture(rig.rig.V, mt);
  std::printf(
      "un-skinned on the template's skeleton: height |error| %.1f mm, hip %.1f mm; on the "
      "subject's: %.1f mm, %.1f mm\n",
      on_template.height * 1000, on_template.hip * 1000, std::abs(m.height - truth.height) * 1000,
      std::abs(m.hip - truth.hip) * 1000);
  EXPECT_LT(std::abs(m.height - truth.height), std::min(0.01, on_template.height / 2));
  EXPECT_LT(std::abs(m.hip - truth.hip), std::min(0.02, on_template.hip / 2));
  EXPECT_NEAR(m.waist, truth.waist, 0.005);
  EXPECT_NEAR(m.chest, truth.chest, 0.005);
  ASSERT_EQ(rig.postures.size(), posed.size());
  EXPECT_THROW(fit_subject_rig(t, R, posed, {fitted[0]}, {}), InvalidInput);
  EXPECT_THROW(fit_subject_rig(t, R, posed, fitted, {0, 0, 0, 0}), InvalidInput);
}

}  // namespace
}  // namespace bodyshape
