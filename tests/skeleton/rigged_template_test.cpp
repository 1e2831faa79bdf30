#include "bodyshape/skeleton/rigged_template.h"

#include <gtest/gtest.h>

#include <array>

#include "makehuman_fixture.h"

namespace bodyshape {
namespace {

// The hm08 body with its collapsed weights and skeleton, as a RiggedTemplate.
RiggedTemplate base_template() {
  const testing::MakeHumanData& mh = testing::makehuman_data();
  RiggedTemplate t;
  t.V = mh.V.topRows(testing::kBodyVertices);
  t.F = mh.body_faces;
  t.skeleton = mh.skeleton;
  t.weights = mh.weights17.topRows(testing::kBodyVertices);
  t.landmark_vertex = hm08_landmarks().vertex;
  return t;
}

TEST(BodyParts, LandmarksAndExtremitiesLieInTheirPartsAndTheSidesMirror) {
  const RiggedTemplate t = base_template();
  const std::vector<BodyPart> part = body_parts(t);
  ASSERT_EQ(part.size(), size_t(t.V.rows()));
  const auto of = [&](Eigen::Index v) { return part[size_t(v)]; };
  const auto landmark = [&](const char* name) {
    return of(t.landmark_vertex[size_t(landmark_index(name))]);
  };

  // Every part is present, and each side of a limb has as many vertices as the other (the base
  // body is symmetric), within 1 %.
  std::array<std::array<int, 2>, kNumBodyParts> count{};
  for (Eigen::Index v = 0; v < t.V.rows(); ++v) ++count[size_t(of(v))][t.V(v, 0) > 0 ? 0 : 1];
  for (int p = 0; p < kNumBodyParts; ++p) {
    const int n = count[size_t(p)][0] + count[size_t(p)][1];
    EXPECT_GT(n, 50) << kBodyPartNames[size_t(p)];
    if (p != int(BodyPart::kHead) && p != int(BodyPart::kTorso))
      EXPECT_NEAR(count[size_t(p)][0], count[size_t(p)][1], 0.01 * n) << kBodyPartNames[size_t(p)];
  }

  EXPECT_EQ(landmark("head_top"), BodyPart::kHead);
  EXPECT_EQ(landmark("navel"), BodyPart::kTorso);
  for (const char* side : {"_l", "_r"}) {
    const std::string s = side;
    const BodyPart elbow = landmark(("elbow" + s).c_str());
    EXPECT_TRUE(elbow == BodyPart::kUpperArm || elbow == BodyPart::kForearm) << s;
    const BodyPart wrist = landmark(("wrist" + s).c_str());
    EXPECT_TRUE(wrist == BodyPart::kForearm || wrist == BodyPart::kHand) << s;
    const BodyPart knee = landmark(("knee" + s).c_str());
    EXPECT_TRUE(knee == BodyPart::kThigh || knee == BodyPart::kShin) << s;
    const BodyPart ankle = landmark(("ankle" + s).c_str());
    EXPECT_TRUE(ankle == BodyPart::kShin || ankle == BodyPart::kFoot) << s;
  }
  // The fingertips (furthest out to each side in the A-pose) are hand, the toes (furthest
  // forward at the floor) foot.
  Eigen::Index left = 0, right = 0, toe = 0;
  for (Eigen::Index v = 0; v < t.V.rows(); ++v) {
    if (t.V(v, 0) > t.V(left, 0)) left = v;
    if (t.V(v, 0) < t.V(right, 0)) right = v;
    if (t.V(v, 1) < t.skeleton.joints(joint::kAnkleL, 1) && t.V(v, 2) > t.V(toe, 2)) toe = v;
  }
  EXPECT_EQ(of(left), BodyPart::kHand);
  EXPECT_EQ(of(right), BodyPart::kHand);
  EXPECT_EQ(of(toe), BodyPart::kFoot);
}

}  // namespace
}  // namespace bodyshape
