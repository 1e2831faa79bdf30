#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "bodyshape/io/mesh_io.h"
#include "bodyshape/measure/measurements.h"
#include "bodyshape/synth/subject.h"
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

}  // namespace
}  // namespace bodyshape
