#include "bodyshape/landmarks/landmarks.h"

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <set>

#include "bodyshape/core/error.h"
#include "bodyshape/io/atomic_file.h"
#include "bodyshape/io/mesh_io.h"
#include "bodyshape/synth/makehuman.h"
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
