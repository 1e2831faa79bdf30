// Measurements of a mesh in any topology (`--topology scan`): the virtual scan of a generated
// bare body measures like the body in the template topology.
#include <gtest/gtest.h>

#include <cstdio>
#include <nlohmann/json.hpp>

#include "bodyshape/core/error.h"
#include "bodyshape/io/mesh_io.h"
#include "bodyshape/measure/measurements.h"
#include "bodyshape/mesh/primitives.h"
#include "bodyshape/synth/scanner.h"
#include "bodyshape/synth/subject.h"
#include "test_util.h"

namespace bodyshape {
namespace {

const BodyFactory& factory() {
  static const BodyFactory f(testing::makehuman_dir());
  return f;
}

TEST(MeasureScan, BareBodyScanMeasuresLikeTheTemplateTopology) {
  ShapeParameters p;
  p.macro.gender = 0.9;
  p.macro.weight = 0.65;
  const Subject s = make_subject(factory(), p);
  const Mesh body = body_of(factory(), s.rest);
  const RiggedTemplate base = subject_template(factory(), make_subject(factory(), {}));
  const MeasurementTemplate mt = make_measurement_template(base.F, base.weights, hm08_landmarks());
  const Measurements truth = measure_standard_posture(body.V, mt);
  const ScanResult sc = scan({body});  // 5 mm voxels; soles, armpits, crotch are holes
  const LandmarkPositions lm = landmark_positions(body.V, hm08_landmarks());

  // Levels from the subject itself: the planes are exactly the template-topology ones, so the
  // difference is only the scan's surface and the contour selection.
  const ScanLevels own = scan_levels_from_template(body.V, hm08_landmarks());
  const ScanMeasureResult r = measure_scan(sc.scan, own, &lm);
  EXPECT_NEAR(r.chest_y, body.V(hm08_landmarks().chest_level, 1), 1e-9);
  EXPECT_NEAR(r.hip_y, body.V(hm08_landmarks().hip_level, 1), 1e-9);
  // The mesh itself measured as "any topology": the contour selection finds the same torso.
  const ScanMeasureResult rb = measure_scan(body, own, &lm);
  // As the CLI does it: levels from the neutral template, with landmarks and without.
  const ScanLevels tl = scan_levels_from_template(base.V, hm08_landmarks());
  const ScanMeasureResult rl = measure_scan(sc.scan, tl, &lm);
  const ScanMeasureResult rf = measure_scan(sc.scan, tl, nullptr);
  auto show = [&](const char* what, const ScanMeasureResult& x) {
    std::printf("%-34s d height %+5.1f chest %+5.1f waist %+5.1f hip %+5.1f mm; %s\n", what,
                (x.m.height - truth.height) * 1e3, (x.m.chest - truth.chest) * 1e3,
                (x.m.waist - truth.waist) * 1e3, (x.m.hip - truth.hip) * 1e3, x.summary().c_str());
  };
  std::printf("template topology: height %.4f chest %.4f waist %.4f hip %.4f m\n", truth.height,
              truth.chest, truth.waist, truth.hip);
  show("body mesh, own levels", rb);
  show("scan, own levels", r);
  show("scan, template levels + landmarks", rl);
  show("scan, template height fractions", rf);
  // The body mesh: same planes, same torso → same hull (up to the arm faces at the section).
  EXPECT_NEAR(rb.m.chest, truth.chest, 1e-3);
  EXPECT_NEAR(rb.m.waist, truth.waist, 1e-3);
  EXPECT_NEAR(rb.m.hip, truth.hip, 1e-3);
  EXPECT_NEAR(rb.m.height, truth.height, 1e-12);
  // The scan: within a few mm (its surface is within a fraction of a voxel of the body; the
  // soles are a hole, so the height is a little short).
  EXPECT_NEAR(r.m.height, truth.height, 0.005);
  EXPECT_NEAR(r.m.chest, truth.chest, 0.005);
  EXPECT_NEAR(r.m.waist, truth.waist, 0.005);
  EXPECT_NEAR(r.m.hip, truth.hip, 0.005);
  for (const auto* x : {&r, &rl, &rf})
    for (int k = 0; k < 3; ++k) EXPECT_GE(x->torso_contours[size_t(k)], 1);
}

TEST(MeasureScan, RejectsMeshesThatAreNotAStandingPerson) {
  const ScanLevels lv = scan_levels_from_template(
      subject_template(factory(), make_subject(factory(), {})).V, hm08_landmarks());
  EXPECT_THROW(measure_scan(Mesh{}, lv), InvalidInput);
  const Mesh ball = icosphere(0.4, 3);  // as tall as deep
  EXPECT_THROW(measure_scan(ball, lv), InvalidInput);
  Mesh body = body_of(factory(), make_subject(factory(), {}).rest);
  Mesh mm = body;
  mm.V *= 1000.0;  // millimetres
  EXPECT_THROW(measure_scan(mm, lv), InvalidInput);
  Mesh zup = body;  // lying down: Z up
  zup.V.col(1).swap(zup.V.col(2));
  EXPECT_THROW(measure_scan(zup, lv), InvalidInput);
  LandmarkPositions upside = landmark_positions(body.V, hm08_landmarks());
  upside.col(1) *= -1.0;
  EXPECT_THROW(measure_scan(body, lv, &upside), InvalidInput);
  EXPECT_NO_THROW(measure_scan(body, lv));
}

TEST(MeasureScan, CliMeasuresAScanWithAndWithoutLandmarks) {
  const Subject s = make_subject(factory(), {});
  const Mesh body = body_of(factory(), s.rest);
  testing::TempDir dir;
  Mesh soup = body;  // another topology: the faces in reverse order
  soup.F = body.F.colwise().reverse();
  write_ply(dir / "scan.ply", soup);
  write_landmarks(dir / "lm.json", {landmark_positions(body.V, hm08_landmarks())});
  std::string out;
  ASSERT_EQ(testing::run_cli("measure " + (dir / "scan.ply").string() + " --topology scan", &out),
            0)
      << out;
  const auto j = nlohmann::json::parse(out.substr(out.find('{')));
  EXPECT_EQ(j["levels"]["from"], "height fractions");
  const ScanLevels lv = scan_levels_from_template(body.V, hm08_landmarks());
  const ScanMeasureResult r = measure_scan(soup, lv);
  EXPECT_NEAR(j["chest"].get<double>(), r.m.chest, 1e-12);
  EXPECT_NEAR(j["hip"].get<double>(), r.m.hip, 1e-12);
  ASSERT_EQ(testing::run_cli("measure " + (dir / "scan.ply").string() +
                                 " --topology scan --landmarks " + (dir / "lm.json").string(),
                             &out),
            0)
      << out;
  const auto k = nlohmann::json::parse(out.substr(out.find('{')));
  EXPECT_EQ(k["levels"]["from"], "landmarks");
  // The neutral subject is the template: landmark levels are its own level vertices.
  EXPECT_NEAR(k["levels"]["chest_y"].get<double>(), body.V(hm08_landmarks().chest_level, 1), 1e-9);
  // Not a person: a clear error naming the file.
  write_ply(dir / "ball.ply", icosphere(0.4, 2));
  EXPECT_EQ(testing::run_cli("measure " + (dir / "ball.ply").string() + " --topology scan", &out),
            1);
  EXPECT_NE(out.find("ball.ply"), std::string::npos) << out;
  EXPECT_NE(out.find("not that of a person standing with Y up"), std::string::npos) << out;
}

}  // namespace
}  // namespace bodyshape
