// Training the S-SCAPE baseline from a database on the main method's template stage, and
// `bodyshape train|inspect|fit --method sscape` end to end (DESIGN §7).
#include "bodyshape/train/sscape_train.h"

#include <gtest/gtest.h>

#include <fstream>

#include "bodyshape/io/atomic_file.h"
#include "bodyshape/io/mesh_io.h"
#include "bodyshape/model/model.h"
#include "bodyshape/synth/database.h"
#include "bodyshape/synth/scan_set.h"
#include "fit/model_fixtures.h"
#include "json_schema.h"
#include "test_util.h"

namespace bodyshape {
namespace {

using testing::proxy_test_model;
using testing::proxy_test_sscape_model;
using testing::TempDir;

using testing::dense;

// DESIGN §7: the two methods share the joint regressor, the weights, the landmark vertices and
// the measurement template exactly (both are trained by the same template stage on the same
// database), and the baseline keeps 97 % of the variance of the standard-posture meshes only.
TEST(SscapeModelFile, SharesTheMainModelsParts) {
  const SscapeModelFile& s = proxy_test_sscape_model();
  const Model& m = proxy_test_model();
  EXPECT_EQ(s.topology, m.topology);
  EXPECT_EQ(dense(s.sscape.joint_regressor.weights), dense(m.joint_regressor.weights));
  EXPECT_EQ(dense(s.sscape.rigged.weights), dense(m.rigged.weights));
  EXPECT_EQ(s.sscape.rigged.landmark_vertex, m.rigged.landmark_vertex);
  EXPECT_EQ(s.sscape.rigged.F, m.rigged.F);
  EXPECT_EQ(s.measurement.torso_faces, m.measurement.torso_faces);
  EXPECT_EQ(s.measurement.chest, m.measurement.chest);
  EXPECT_EQ(s.measurement.waist, m.measurement.waist);
  EXPECT_EQ(s.measurement.hip, m.measurement.hip);
  EXPECT_EQ(s.sscape.num_samples, 8);  // the 8 standard-posture meshes, not all 24
  EXPECT_GE(s.sscape.variances.sum() / s.sscape.total_variance, 0.97);
  EXPECT_EQ(s.training["method"], "sscape");
  EXPECT_EQ(s.training["num_meshes"], 24);
  // The Procrustes mean of bodies that share the rest frame stays within a millimetre of the
  // plain mean the main template is.
  EXPECT_LT((s.sscape.rigged.V - m.rigged.V).rowwise().norm().maxCoeff(), 1e-3);
}

// train --method sscape, inspect, fit --method sscape --mode postures, end to end on a small
// database and two scans of a held-out subject.
TEST(SscapeCli, TrainInspectFitPostures) {
  const TempDir t;
  DatabaseOptions d;
  d.out = t / "db";
  d.subjects = 4;
  d.postures = 2;
  d.seed = 21;
  d.resolution = "proxy:female1605";
  generate_database(testing::test_factory(), d);
  const std::string assets = " --assets \"" + testing::makehuman_dir().string() + "\"";
  const std::string model = (t / "s.npz").string();
  std::string out;
  ASSERT_EQ(testing::run_cli("-q train --method sscape --database \"" + d.out.string() +
                                 "\" --out \"" + model + "\"" + assets,
                             &out),
            0)
      << out;
  EXPECT_NE(out.find("S-SCAPE"), std::string::npos) << out;
  ASSERT_EQ(testing::run_cli("inspect --json \"" + model + "\"", &out), 0) << out;
  const nlohmann::json j = nlohmann::json::parse(out);
  EXPECT_EQ(j["format"], kSscapeModelFormatName);
  EXPECT_EQ(j["pca"]["training_meshes"], 4);
  EXPECT_GE(j["pca"]["explained_variance"].get<double>(), 0.97);  // the method's default
  ASSERT_EQ(testing::run_cli("inspect \"" + model + "\"", &out), 0) << out;
  EXPECT_NE(out.find("S-SCAPE baseline model"), std::string::npos) << out;

  ScanSetOptions so;
  so.out = t / "scans";
  so.seed = 905;
  so.resolution = "proxy:female1605";
  generate_scan_set(testing::test_factory(), 2, so);
  const ScanSetFiles set = read_scan_set(so.out);
  std::string args = "-q fit --method sscape --mode postures --model \"" + model +
                     "\" --landmarks \"" + (set.dir / "truth/landmarks.json").string() +
                     "\" --out \"" + (t / "fit").string() + "\"";
  for (const auto& s : set.scans) args += " \"" + s.string() + "\"";
  ASSERT_EQ(testing::run_cli(args, &out), 0) << out;
  for (const char* f :
       {"result.json", "body_standard.ply", "frames/000.ply", "frames/001.ply", "motion.bvh"})
    EXPECT_TRUE(std::filesystem::exists(t / "fit" / f)) << f;
  nlohmann::json r;
  std::ifstream(t / "fit/result.json") >> r;
  EXPECT_EQ(r["method"], "sscape");
  EXPECT_EQ(r["mode"], "postures");
  // The baseline's result.json follows the same schema as the main method's (docs/FIT.md).
  const testing::JsonSchema schema(nlohmann::json::parse(
      read_text_file(std::filesystem::path(BODYSHAPE_SOURCE_DIR) / "docs/result.schema.json")));
  const std::vector<std::string> schema_errors = schema.errors(r);
  EXPECT_TRUE(schema_errors.empty()) << schema_errors.front();
  EXPECT_EQ(r["frames"].size(), 2u);
  EXPECT_EQ(r["frames_failed"], 0);
  const SscapeModelFile m = read_sscape_model(model);
  EXPECT_EQ(r["shape"]["coefficients"].size(), size_t(m.sscape.num_components()));
  // The reported measurements are those of the written body by the model's template.
  const Mesh body = read_mesh(t / "fit/body_standard.ply");
  const Measurements mb = measure_standard_posture(body.V, m.measurement);
  EXPECT_NEAR(r["measurements"]["height"].get<double>(), mb.height, 1e-6);
  EXPECT_NEAR(r["measurements"]["waist"].get<double>(), mb.waist, 1e-6);
  // Each frame's body is near its scan (a bare body, true landmarks).
  for (const auto& f : r["frames"]) {
    EXPECT_TRUE(f["landmarks_given"].get<bool>());
    EXPECT_LT(f["mean_distance"].get<double>(), 0.02) << f["index"];
  }
  // The wrong kind of model, and --resume: clear errors.
  const std::string main_model = (t / "m.npz").string();
  write_model(proxy_test_model(), main_model);
  std::string bad = args;
  bad.replace(bad.find(model), model.size(), main_model);
  EXPECT_EQ(testing::run_cli(bad, &out), 1);
  EXPECT_NE(out.find("main method"), std::string::npos) << out;
  EXPECT_EQ(testing::run_cli(args + " --resume", &out), 1);
  EXPECT_NE(out.find("--resume is not supported"), std::string::npos) << out;
}

}  // namespace
}  // namespace bodyshape
