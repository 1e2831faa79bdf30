#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "bodyshape/io/mesh_io.h"
#include "bodyshape/measure/measurements.h"
#include "bodyshape/model/model.h"
#include "bodyshape/synth/subject.h"
#include "bodyshape/train/train.h"
#include "fit/model_fixtures.h"
#include "test_util.h"

namespace bodyshape {
namespace {

TEST(MeasureCli, MeasuresATemplateBodyAndRejectsOtherTopologies) {
  const BodyFactory factory(testing::makehuman_dir());
  ShapeParameters p;
  p.macro.gender = 0.0;
  const Subject s = make_subject(factory, p);
  const Mesh body = body_of(factory, s.rest);
  testing::TempDir dir;
  write_ply(dir / "body.ply", body);
  std::string out;
  ASSERT_EQ(testing::run_cli("measure " + (dir / "body.ply").string(), &out), 0) << out;
  const auto j = nlohmann::json::parse(out.substr(out.find('{')));
  // The library's numbers for the same body, same template.
  const RiggedTemplate t = subject_template(factory, make_subject(factory, ShapeParameters{}));
  const Measurements m =
      measure_standard_posture(body.V, make_measurement_template(t.F, t.weights, hm08_landmarks()));
  EXPECT_NEAR(j["height"].get<double>(), m.height, 1e-12);
  EXPECT_NEAR(j["chest"].get<double>(), m.chest, 1e-12);
  EXPECT_NEAR(j["waist"].get<double>(), m.waist, 1e-12);
  EXPECT_NEAR(j["hip"].get<double>(), m.hip, 1e-12);
  EXPECT_GT(m.chest, m.waist);  // a female body: bust wider than waist
  // Another topology is refused with the file named.
  Mesh small = body;
  small.F = Faces(body.F.topRows(100));
  write_ply(dir / "small.ply", small);
  EXPECT_EQ(testing::run_cli("measure " + (dir / "small.ply").string(), &out), 1);
  EXPECT_NE(out.find("small.ply: not in the template topology"), std::string::npos) << out;
}

// A body in the proxy topology (the demo's and the README's default) is measured with the
// measurement template its model file stores, or with the one the assets define for the proxy.
TEST(MeasureCli, MeasuresAProxyBodyWithItsModelOrItsResolution) {
  const Model& model = testing::proxy_test_model();
  testing::TempDir dir;
  write_model(model, dir / "model.npz");
  const Mesh body{model.rigged.V, model.rigged.F, {}, {}};
  write_ply(dir / "proxy.ply", body);
  const std::string mesh = (dir / "proxy.ply").string();
  const Measurements expected = measure_standard_posture(body.V, model.measurement);
  std::string out;
  ASSERT_EQ(testing::run_cli("measure " + mesh + " --model " + (dir / "model.npz").string(), &out),
            0)
      << out;
  auto j = nlohmann::json::parse(out.substr(out.find('{')));
  EXPECT_EQ(j["template"], model.topology);
  EXPECT_NEAR(j["height"].get<double>(), expected.height, 1e-12);
  EXPECT_NEAR(j["chest"].get<double>(), expected.chest, 1e-12);
  EXPECT_NEAR(j["waist"].get<double>(), expected.waist, 1e-12);
  EXPECT_NEAR(j["hip"].get<double>(), expected.hip, 1e-12);
  EXPECT_GT(expected.height, 1.4);
  EXPECT_GT(expected.hip, 0.7);

  // Without a model: the proxy's template from the assets, the same levels as training's.
  const BodyFactory factory(testing::makehuman_dir());
  const TopologyData topo = topology_data(factory, model.topology);
  const Measurements from_assets = measure_standard_posture(body.V, measurement_template(topo));
  ASSERT_EQ(testing::run_cli("measure " + mesh + " --resolution " + model.topology + " --assets " +
                                 testing::makehuman_dir().string(),
                             &out),
            0)
      << out;
  j = nlohmann::json::parse(out.substr(out.find('{')));
  EXPECT_NEAR(j["height"].get<double>(), from_assets.height, 1e-12);
  EXPECT_NEAR(j["waist"].get<double>(), from_assets.waist, 1e-12);
  EXPECT_NEAR(j["waist"].get<double>(), expected.waist, 0.02);

  // Un-posing by the model's skinning keeps a standard-posture body's measurements.
  ASSERT_EQ(testing::run_cli(
                "measure " + mesh + " --unpose --model " + (dir / "model.npz").string(), &out),
            0)
      << out;
  j = nlohmann::json::parse(out.substr(out.find('{')));
  EXPECT_NEAR(j["height"].get<double>(), expected.height, 0.005);
  EXPECT_NEAR(j["hip"].get<double>(), expected.hip, 0.01);

  // The hm08 default refuses it, saying how to measure it.
  EXPECT_EQ(
      testing::run_cli("measure " + mesh + " --assets " + testing::makehuman_dir().string(), &out),
      1);
  EXPECT_NE(out.find("proxy.ply: not in the template topology full"), std::string::npos) << out;
  EXPECT_NE(out.find("--model"), std::string::npos) << out;
}

}  // namespace
}  // namespace bodyshape
