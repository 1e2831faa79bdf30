// Posture invariance of the measurements: bodies posed the way all synthetic data is posed (the
// 163-bone MakeHuman skeleton) are un-posed and measured like the standard posture.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <random>

#include "bodyshape/core/error.h"
#include "bodyshape/measure/measurements.h"
#include "bodyshape/synth/population.h"
#include "bodyshape/synth/subject.h"
#include "bodyshape/synth/unpose_makehuman.h"
#include "test_util.h"

namespace bodyshape {
namespace {

const BodyFactory& factory() {
  static const BodyFactory f(testing::makehuman_dir());
  return f;
}

// Each of `count` subjects of sample_population(count, seed) in 5 postures (standard, 2 CC0
// poses, 2 random postures) is un-posed and measured; every measurement must agree over the 5
// postures within 5 mm (the same subject in any posture gives the same numbers) and lie within
// 12 mm of the measurement of the true rest body.
void check_posture_invariance(int count, std::uint64_t seed) {
  const MakeHumanUnposeModel model = make_makehuman_unpose_model(factory());
  const RiggedTemplate base = subject_template(factory(), make_subject(factory(), {}));
  const MeasurementTemplate mt = make_measurement_template(base.F, base.weights, hm08_landmarks());
  const std::vector<ShapeParameters> people = sample_population(count, seed, factory().model());
  std::mt19937_64 rng(2026);
  for (size_t s = 0; s < people.size(); ++s) {
    const Subject subject = make_subject(factory(), people[s]);
    const Measurements truth = measure_standard_posture(body_of(factory(), subject.rest).V, mt);
    const std::vector<SubjectPose> poses = {
        standard_pose(factory()), library_pose(factory(), subject, int(2 + 3 * s)),
        library_pose(factory(), subject, int(4 + 3 * s)), random_pose(factory(), subject, rng),
        random_pose(factory(), subject, rng)};
    std::array<double, 4> lo{1e9, 1e9, 1e9, 1e9}, hi{-1e9, -1e9, -1e9, -1e9}, worst{};
    for (const SubjectPose& sp : poses) {
      const Vertices posed = body_of(factory(), pose_subject(factory(), subject, sp.pose).V).V;
      const UnposeResult u = unpose(posed, model);
      const Measurements m = measure_standard_posture(u.V, mt);
      const std::array<double, 4> d = {m.height - truth.height, m.chest - truth.chest,
                                       m.waist - truth.waist, m.hip - truth.hip};
      for (size_t k = 0; k < 4; ++k) {
        lo[k] = std::min(lo[k], d[k]);
        hi[k] = std::max(hi[k], d[k]);
        worst[k] = std::max(worst[k], std::abs(d[k]));
      }
      std::printf("subject %zu %-20s height %+5.1f chest %+5.1f waist %+5.1f hip %+5.1f mm, %s\n",
                  s, sp.source.c_str(), d[0] * 1e3, d[1] * 1e3, d[2] * 1e3, d[3] * 1e3,
                  u.summary.c_str());
      EXPECT_LT(u.fit_rms, 0.002) << u.summary;
    }
    std::printf(
        "subject %zu spread over 5 postures: height %.1f chest %.1f waist %.1f hip %.1f mm\n", s,
        (hi[0] - lo[0]) * 1e3, (hi[1] - lo[1]) * 1e3, (hi[2] - lo[2]) * 1e3, (hi[3] - lo[3]) * 1e3);
    for (size_t k = 0; k < 4; ++k) {
      EXPECT_LT(hi[k] - lo[k], 0.005) << "measurement " << k << " subject " << s;
      EXPECT_LT(worst[k], 0.012) << "measurement " << k << " subject " << s;
    }
  }
  EXPECT_THROW(unpose(Vertices(base.V.topRows(100)), model), InvalidInput);
}

// Subjects not among the shape space's training bodies (another seed); the third one has the
// largest girth offsets (chest ~9 mm off the truth in every posture), so the spread, not only
// the error, is what is checked.
TEST(Unpose, MakeHumanPosedBodiesMeasureLikeTheStandardPosture) {
  check_posture_invariance(3, 77);
}

// The same check on 4 more subjects (another seed), ~1 min: run with
// --gtest_also_run_disabled_tests --gtest_filter='Unpose.DISABLED_*' (docs/RESULTS.md).
TEST(Unpose, DISABLED_MoreSubjectsMeasureLikeTheStandardPosture) {
  check_posture_invariance(4, 78);
}

}  // namespace
}  // namespace bodyshape
