// Un-posing with the template's 17-bone skinning: a subject posed by its own skinning is brought
// back to the standard posture exactly.
#include "bodyshape/fit/unpose.h"

#include <gtest/gtest.h>

#include <random>

#include "bodyshape/core/error.h"
#include "bodyshape/measure/measurements.h"
#include "bodyshape/skeleton/posture_sampling.h"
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

}  // namespace
}  // namespace bodyshape
