#include "bodyshape/landmarks/landmarks.h"

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <set>

#include "bodyshape/core/error.h"
#include "bodyshape/io/atomic_file.h"
#include "bodyshape/io/mesh_io.h"
#include "bodyshape/synth/makehuman.h"
#include "skeleton/makehuman_fixture.h"
#include "test_util.h"

namespace bodyshape {
namespace {

TEST(Landmarks, TreeIsASpanningTreeOfTheFourteenLandmarks) {
  // 13 edges over 14 nodes, connected (union-find) ⇒ a tree.
  std::array<int, kNumLandmarks> parent{};
  for (int k = 0; k < kNumLandmarks; ++k) parent[size_t(k)] = k;
  auto find = [&](int x) {
    while (parent[size_t(x)] != x) x = parent[size_t(x)];
    return x;
  };
  for (auto [a, b] : kLandmarkTree) {
    ASSERT_NE(find(a), find(b)) << "cycle at edge " << a << "-" << b;
    parent[size_t(find(a))] = find(b);
  }
  for (int k = 1; k < kNumLandmarks; ++k) EXPECT_EQ(find(k), find(0));
  EXPECT_EQ(landmark_index("navel"), 2);
  EXPECT_EQ(landmark_index("nose"), -1);
}

TEST(Landmarks, Hm08LandmarksAreOnTheBodyAndMirrorLeftRight) {
  const TemplateLandmarks& t = hm08_landmarks();
  EXPECT_EQ(t.num_vertices, 13380);
  std::set<int> unique(t.vertex.begin(), t.vertex.end());
  EXPECT_EQ(unique.size(), size_t(kNumLandmarks));
  const BaseBody base = read_base_body(testing::makehuman_dir());
  const LandmarkPositions P = landmark_positions(base.mesh.V, t);
  // The figure faces +Z with its left at +X: every _l landmark has x > 0 and mirrors its _r.
  for (int k = 4; k < kNumLandmarks; k += 2) {
    EXPECT_GT(P(k, 0), 0.05) << kLandmarkNames[size_t(k)];
    EXPECT_LT(P(k + 1, 0), -0.05) << kLandmarkNames[size_t(k + 1)];
    EXPECT_NEAR(P(k, 0), -P(k + 1, 0), 1e-4);
    EXPECT_NEAR(P(k, 1), P(k + 1, 1), 1e-4);
    EXPECT_NEAR(P(k, 2), P(k + 1, 2), 1e-4);
  }
  // Midline landmarks on the midline; vertical order head > sternum > navel > crotch > knee >
  // ankle.
  for (int k = 0; k < 4; ++k) EXPECT_LT(std::abs(P(k, 0)), 0.01) << kLandmarkNames[size_t(k)];
  EXPECT_GT(P(0, 1), P(1, 1));
  EXPECT_GT(P(1, 1), P(2, 1));
  EXPECT_GT(P(2, 1), P(3, 1));
  EXPECT_GT(P(3, 1), P(10, 1));
  EXPECT_GT(P(10, 1), P(12, 1));
  // Arms: acromion above elbow above wrist; the acromion is about shoulder height.
  EXPECT_GT(P(4, 1), P(6, 1));
  EXPECT_GT(P(6, 1), P(8, 1));
  EXPECT_NEAR(P(4, 1), P(1, 1), 0.05);
  // Measurement levels: hip < waist < chest, all between crotch and sternum.
  const double hip = base.mesh.V(t.hip_level, 1), waist = base.mesh.V(t.waist_level, 1),
               chest = base.mesh.V(t.chest_level, 1);
  EXPECT_LT(P(3, 1), hip);
  EXPECT_LT(hip, waist);
  EXPECT_LT(waist, chest);
  EXPECT_LT(chest, P(1, 1));
}

// Each landmark against its anatomical definition (docs/LANDMARKS.md) relative to the joints
// of the 17-bone skeleton on the neutral base body (metres; Y up, facing +Z, the left at +X).
TEST(Landmarks, Hm08LandmarksSitWhereTheirAnatomySays) {
  const testing::MakeHumanData& mh = testing::makehuman_data();
  const LandmarkPositions P = landmark_positions(mh.V, hm08_landmarks());
  const auto J = [&](int j) -> Eigen::Vector3d { return mh.skeleton.joints.row(j).transpose(); };
  const auto L = [&](int k) -> Eigen::Vector3d { return P.row(k).transpose(); };
  const double top = mh.V.topRows(testing::kBodyVertices).col(1).maxCoeff();
  EXPECT_NEAR(L(0).y(), top, 1e-9) << "head_top: the highest point of the skull";
  // Suprasternale: the front of the base of the neck, near the shoulders joint's level.
  EXPECT_LT(std::abs(L(1).y() - J(joint::kShoulders).y()), 0.03);
  EXPECT_GT(L(1).z() - J(joint::kShoulders).z(), 0.03);
  // Omphalion: on the belly, between the hips and the shoulders.
  EXPECT_GT(L(2).y(), J(joint::kHips).y());
  EXPECT_LT(L(2).y(), L(1).y());
  EXPECT_GT(L(2).z() - J(joint::kHips).z(), 0.08);
  // Crotch: below the hip joints, between them front to back.
  EXPECT_LT(L(3).y(), J(joint::kThighL).y());
  EXPECT_LT(std::abs(L(3).z() - J(joint::kThighL).z()), 0.03);
  for (int side = 0; side < 2; ++side) {
    const double sgn = side == 0 ? 1 : -1;
    const int sh = side == 0 ? joint::kShoulderL : joint::kShoulderR;
    const int el = side == 0 ? joint::kElbowL : joint::kElbowR;
    const int ha = side == 0 ? joint::kHandL : joint::kHandR;
    const int kn = side == 0 ? joint::kKneeL : joint::kKneeR;
    const int an = side == 0 ? joint::kAnkleL : joint::kAnkleR;
    const std::string s = side == 0 ? "_l" : "_r";
    // Acromion: the lateral tip of the shoulder, on top of the shoulder joint.
    const Eigen::Vector3d acromion = L(4 + side) - J(sh);
    EXPECT_GT(acromion.y(), 0.02) << "acromion" << s;
    EXPECT_LT(acromion.y(), 0.06) << "acromion" << s;
    EXPECT_LT(Eigen::Vector2d(acromion.x(), acromion.z()).norm(), 0.04) << "acromion" << s;
    // Olecranon: at the elbow joint's level along the arm, behind the joint.
    const Eigen::Vector3d axis =
        ((J(el) - J(sh)).normalized() + (J(ha) - J(el)).normalized()).normalized();
    const Eigen::Vector3d elbow = L(6 + side) - J(el);
    EXPECT_LT(std::abs(elbow.dot(axis)), 0.02) << "elbow" << s;
    EXPECT_LT(elbow.z(), -0.015) << "elbow" << s;
    // Ulnar styloid: at the wrist joint's level along the forearm, on its surface.
    const Eigen::Vector3d wrist = L(8 + side) - J(ha);
    EXPECT_LT(std::abs(wrist.dot((J(ha) - J(el)).normalized())), 0.02) << "wrist" << s;
    EXPECT_LT(wrist.norm(), 0.04) << "wrist" << s;
    // Patella: in front of the knee joint, near its level.
    const Eigen::Vector3d knee = L(10 + side) - J(kn);
    EXPECT_LT(std::abs(knee.y()), 0.04) << "knee" << s;
    EXPECT_GT(knee.z(), 0.03) << "knee" << s;
    // Lateral malleolus: at the ankle joint's height, on its outer side, not on the foot.
    const Eigen::Vector3d ankle = L(12 + side) - J(an);
    EXPECT_LT(std::abs(ankle.y()), 0.02) << "ankle" << s;
    EXPECT_GT(sgn * ankle.x(), 0.02) << "ankle" << s;
    EXPECT_LT(std::abs(ankle.z()), 0.03) << "ankle" << s;
  }
}

TEST(Landmarks, FileRoundTripIsExactAndUnitsConvert) {
  testing::TempDir dir;
  LandmarkPositions a = LandmarkPositions::Random(), b = LandmarkPositions::Random();
  write_landmarks(dir / "one.json", {a});
  auto r = read_landmarks(dir / "one.json");
  ASSERT_EQ(r.size(), 1u);
  EXPECT_EQ(r[0], a);
  write_landmarks(dir / "two.json", {a, b});
  r = read_landmarks(dir / "two.json");
  ASSERT_EQ(r.size(), 2u);
  EXPECT_EQ(r[1], b);
  std::string text = read_text_file(dir / "one.json");
  text.replace(text.find("\"m\""), 3, "\"mm\"");
  write_text_atomic(dir / "mm.json", text);
  r = read_landmarks(dir / "mm.json");
  EXPECT_NEAR(r[0](3, 1), a(3, 1) * 0.001, 1e-15);
}

void expect_error(const std::filesystem::path& p, const std::string& text,
                  const std::string& phrase) {
  write_text_atomic(p, text);
  try {
    read_landmarks(p);
    ADD_FAILURE() << "no error for: " << text;
  } catch (const IOError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find(p.string()), std::string::npos) << what;
    EXPECT_NE(what.find(phrase), std::string::npos) << what;
  }
}

TEST(Landmarks, BadFilesGetSpecificErrors) {
  testing::TempDir dir;
  const auto p = dir / "bad.json";
  write_landmarks(p, {LandmarkPositions::Zero()});
  const std::string good = read_text_file(p);
  expect_error(p, "{", "not valid JSON");
  expect_error(p, "{\"units\": \"m\"}", "neither \"landmarks\" nor \"frames\"");
  nlohmann::json missing = nlohmann::json::parse(good);
  missing["landmarks"].erase("navel");
  expect_error(p, missing.dump(), "landmark \"navel\" missing");
  std::string unknown = good;
  unknown.replace(unknown.find("\"navel\""), 7, "\"belly\"");
  expect_error(p, unknown, "unknown landmark \"belly\"");
  std::string units = good;
  units.replace(units.find("\"m\""), 3, "\"in\"");
  expect_error(p, units, "\"units\" must be");
  expect_error(p, "{\"landmarks\": {\"head_top\": [1, 2]}}", "must be [x, y, z]");
  EXPECT_THROW(read_template_landmarks(dir / "missing.json"), IOError);
}

}  // namespace
}  // namespace bodyshape
