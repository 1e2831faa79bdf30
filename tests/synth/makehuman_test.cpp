#include "bodyshape/synth/makehuman.h"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <iostream>
#include <limits>
#include <nlohmann/json.hpp>
#include <random>
#include <set>
#include <sstream>

#include "bodyshape/core/error.h"
#include "bodyshape/io/atomic_file.h"
#include "bodyshape/mesh/topology.h"
#include "synth_test_util.h"

namespace bodyshape {
namespace {

using testing::makehuman_dir;
using testing::shared_makehuman_model;

// An independent reference reader (iostreams, double) for the brute-force checks.
Vertices add_target_reference(Vertices V, const std::filesystem::path& file, double weight) {
  std::ifstream in(file);
  EXPECT_TRUE(in) << file;
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream ls(line);
    int i = 0;
    double x = 0, y = 0, z = 0;
    if (!(ls >> i >> x >> y >> z)) continue;
    V.row(i) += weight * 0.1 * Eigen::RowVector3d(x, y, z);
  }
  return V;
}

double weight_of(const std::vector<std::pair<std::string, double>>& w, const std::string& name) {
  for (const auto& [n, v] : w) {
    if (n == name) return v;
  }
  return 0.0;
}

double body_height(const Vertices& V) {
  return bounding_box(V.topRows(kMakeHumanBodyVertexCount)).extent().y();
}

// --- .target reader -------------------------------------------------------------------------

TEST(MakeHumanTarget, ParsesCommentsFormatsAndScale) {
  testing::TempDir dir;
  const auto file = dir / "t.target";
  write_text_atomic(file, "# comment\n\n3 1 -2 .5\r\n  7\t-.25 0 +1e-1  \n# end\n");
  const Target t = read_target(file, 10);
  ASSERT_EQ(t.size(), 2);
  EXPECT_EQ(t.index, (std::vector<int>{3, 7}));
  EXPECT_FLOAT_EQ(t.delta(0, 0), 0.1f);
  EXPECT_FLOAT_EQ(t.delta(0, 1), -0.2f);
  EXPECT_FLOAT_EQ(t.delta(0, 2), 0.05f);
  EXPECT_FLOAT_EQ(t.delta(1, 0), -0.025f);
  EXPECT_FLOAT_EQ(t.delta(1, 2), 0.01f);
  Vertices V = Vertices::Zero(10, 3);
  t.accumulate(2.0, V);
  EXPECT_NEAR(V(3, 1), -0.4, 1e-7);
  EXPECT_NEAR(V(7, 0), -0.05, 1e-7);
  EXPECT_EQ(V.row(0).norm(), 0.0);
}

TEST(MakeHumanTarget, EmptyTargetIsValid) {
  testing::TempDir dir;
  write_text_atomic(dir / "e.target", "# only a header\n");
  EXPECT_EQ(read_target(dir / "e.target").size(), 0);
}

TEST(MakeHumanTarget, RejectsBadLinesWithPathAndLine) {
  testing::TempDir dir;
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"1 0 0 0\n19158 0 0 0\n", ":2: vertex index 19158 outside"},
      {"-1 0 0 0\n", ":1: vertex index -1 outside"},
      {"# c\n5 0 nan 0\n", ":2: non-finite"},
      {"5 0 inf 0\n", ":1: non-finite"},
      {"5 0 0\n", ":1: expected 'index dx dy dz'"},
      {"5 0 0 0 0\n", ":1: expected 'index dx dy dz'"},
      {"5 0 x 0\n", ":1: bad coordinate 'x'"},
      {"5.5 0 0 0\n", ":1: bad vertex index"},
  };
  for (const auto& [text, expected] : cases) {
    const auto file = dir / "bad.target";
    write_text_atomic(file, text);
    try {
      read_target(file);
      ADD_FAILURE() << "no error for " << text;
    } catch (const IOError& e) {
      EXPECT_NE(std::string(e.what()).find(file.string() + expected), std::string::npos)
          << e.what();
    }
  }
  EXPECT_THROW(read_target(dir / "missing.target"), IOError);
}

TEST(MakeHumanTarget, RealFileFirstEntryInMetres) {
  const Target t = read_target(makehuman_dir() / "targets/torso/torso-scale-depth-decr.target");
  ASSERT_GT(t.size(), 1000);
  EXPECT_EQ(t.index[0], 753);  // file: "753 0 0 -.002"
  EXPECT_FLOAT_EQ(t.delta(0, 2), -0.0002f);
}

TEST(MakeHumanBase, TheBaseBodyIsTheBodyGroupInMetres) {
  const BaseBody b = read_base_body(makehuman_dir());
  ASSERT_EQ(b.mesh.V.rows(), kMakeHumanVertexCount);
  const Mesh body = b.body();
  EXPECT_EQ(body.V.rows(), kMakeHumanBodyVertexCount);
  EXPECT_EQ(body.F.maxCoeff(), kMakeHumanBodyVertexCount - 1);
  const double height = body.V.col(1).maxCoeff() - body.V.col(1).minCoeff();
  EXPECT_GT(height, 1.4);  // a standing adult in metres, not decimetres
  EXPECT_LT(height, 2.1);
}

TEST(MakeHumanBase, AWrongBaseMeshIsAnErrorNamingTheFile) {
  const testing::TempDir dir;
  std::filesystem::create_directories(dir / "base");
  {
    std::ofstream f(dir / "base" / "base.obj");
    f << "v 0 0 0\nv 1 0 0\nv 0 1 0\ng body\nf 1 2 3\n";
  }
  try {
    read_base_body(dir.path());
    FAIL() << "no exception";
  } catch (const IOError& e) {
    EXPECT_NE(std::string(e.what()).find("base.obj"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("19158"), std::string::npos) << e.what();
  }
  EXPECT_THROW(read_base_body(dir / "missing"), IOError);
}

// --- Macro rules ----------------------------------------------------------------------------

TEST(MakeHumanMacro, AgeMappingMatchesMakeHuman) {
  EXPECT_DOUBLE_EQ(age_years(0.0), 1.0);
  EXPECT_DOUBLE_EQ(age_years(0.1875), 10.0);
  EXPECT_DOUBLE_EQ(age_years(0.5), 25.0);
  EXPECT_DOUBLE_EQ(age_years(1.0), 90.0);
  for (double y : {1.0, 5.0, 20.0, 25.0, 40.0, 65.0, 90.0}) {
    EXPECT_NEAR(age_years(age_from_years(y)), y, 1e-12);
  }
  EXPECT_THROW(age_from_years(0.5), InvalidInput);
  EXPECT_THROW(age_from_years(91), InvalidInput);
}

TEST(MakeHumanMacro, ProductRuleHandComputedCases) {
  // Case 1: female = 0.7, old = 2·0.75 − 1 = 0.5, maxmuscle = 2·0.8 − 1 = 0.6,
  // minweight = 1 − 2·0.4 = 0.2 → 0.7·0.5·0.6·0.2 = 0.042.
  MacroParameters p1;
  p1.gender = 0.3;
  p1.age = 0.75;
  p1.muscle = 0.8;
  p1.weight = 0.4;
  const auto w1 = macro_target_weights(p1);
  EXPECT_NEAR(weight_of(w1, "macrodetails/universal-female-old-maxmuscle-minweight.target"), 0.042,
              1e-12);
  // young = 1 − old = 0.5, averagemuscle = 1 − 0.6 = 0.4, averageweight = 0.8:
  // male·young·averagemuscle·averageweight = 0.3·0.5·0.4·0.8 = 0.048.
  EXPECT_NEAR(weight_of(w1, "macrodetails/universal-male-young-averagemuscle-averageweight.target"),
              0.048, 1e-12);

  // Case 2: a = 0.25 < 0.5: young = (0.25 − 0.1875)/0.3125 = 0.2, child = min(1, 0.25/0.1875)
  // − young = 0.8, baby = 0; male = 0.6; african = 0.5/(0.5+0.3+0.2) = 0.5 → 0.5·0.6·0.8 = 0.24.
  MacroParameters p2;
  p2.gender = 0.6;
  p2.age = 0.25;
  p2.african = 0.5;
  p2.asian = 0.3;
  p2.caucasian = 0.2;
  const auto w2 = macro_target_weights(p2);
  EXPECT_NEAR(weight_of(w2, "macrodetails/african-male-child.target"), 0.24, 1e-12);
  EXPECT_NEAR(weight_of(w2, "macrodetails/asian-female-young.target"), 0.3 * 0.4 * 0.2, 1e-12);
  EXPECT_EQ(weight_of(w2, "macrodetails/african-male-baby.target"), 0.0);

  // Case 3: male 0.9, old = 0.2 → young 0.8, averagemuscle 1, minweight = 1 − 0.6 = 0.4,
  // maxheight = 2·0.85 − 1 = 0.7 → 0.9·0.8·1·0.4·0.7 = 0.2016.
  MacroParameters p3;
  p3.gender = 0.9;
  p3.age = 0.6;
  p3.weight = 0.3;
  p3.height = 0.85;
  const auto w3 = macro_target_weights(p3);
  EXPECT_NEAR(
      weight_of(w3, "macrodetails/height/male-young-averagemuscle-minweight-maxheight.target"),
      0.2016, 1e-12);
  EXPECT_EQ(
      weight_of(w3, "macrodetails/height/male-young-averagemuscle-minweight-minheight.target"),
      0.0);

  // Breast (MakeHuman's cup/firmness macro): g = 0 → female 1, young 1, averagemuscle and
  // averageweight 1, cup 0.8 → maxcup 0.6, firmness 0.5 → averagefirmness 1 → 0.6.
  MacroParameters p4;
  p4.gender = 0.0;
  p4.breast_size = 0.8;
  EXPECT_NEAR(weight_of(macro_target_weights(p4),
                        "breast/female-young-averagemuscle-averageweight-maxcup-averagefirmness"
                        ".target"),
              0.6, 1e-12);

  // No zero weights are listed.
  for (const auto& [n, w] : w1) EXPECT_NE(w, 0.0) << n;
}

TEST(MakeHumanMacro, FactorFamiliesArePartitionsOfUnity) {
  // Σ over the universal targets (all gender × age × muscle × weight combinations) is 1, and
  // so is Σ over the ethnic × gender × age targets, for any parameters.
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (int trial = 0; trial < 20; ++trial) {
    MacroParameters p;
    p.gender = u(rng);
    p.age = u(rng);
    p.muscle = u(rng);
    p.weight = u(rng);
    p.african = u(rng);
    p.asian = u(rng);
    p.caucasian = u(rng);
    double universal = 0, ethnic = 0;
    for (const auto& [name, w] : macro_target_weights(p)) {
      EXPECT_GT(w, 0.0);
      if (name.starts_with("macrodetails/universal-")) universal += w;
      if (name.find('/', 13) == std::string::npos && !name.starts_with("macrodetails/universal-") &&
          name.starts_with("macrodetails/")) {
        ethnic += w;
      }
    }
    EXPECT_NEAR(universal, 1.0, 1e-12);
    EXPECT_NEAR(ethnic, 1.0, 1e-12);
  }
}

TEST(MakeHumanMacro, NamesMatchTheFilesOnDisk) {
  const auto targets = makehuman_dir() / "targets";
  std::set<std::string> on_disk;
  for (const auto& e : std::filesystem::recursive_directory_iterator(targets / "macrodetails")) {
    if (e.path().extension() == ".target") {
      on_disk.insert(std::filesystem::relative(e.path(), targets).generic_string());
    }
  }
  for (const auto& e : std::filesystem::directory_iterator(targets / "breast")) {
    const auto name = e.path().filename().string();
    if (name.find("cup-") != std::string::npos) on_disk.insert("breast/" + name);
  }
  const auto& names = macro_target_names();
  const std::set<std::string> generated(names.begin(), names.end());
  EXPECT_EQ(generated.size(), names.size());
  EXPECT_EQ(names.size(), 72u + 24u + 144u + 108u + 216u);
  EXPECT_EQ(generated, on_disk);
}

TEST(MakeHumanMacro, InvalidValuesAreRejected) {
  MacroParameters p;
  p.gender = 1.2;
  EXPECT_THROW(macro_target_weights(p), InvalidInput);
  p = MacroParameters{};
  p.height = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(macro_target_weights(p), InvalidInput);
  p = MacroParameters{};
  p.african = p.asian = p.caucasian = 0.0;
  EXPECT_THROW(macro_target_weights(p), InvalidInput);
}

TEST(MakeHumanParameters, JsonRoundTrip) {
  ShapeParameters p;
  p.macro.gender = 0.123456789012345678;
  p.macro.age = 0.7;
  p.macro.caucasian = 0.25;
  p.modifiers["torso/torso-scale-depth-decr|incr"] = -0.3;
  p.modifiers["hip/hip-waist-down|up"] = 0.125;
  const nlohmann::json j = p;
  const auto q = nlohmann::json::parse(j.dump()).get<ShapeParameters>();
  EXPECT_EQ(q.macro.gender, p.macro.gender);
  EXPECT_EQ(q.macro.age, p.macro.age);
  EXPECT_EQ(q.macro.caucasian, p.macro.caucasian);
  EXPECT_EQ(q.macro.breast_size, p.macro.breast_size);
  EXPECT_EQ(q.modifiers, p.modifiers);
  EXPECT_THROW((nlohmann::json{{"macro", {{"gendr", 0.5}}}}.get<ShapeParameters>()), InvalidInput);
  EXPECT_THROW((nlohmann::json{{"macro", {{"gender", "x"}}}}.get<ShapeParameters>()), InvalidInput);
}

// --- The model ------------------------------------------------------------------------------

TEST(MakeHumanModelTest, BaseMeshAndBody) {
  const auto& model = shared_makehuman_model();
  const Mesh& base = model.base_mesh();
  EXPECT_EQ(base.num_vertices(), kMakeHumanVertexCount);
  EXPECT_EQ(model.body_vertex_count(), 13380);
  const Faces& F = model.body_faces();
  // 13378 quads of group `body`, each split in two.
  EXPECT_EQ(F.rows(), 2 * 13378);
  EXPECT_GE(F.minCoeff(), 0);
  EXPECT_LT(F.maxCoeff(), 13380);
  // The body is one closed surface (DESIGN §8: closed quad mesh).
  EXPECT_TRUE(boundary_loops(F).empty());
  int components = 0;
  connected_components(F, 13380, &components);
  std::cout << "[ measured ] body: " << F.rows() << " triangles, " << components
            << " connected components, " << boundary_loops(F).size() << " boundary loops\n";
  // Base body is ~1.7 m tall (decimetres scaled to metres), Y up, facing +Z.
  const auto box = bounding_box(base.V.topRows(13380));
  std::cout << "[ measured ] base body bbox extent (m): " << box.extent().transpose() << "\n";
  EXPECT_GT(box.extent().y(), 1.5);
  EXPECT_LT(box.extent().y(), 1.9);
  // Outward orientation: the normals of the front of the chest point towards +Z.
  const Normals N = vertex_normals(base.V, F);
  Eigen::Index front = 0;
  base.V.topRows(13380).col(2).maxCoeff(&front);
  EXPECT_GT(N(front, 2), 0.5);
}

TEST(MakeHumanModelTest, NeutralIsBasePlusSixEthnicYoungTargets) {
  // The truth of MakeHuman's data: neutral weights are non-zero for the two universal
  // young/average/average targets (empty files) and the six ethnic young targets (1/6 each);
  // the body is base + Σ of those, not base itself.
  const auto& model = shared_makehuman_model();
  const auto w = model.target_weights(ShapeParameters{});
  std::set<std::string> names;
  for (const auto& [n, v] : w) names.insert(n);
  const std::set<std::string> expected = {
      "macrodetails/universal-female-young-averagemuscle-averageweight.target",
      "macrodetails/universal-male-young-averagemuscle-averageweight.target",
      "macrodetails/african-female-young.target",
      "macrodetails/african-male-young.target",
      "macrodetails/asian-female-young.target",
      "macrodetails/asian-male-young.target",
      "macrodetails/caucasian-female-young.target",
      "macrodetails/caucasian-male-young.target"};
  EXPECT_EQ(names, expected);
  EXPECT_EQ(model.target("macrodetails/universal-female-young-averagemuscle-averageweight.target")
                ->size(),
            0);
  EXPECT_EQ(
      model.target("macrodetails/universal-male-young-averagemuscle-averageweight.target")->size(),
      0);

  const Vertices V = model.shape(ShapeParameters{});
  Vertices ref = model.base_mesh().V;
  for (const char* e : {"african", "asian", "caucasian"}) {
    for (const char* g : {"female", "male"}) {
      ref = add_target_reference(
          ref,
          makehuman_dir() / "targets/macrodetails" / (std::string(e) + "-" + g + "-young.target"),
          1.0 / 6.0);
    }
  }
  const double err = (V - ref).rowwise().norm().maxCoeff();
  const double moved = (V - model.base_mesh().V).topRows(13380).rowwise().norm().maxCoeff();
  std::cout << "[ measured ] neutral vs base + ethnic/6: max |diff| " << err
            << " m; neutral vs base.obj: max body displacement " << moved << " m\n";
  EXPECT_LT(err, 1e-6);
  EXPECT_GT(moved, 0.01);  // base.obj itself is not the neutral body
}

TEST(MakeHumanModelTest, ShapeEqualsBruteForceSumOfTargets) {
  const auto& model = shared_makehuman_model();
  ShapeParameters p;
  p.macro.gender = 0.2;
  p.macro.age = 0.7;
  p.macro.muscle = 0.65;
  p.macro.weight = 0.3;
  p.macro.height = 0.8;
  p.macro.proportions = 0.35;
  p.macro.african = 0.2;
  p.macro.asian = 0.5;
  p.macro.caucasian = 0.3;
  p.macro.breast_size = 0.7;
  p.macro.breast_firmness = 0.2;
  p.modifiers["torso/torso-scale-depth-decr|incr"] = -0.4;
  p.modifiers["measure/measure-waist-circ-decr|incr"] = 0.6;
  Vertices ref = model.base_mesh().V;
  const auto w = model.target_weights(p);
  EXPECT_GT(w.size(), 20u);
  for (const auto& [name, weight] : w) {
    ref = add_target_reference(ref, makehuman_dir() / "targets" / name, weight);
  }
  EXPECT_NEAR(weight_of(w, "torso/torso-scale-depth-decr.target"), 0.4, 1e-15);
  EXPECT_NEAR(weight_of(w, "measure/measure-waist-circ-incr.target"), 0.6, 1e-15);
  EXPECT_LT((model.shape(p) - ref).rowwise().norm().maxCoeff(), 1e-6);
}

TEST(MakeHumanModelTest, HeightIncreasesMonotonicallyWithHeightVariable) {
  const auto& model = shared_makehuman_model();
  struct Setting {
    double gender, age, weight, muscle;
  };
  for (const Setting s :
       {Setting{0.0, 0.5, 0.5, 0.5}, Setting{1.0, 0.5, 0.5, 0.5}, Setting{0.0, 0.8, 0.8, 0.3},
        Setting{1.0, 0.7, 0.2, 0.9}, Setting{0.5, 0.45, 0.6, 0.6}}) {
    double previous = 0.0;
    std::ostringstream trace;
    for (int k = 0; k <= 10; ++k) {
      ShapeParameters p;
      p.macro.gender = s.gender;
      p.macro.age = s.age;
      p.macro.weight = s.weight;
      p.macro.muscle = s.muscle;
      p.macro.height = 0.1 * k;
      const double h = body_height(model.shape(p));
      trace << h << " ";
      if (k > 0) EXPECT_GT(h, previous + 1e-3) << "height " << 0.1 * k << ": " << trace.str();
      previous = h;
    }
    std::cout << "[ measured ] g=" << s.gender << " a=" << s.age
              << " heights h=0..1: " << trace.str() << "\n";
  }
}

TEST(MakeHumanModelTest, DetailModifiersOfRequiredGroupsAreAvailableAndLinear) {
  const auto& model = shared_makehuman_model();
  for (const char* g : {"torso", "hip", "stomach", "buttocks", "breast", "armslegs", "measure"}) {
    // Every modifier the JSON lists for the group has its target files.
    size_t listed = 0;
    for (const auto& m :
         read_detail_modifiers({makehuman_dir() / "modifiers/modeling_modifiers.json",
                                makehuman_dir() / "modifiers/measurement_modifiers.json"})) {
      if (m.group == g) ++listed;
    }
    EXPECT_GT(listed, 0u) << g;
    EXPECT_EQ(model.modifier_names(g).size(), listed) << g;
  }
  EXPECT_EQ(model.modifier_names("measure").size(), 20u);
  // v = −0.5 applies 0.5·decr; v = 0.75 applies 0.75·incr, relative to the same macro body.
  const std::string name = "hip/hip-scale-horiz-decr|incr";
  const auto& m = model.modifier(name);
  EXPECT_EQ(m.decr_target, "hip/hip-scale-horiz-decr.target");
  EXPECT_EQ(m.incr_target, "hip/hip-scale-horiz-incr.target");
  const Vertices V0 = model.shape(ShapeParameters{});
  for (const double v : {-0.5, 0.75}) {
    ShapeParameters p;
    p.modifiers[name] = v;
    Vertices expected = V0;
    model.target(v < 0 ? m.decr_target : m.incr_target)->accumulate(std::abs(v), expected);
    EXPECT_LT((model.shape(p) - expected).cwiseAbs().maxCoeff(), 1e-12);
    EXPECT_GT((model.shape(p) - V0).cwiseAbs().maxCoeff(), 1e-3);
  }
  ShapeParameters bad;
  bad.modifiers["hip/no-such-modifier"] = 0.1;
  EXPECT_THROW(model.shape(bad), InvalidInput);
  bad.modifiers = {{name, 1.5}};
  EXPECT_THROW(model.shape(bad), InvalidInput);
}

TEST(MakeHumanModelTest, BodyMeshIsTheBodyRows) {
  const auto& model = shared_makehuman_model();
  ShapeParameters p;
  p.macro.weight = 0.9;
  const Mesh body = model.body_mesh(p);
  EXPECT_EQ(body.num_vertices(), 13380);
  EXPECT_EQ(body.F, model.body_faces());
  EXPECT_EQ(body.V, model.shape(p).topRows(13380));
  EXPECT_TRUE(body.V.allFinite());
}

TEST(MakeHumanModelTest, MissingAssetsGiveIOError) {
  testing::TempDir dir;
  EXPECT_THROW(MakeHumanModel{dir.path()}, IOError);
}

}  // namespace
}  // namespace bodyshape
