#include "bodyshape/skeleton/joint_regressor.h"

#include <gtest/gtest.h>

#include "bodyshape/core/error.h"
#include "bodyshape/synth/population.h"
#include "bodyshape/synth/subject.h"
#include "test_util.h"

namespace bodyshape {
namespace {

TEST(JointRegressor, PredictsTheJointsOfHeldOutSubjects) {
  const BodyFactory factory(testing::makehuman_dir());
  const auto people = sample_population(24, 5, factory.model());
  const Subject base = make_subject(factory, ShapeParameters{});
  const RiggedTemplate t = subject_template(factory, base);
  std::vector<Vertices> meshes;
  std::vector<Skeleton> joints;
  for (int s = 0; s < 20; ++s) {
    const Subject subject = make_subject(factory, people[size_t(s)]);
    meshes.push_back(subject.rest.topRows(kMakeHumanBodyVertexCount));
    joints.push_back(subject.skeleton);
  }
  const JointRegressor R = train_joint_regressor(meshes, joints, t.V, t.skeleton);
  // Rows are affine (sum to 1): translating a body translates its joints exactly.
  for (int j = 0; j < kNumJoints; ++j) EXPECT_NEAR(R.weights.row(j).sum(), 1.0, 1e-9);
  const Eigen::RowVector3d shift(0.3, -1.2, 2.0);
  const Skeleton a = R.apply(meshes[0]), b = R.apply(Vertices(meshes[0].rowwise() + shift));
  EXPECT_LT(((b.joints.rowwise() - shift) - a.joints).cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_THROW(R.apply(meshes[0].topRows(10)), InvalidInput);
  double worst = 0, mean = 0;
  for (int s = 20; s < 24; ++s) {
    const Subject subject = make_subject(factory, people[size_t(s)]);
    const Skeleton got = R.apply(subject.rest.topRows(kMakeHumanBodyVertexCount));
    const Eigen::VectorXd err = (got.joints - subject.skeleton.joints).rowwise().norm();
    worst = std::max(worst, err.maxCoeff());
    mean += err.mean() / 4;
  }
  std::printf("joint regressor on 4 held-out subjects: mean %.2f mm, max %.2f mm\n", mean * 1000,
              worst * 1000);
  EXPECT_LT(mean, 0.005);
  EXPECT_LT(worst, 0.02);
}

}  // namespace
}  // namespace bodyshape
