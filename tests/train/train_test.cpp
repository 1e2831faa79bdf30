// Training the main method's model on a small database: the parts it learns, the subject lists,
// bone heat weights and `bodyshape train|inspect`.
#include "bodyshape/train/train.h"

#include <gtest/gtest.h>

#include <fstream>
#include <iostream>

#include "bodyshape/core/error.h"
#include "bodyshape/io/mesh_io.h"
#include "bodyshape/model/model.h"
#include "bodyshape/synth/clothes.h"
#include "test_util.h"
#include "train/train_fixtures.h"

namespace bodyshape {
namespace {

using Fixture = testing::SmallTrainedModel;

const Fixture& fixture() {
  return testing::small_trained_model();
}

TrainOptions small_options() {
  return testing::small_train_options();
}

using testing::dense;

TEST(Model, TrainingOnASmallDatabase) {
  const Fixture& f = fixture();
  const Model& m = f.trained.model;
  EXPECT_EQ(f.trained.meshes, 12);
  EXPECT_EQ(f.trained.standard_meshes, 4);
  EXPECT_EQ(m.topology, "proxy:female1605");
  EXPECT_EQ(m.shape_space.num_samples, 12);
  EXPECT_GE(m.shape_space.explained_variance(), TrainOptions{}.variance_kept);
  EXPECT_NO_THROW(m.rigged.validate());
  // The template is the vertex mean of the standard-posture meshes, and its regressed joints
  // are near the mean of their database joints (the regressor is affine, so this measures
  // how well it reproduces the database's joints).
  Vertices mean = Vertices::Zero(m.num_vertices(), 3);
  Eigen::Matrix<double, kNumJoints, 3, Eigen::RowMajor> joints;
  joints.setZero();
  int standard = 0;
  for (const DatabaseEntry& e : f.db.meshes) {
    if (!e.standard) continue;
    mean += read_mesh(e.file).V;
    joints += e.joints;
    ++standard;
  }
  mean /= standard;
  joints /= standard;
  EXPECT_LT((m.rigged.V - mean).cwiseAbs().maxCoeff(), 1e-12);
  const double worst_joint = (m.rigged.skeleton.joints - joints).rowwise().norm().maxCoeff();
  RecordProperty("worst_joint_mm", std::to_string(1000 * worst_joint));
  EXPECT_LT(worst_joint, 0.005) << "worst joint " << worst_joint << " m";
  // The landmarks are the proxy landmarks of subject_template.
  const RiggedTemplate ref =
      subject_template(*f.factory, make_subject(*f.factory, ShapeParameters{}), "proxy:female1605");
  EXPECT_EQ(m.rigged.landmark_vertex, ref.landmark_vertex);
  EXPECT_EQ(dense(m.rigged.weights), dense(ref.weights));
  // Measurement levels of the proxy are ordered like the body's: chest above waist above hips.
  const auto y = [&](const MeasurementLevel& l) { return l.height(m.rigged.V); };
  EXPECT_GT(y(m.measurement.chest), y(m.measurement.waist));
  EXPECT_GT(y(m.measurement.waist), y(m.measurement.hip));
  EXPECT_FALSE(m.measurement.torso_faces.empty());
  // Every training mesh projects into the space and back to finite coordinates.
  const Mesh first = read_mesh(f.db.meshes[1].file);
  EXPECT_NO_THROW(check_topology(m, first, "first"));
  Mesh other = first;
  other.F(3, 0) = other.F(3, 1);
  EXPECT_THROW(check_topology(m, other, "other"), IOError);
  Mesh fewer = first;
  fewer.V.conservativeResize(fewer.V.rows() - 1, 3);
  try {
    check_topology(m, fewer, "scan.ply");
    ADD_FAILURE() << "accepted";
  } catch (const IOError& e) {
    EXPECT_NE(std::string(e.what()).find("scan.ply"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("1605"), std::string::npos) << e.what();
  }
  // Bad options.
  TrainOptions o = small_options();
  o.variance_kept = 1.5;
  EXPECT_THROW(train_model(f.db, o), InvalidInput);
  o = small_options();
  o.subjects = {7};
  EXPECT_THROW(train_model(f.db, o), InvalidInput);
  EXPECT_NE(f.trained.summary().find("components explain"), std::string::npos);
}

TEST(Model, SubjectLists) {
  EXPECT_EQ(parse_subject_list("0-3,7"), (std::vector<int>{0, 1, 2, 3, 7}));
  EXPECT_EQ(parse_subject_list("12, 2-2 ,5"), (std::vector<int>{2, 5, 12}));
  for (const char* bad : {"", "a", "1,", "3-1", "1,1", "0-2,2", "-3", "1-2-3", "1.5", ",2"})
    EXPECT_THROW(parse_subject_list(bad), InvalidInput) << bad;
}

TEST(Model, CliTrainAndInspect) {
  const Fixture& f = fixture();
  testing::TempDir t;
  const std::string db = (f.dir / "db").string();
  const std::string assets = " --assets \"" + testing::makehuman_dir().string() + "\"";
  std::string out;
  const std::string model = (t / "m.npz").string();
  ASSERT_EQ(testing::run_cli("-q train --database \"" + db + "\" --out \"" + model +
                                 "\" --subjects 0-2 --variance 0.8" + assets,
                             &out),
            0)
      << out;
  EXPECT_NE(out.find("components explain"), std::string::npos) << out;
  EXPECT_NE(out.find("landmarks"), std::string::npos) << out;
  ASSERT_EQ(testing::run_cli("inspect --json \"" + model + "\"", &out), 0) << out;
  const nlohmann::json j = nlohmann::json::parse(out);
  EXPECT_EQ(j["topology"], "proxy:female1605");
  EXPECT_EQ(j["num_vertices"], 1605);
  EXPECT_EQ(j["training"]["subjects"], nlohmann::json({0, 1, 2}));
  EXPECT_EQ(j["training"]["num_meshes"], 9);
  EXPECT_GE(j["shape_space"]["explained_variance"].get<double>(), 0.8);
  EXPECT_EQ(j["landmarks"]["navel"]["vertex"],
            f.trained.model.rigged.landmark_vertex[size_t(landmark_index("navel"))]);
  ASSERT_EQ(testing::run_cli("inspect \"" + model + "\"", &out), 0) << out;
  EXPECT_NE(out.find("format version " + std::to_string(Model::kFormatVersion)), std::string::npos)
      << out;
  EXPECT_NE(out.find("head_top"), std::string::npos) << out;
  EXPECT_NE(out.find("subjects: 0-2\n"), std::string::npos) << out;
  // Bad subject lists and values: a clear error, no model.
  const std::string base =
      "train --database \"" + db + "\" --out \"" + (t / "bad.npz").string() + "\"" + assets;
  EXPECT_EQ(testing::run_cli(base + " --subjects 0-x", &out), 1);
  EXPECT_NE(out.find("\"0-x\""), std::string::npos) << out;
  EXPECT_EQ(testing::run_cli(base + " --subjects 2,9", &out), 1);
  EXPECT_NE(out.find("subject 9 is not in the database"), std::string::npos) << out;
  EXPECT_EQ(testing::run_cli(base + " --variance 0", &out), 1);
  EXPECT_NE(out.find("--variance"), std::string::npos) << out;
  EXPECT_FALSE(std::filesystem::exists(t / "bad.npz"));
  // inspect on a file that is not a model.
  std::ofstream(t / "junk.npz") << "junk";
  EXPECT_EQ(testing::run_cli("inspect \"" + (t / "junk.npz").string() + "\"", &out), 1);
  EXPECT_NE(out.find("junk.npz"), std::string::npos) << out;
}

// A proxy's measurement planes lie where the hm08 body's do: on the neutral base body, at the
// height of the hm08 level vertices (not at the nearest proxy vertex, up to 4 cm away).
TEST(Model, ProxyMeasurementPlanesPassThroughTheHm08LevelVertices) {
  const Fixture& f = fixture();
  const TopologyData topo = topology_data(*f.factory, "proxy:female1605");
  const ProxyFit& fit = f.factory->proxy(f.factory->proxy_path("female1605"));
  const Vertices& base = f.factory->model().base_mesh().V;
  const Vertices proxy = fit_proxy_mesh(fit, base).V;
  const TemplateLandmarks& hm08 = hm08_landmarks();
  const std::pair<const MeasurementLevel*, int> levels[] = {{&topo.chest, hm08.chest_level},
                                                            {&topo.waist, hm08.waist_level},
                                                            {&topo.hip, hm08.hip_level}};
  for (const auto& [level, vertex] : levels) {
    EXPECT_GE(level->t, 0.0);
    EXPECT_LE(level->t, 1.0);
    EXPECT_NEAR(level->height(proxy), base(vertex, 1), 1e-9);
    // Both vertices are near the hm08 vertex (the proxy's edges are about 3 cm long).
    EXPECT_LT((proxy.row(level->a) - base.row(vertex)).norm(), 0.06);
    EXPECT_LT((proxy.row(level->b) - base.row(vertex)).norm(), 0.06);
  }
  // The full body's planes are its own level vertices.
  const TopologyData full = topology_data(*f.factory, "full");
  EXPECT_EQ(full.hip, vertex_level(hm08.hip_level));
}

// Bone heat weights on the trained template (an option beside the asset weights): a valid
// rigged template whose dominant bones mostly agree with the asset weights'.
TEST(Model, TrainsWithBoneHeatWeights) {
  const Fixture& f = fixture();
  const TopologyData topo = topology_data(*f.factory, f.trained.model.topology);
  const RiggedTemplate& t = f.trained.model.rigged;
  const SkinWeights heat = template_weights(topo, t.V, t.skeleton, WeightsMethod::kBoneHeat);
  ASSERT_EQ(heat.rows(), t.V.rows());
  int agree = 0;
  for (Eigen::Index j = 0; j < heat.rows(); ++j) {
    Eigen::Index a = 0, b = 0;
    Eigen::RowVectorXd(Eigen::MatrixXd(heat.row(j))).maxCoeff(&a);
    Eigen::RowVectorXd(Eigen::MatrixXd(t.weights.row(j))).maxCoeff(&b);
    agree += a == b;
    EXPECT_NEAR(heat.row(j).sum(), 1.0, 1e-9);
  }
  const double share = double(agree) / double(heat.rows());
  std::cout << "[ measured ] bone heat vs asset dominant bone: " << share * 100 << " %\n";
  EXPECT_GT(share, 0.8);
  EXPECT_EQ(parse_weights_method("bone-heat"), WeightsMethod::kBoneHeat);
  EXPECT_THROW(parse_weights_method("heat"), InvalidInput);
}

}  // namespace
}  // namespace bodyshape
