// The fit is equivariant to a rigid motion of its input (DESIGN §6, "Frame";
// fit/canonical_frame.h): a scan (or a sequence) and its landmarks fitted as they are and after a
// rotation and a translation give the same body in the standard posture, the same measurements,
// and frame bodies that differ by that motion. And the unit check goes by the surface area, so a
// lying scan in millimetres is converted (DESIGN §2).
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <iostream>

#include "bodyshape/fit/canonical_frame.h"
#include "bodyshape/fit/pipeline.h"
#include "bodyshape/fit/scan_input.h"
#include "bodyshape/io/mesh_io.h"
#include "bodyshape/skeleton/rigged_template.h"
#include "bodyshape/synth/scan_set.h"
#include "fit/fit_fixtures.h"
#include "fit/model_fixtures.h"
#include "test_util.h"

namespace bodyshape {
namespace {

using testing::TempDir;

double mean_distance(const Vertices& a, const Vertices& b) {
  return (a - b).rowwise().norm().mean();
}

// A rotation far from the identity about an oblique axis (the scan then lies on its side and
// upside down) and a translation of metres.
RigidMotion test_motion() {
  RigidMotion m;
  m.R = Eigen::AngleAxisd(2.3, Eigen::Vector3d(0.3, -0.8, 0.5).normalized()).toRotationMatrix();
  m.t = Eigen::Vector3d(1.7, -0.4, 2.9);
  return m;
}

TEST(CanonicalFrame, MovedPosturePosesTheMovedBody) {
  const RiggedTemplate& t = testing::proxy_test_model().rigged;
  const RigidMotion m = test_motion();
  const Posture p = testing::random_test_posture(3, 0.3);
  const Vertices a = m.apply(pose_template(t, p));
  const Vertices b = pose_template(t, apply(m, t.skeleton, p));
  EXPECT_LT((a - b).cwiseAbs().maxCoeff(), 1e-12);
  const Vertices back = m.inverse().apply(a);
  EXPECT_LT((back - pose_template(t, p)).cwiseAbs().maxCoeff(), 1e-12);
}

TEST(CanonicalFrame, MotionToTemplateMovesWithTheLandmarks) {
  const RiggedTemplate& t = testing::proxy_test_model().rigged;
  const Posture p = testing::random_test_posture(5, 0.2);
  const Vertices posed = pose_template(t, p);
  LandmarkPositions l;
  for (int k = 0; k < kNumLandmarks; ++k) l.row(k) = posed.row(t.landmark_vertex[size_t(k)]);
  const RigidMotion m = test_motion();
  const RigidMotion a = motion_to_template(t, l), b = motion_to_template(t, m.apply(l));
  // b ∘ m = a: the moved landmarks land where the original ones do.
  EXPECT_LT((b.apply(m.apply(l)) - a.apply(l)).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_THROW(motion_to_template(t, LandmarkPositions::Constant(NAN)), InvalidInput);
}

// One scan of a bare held-out subject standing (seed 919, 20 mm voxels to keep it fast) and its
// true landmarks, generated once per process.
struct GeneratedScan {
  Mesh scan;
  LandmarkPositions landmarks;
};
const GeneratedScan& generated_scan() {
  static const GeneratedScan g = [] {
    const TempDir tmp;
    ScanSetOptions so;
    so.out = tmp / "s";
    so.seed = 919;
    so.scanner.voxel_size = 0.02;
    so.resolution = testing::proxy_test_model().topology;
    generate_scan_set(testing::test_factory(), 1, so);
    const ScanSetFiles set = read_scan_set(so.out);
    return GeneratedScan{read_mesh(set.scans[0]), set.landmarks[0]};
  }();
  return g;
}

// The scan fitted with default options (postures mode) as generated and moved by test_motion().
TEST(FitEquivariance, RotatedAndTranslatedScanGivesTheSameBody) {
  const Model& model = testing::proxy_test_model();
  const Mesh& scan = generated_scan().scan;
  const LandmarkPositions& landmarks = generated_scan().landmarks;
  const RigidMotion m = test_motion();
  FitOptions fo;
  fo.mode = FitMode::kPostures;
  const Fitter fitter(model, fo);
  const FitRun a = fit_scans(fitter, {scan}, {landmarks});
  const FitRun b = fit_scans(fitter, {m.apply(scan)}, {m.apply(landmarks)});
  ASSERT_EQ(a.failed, 0) << a.frames[0].failure;
  ASSERT_EQ(b.failed, 0) << b.frames[0].failure;

  const double standard = mean_distance(a.shape.body_standard, b.shape.body_standard);
  const double frame = mean_distance(m.apply(a.frames[0].body), b.frames[0].body);
  const double fitted = mean_distance(m.apply(a.frames[0].fitted), b.frames[0].fitted);
  const Measurements &ma = a.shape.measurements, &mb = b.shape.measurements;
  std::cout << "[ measured ] mean vertex difference: body_standard " << standard * 1000
            << " mm, frame body (moved back) " << frame * 1000 << " mm, T_0 " << fitted * 1000
            << " mm; height " << ma.height << " vs " << mb.height << " m\n";
  EXPECT_LT(standard, 0.001);
  EXPECT_LT(frame, 0.001);
  EXPECT_LT(fitted, 0.001);
  EXPECT_NEAR(ma.height, mb.height, 0.001);
  EXPECT_NEAR(ma.chest, mb.chest, 0.001);
  EXPECT_NEAR(ma.waist, mb.waist, 0.001);
  EXPECT_NEAR(ma.hip, mb.hip, 0.001);
  // The landmarks and the posture come back in the input's frame.
  EXPECT_LT((m.apply(a.frames[0].landmarks) - b.frames[0].landmarks).cwiseAbs().maxCoeff(), 1e-3);
  const Vertices pa = m.apply(pose_template(model.rigged, a.frames[0].posture));
  EXPECT_LT(mean_distance(pa, pose_template(model.rigged, b.frames[0].posture)), 0.001);
}

// A sequence (2 frames of a squat, landmarks on the first only, the second's predicted by the
// landmark network) moved as a whole: one motion, from the first frame's landmarks.
TEST(FitEquivariance, RotatedAndTranslatedSequenceGivesTheSameBody) {
  const Model& model = testing::proxy_test_model();
  const TempDir tmp;
  ScanSetOptions so;
  so.out = tmp / "q";
  so.seed = 921;
  so.scanner.voxel_size = 0.02;
  so.resolution = model.topology;
  generate_sequence(testing::test_factory(), parse_motion("squat"), 2, so);
  const ScanSetFiles set = read_scan_set(so.out);
  std::vector<Mesh> scans, moved;
  const RigidMotion m = test_motion();
  for (const auto& f : set.scans) {
    scans.push_back(read_mesh(f));
    moved.push_back(m.apply(scans.back()));
  }
  const Fitter fitter(model, FitOptions{});
  const FitRun a = fit_scans(fitter, scans, {set.landmarks[0]});
  const FitRun b = fit_scans(fitter, moved, {m.apply(set.landmarks[0])});
  ASSERT_EQ(a.failed, 0);
  ASSERT_EQ(b.failed, 0);
  EXPECT_LT(mean_distance(a.shape.body_standard, b.shape.body_standard), 0.001);
  EXPECT_NEAR(a.shape.measurements.height, b.shape.measurements.height, 0.001);
  EXPECT_NEAR(a.shape.measurements.chest, b.shape.measurements.chest, 0.001);
  for (size_t i = 0; i < 2; ++i) {
    EXPECT_LT(mean_distance(m.apply(a.frames[i].body), b.frames[i].body), 0.001) << i;
    EXPECT_LT((m.apply(a.frames[i].landmarks) - b.frames[i].landmarks).cwiseAbs().maxCoeff(), 1e-6)
        << i;
  }
}

// The scan lying on its back (turned 90° about X), in millimetres: a body's depth "tall", which
// the unit check refused while it went by the vertical extent; by the surface area it is
// converted (DESIGN §2).
TEST(FitEquivariance, LyingScanInMillimetresIsConverted) {
  RigidMotion lie;
  lie.R = Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitX()).toRotationMatrix();
  Mesh mm = lie.apply(generated_scan().scan);
  mm.V *= 1000;
  const Eigen::Vector3d extent = mm.V.colwise().maxCoeff() - mm.V.colwise().minCoeff();
  ASSERT_LT(extent.y(), 500);  // below 0.5 m in millimetres: no height in any unit
  const PreparedScan p = prepare_scan(mm, "lying.ply");
  EXPECT_EQ(p.unit_factor, 0.001);
  EXPECT_LT((p.mesh.V - lie.apply(generated_scan().scan).V).cwiseAbs().maxCoeff(), 1e-9);
  ASSERT_FALSE(p.messages.empty());
  EXPECT_NE(p.messages[0].find("lying.ply"), std::string::npos);
}

}  // namespace
}  // namespace bodyshape
