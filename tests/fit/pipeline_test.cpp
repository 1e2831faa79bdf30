// The four fitting steps end to end (paper §5) on generated scans of held-out subjects with
// ground truth, and `bodyshape fit` (outputs, resume, bad input).
#include "bodyshape/fit/pipeline.h"

#include <gtest/gtest.h>

#include <fstream>
#include <nlohmann/json.hpp>

#include "bodyshape/core/error.h"
#include "bodyshape/fit/fit_io.h"
#include "bodyshape/fit/scan_input.h"
#include "bodyshape/io/mesh_io.h"
#include "bodyshape/mesh/primitives.h"
#include "bodyshape/synth/scan_set.h"
#include "fit/model_fixtures.h"
#include "test_util.h"

namespace bodyshape {
namespace {

using testing::proxy_test_model;
using testing::TempDir;
using testing::test_factory;

// Mean distance between corresponding vertices (same topology).
double vertex_error(const Vertices& a, const Vertices& b) {
  return (a - b).rowwise().norm().mean();
}

ScanSetFiles make_scans(const std::filesystem::path& dir, int postures, std::uint64_t seed,
                        const std::string& motion = "", double voxel = 0.005) {
  ScanSetOptions o;
  o.scanner.voxel_size = voxel;
  o.out = dir;
  o.seed = seed;
  o.resolution = proxy_test_model().topology;
  if (motion.empty())
    generate_scan_set(test_factory(), postures, o);
  else
    generate_sequence(test_factory(), parse_motion(motion), postures, o);
  return read_scan_set(dir);
}

TEST(Pipeline, BareBodyInTheStandardPostureWithTrueLandmarks) {
  const TempDir tmp;
  const ScanSetFiles set = make_scans(tmp / "s", 1, 901);  // a subject outside the database
  const std::vector<Mesh> scans = read_meshes(set.scans);
  FitOptions o;
  o.mode = FitMode::kPostures;
  const Fitter fitter(proxy_test_model(), o);
  const FitRun run = fit_scans(fitter, scans, set.landmarks);
  ASSERT_EQ(run.failed, 0) << run.frames[0].failure;
  std::cout << "[ measured ] scale from the frames " << run.shape.scale << " m, from z "
            << run.shape.scale_of_z << " m\n";
  const Mesh truth = read_mesh(set.truth_bodies[0]);
  const double before =
      vertex_error(pose_template(proxy_test_model().rigged, run.frames[0].posture), truth.V);
  const double err = vertex_error(run.frames[0].body, truth.V);
  std::cout << "[ measured ] " << run.summary() << "\n"
            << "[ measured ] vertex error to the truth: posture only " << before * 1000
            << " mm, after all four steps " << err * 1000 << " mm; distance to scan "
            << run.frames[0].mean_distance * 1000 << " mm\n";
  EXPECT_LT(err, 0.02);
  EXPECT_LT(run.frames[0].mean_distance, 0.01);
  // Measurements of the estimate against the truth in the same topology (frame 0 is the
  // standard posture; DESIGN §10).
  const Measurements m = measure_standard_posture(truth.V, proxy_test_model().measurement);
  std::cout << "[ measured ] height " << run.shape.measurements.height << " (truth " << m.height
            << "), chest " << run.shape.measurements.chest << " (" << m.chest << "), waist "
            << run.shape.measurements.waist << " (" << m.waist << ") m\n";
  const Measurements mf =
      measure_standard_posture(run.frames[0].body, proxy_test_model().measurement);
  const Measurements mt =
      measure_standard_posture(run.frames[0].fitted, proxy_test_model().measurement);
  std::cout << "[ measured ] frame 0 body height " << mf.height << ", T_0 height " << mt.height
            << "\n";
  {
    FitOptions os = o;
    os.scale_source = ScaleSource::kShapeSpace;
    std::vector<FrameFit> frames = run.frames;
    const ShapeEstimate e = Fitter(proxy_test_model(), os).restrict(frames, scans);
    std::cout << "[ measured ] s from z: s " << e.scale << " m, height " << e.measurements.height
              << " m, chest " << e.measurements.chest << ", waist " << e.measurements.waist << "\n";
  }
  // The 8-subject test model's space is small: the restriction to it, not the fit, limits the
  // estimate, so the standard-posture height is held to 5 cm and the restricted
  // frame body to 1.5 cm. The standard-posture body starts from the frame body un-skinned by its
  // fitted posture, whose root tilt and bone rotations compensate the template's other skeleton.
  EXPECT_NEAR(run.shape.measurements.height, m.height, 0.05);
  EXPECT_NEAR(mf.height, m.height, 0.015);
}

// The first frames of the paper's 31-frame squat, landmarks given on frame 0 only, tracked by the
// landmark prediction. Asserted: every frame is fitted and stays on its scan, and the fitted
// landmarks (T_i's landmark vertices) stay within 3 cm of the truth. The raw predictions on
// these coarse (15 mm) scans are printed, not asserted: the scanner's smoothing at 15 mm changes
// the small disks (docs/RESULTS.md, "Step 1: label sets, potentials, descriptor sources").
TEST(Pipeline, SquatSequenceIsTrackedOnEveryFrame) {
  const TempDir tmp;
  ScanSetOptions o;
  o.out = tmp / "s";
  o.seed = 902;
  o.resolution = proxy_test_model().topology;
  o.scanner.voxel_size = 0.015;
  o.max_frames = 4;
  generate_sequence(test_factory(), Motion::kSquat, 31, o);
  const ScanSetFiles set = read_scan_set(o.out);
  std::vector<Mesh> scans;
  for (int i = 0; i < 4; ++i) scans.push_back(read_mesh(set.scans[size_t(i)]));
  {
    const Fitter fitter(proxy_test_model(), FitOptions{});
    const FitRun run = fit_scans(fitter, scans, {set.landmarks.front()});
    ASSERT_EQ(run.failed, 0);
    for (size_t i = 1; i < run.frames.size(); ++i) {
      const FrameFit& f = run.frames[i];
      EXPECT_FALSE(f.landmarks_given);
      const double lm = (f.landmarks - set.landmarks[i]).rowwise().norm().mean();
      const double fitted = (f.fitted_landmarks - set.landmarks[i]).rowwise().norm().mean();
      const Mesh truth = read_mesh(set.truth_bodies[i]);
      std::cout << "[ measured ] frame " << i << ": landmark error " << lm * 1000 << " mm (fitted "
                << fitted * 1000 << " mm), vertex error " << vertex_error(f.body, truth.V) * 1000
                << " mm, to scan " << f.mean_distance * 1000 << " mm\n";
      EXPECT_TRUE(f.body.allFinite());
      EXPECT_LT(fitted, 0.03);
      EXPECT_LT(f.mean_distance, 0.05);
    }
  }
}

// A frame that fails (here: injected through the resume hook, as a saved failed frame) is kept
// with its reason, left out of the shape estimate and written as failed; tracking goes on from
// the last good frame. With no good frame at all the restriction is refused.
TEST(Pipeline, AFailedFrameIsReportedAndSkipped) {
  const TempDir tmp;
  const ScanSetFiles set = make_scans(tmp / "s", 3, 904, "squat", 0.015);
  const std::vector<Mesh> scans = read_meshes(set.scans);
  const Fitter fitter(proxy_test_model(), FitOptions{});
  const auto fail = [](int i) {
    FrameFit f;
    f.index = i;
    f.failure = "injected failure";
    return f;
  };
  FitCallbacks cb;
  cb.load = [&](int i) -> std::optional<FrameFit> {
    return i == 1 ? std::optional<FrameFit>(fail(i)) : std::nullopt;
  };
  const FitRun run = fit_scans(fitter, scans, {set.landmarks.front()}, cb);
  EXPECT_EQ(run.failed, 1);
  EXPECT_FALSE(run.frames[1].ok);
  EXPECT_TRUE(run.frames[0].ok);
  EXPECT_TRUE(run.frames[2].ok);
  EXPECT_EQ(run.shape.frames, (std::vector<int>{0, 2}));
  EXPECT_EQ(run.frames[1].body.rows(), 0);

  FitOutputInfo info;
  for (const auto& f : set.scans) info.scans.push_back(f.string());
  write_fit_result(tmp / "out", run, proxy_test_model().rigged.F, info);
  nlohmann::json r;
  std::ifstream(tmp / "out/result.json") >> r;
  EXPECT_EQ(r["frames_failed"], 1);
  EXPECT_EQ(r["frames"][1]["status"], "failed");
  EXPECT_EQ(r["frames"][1]["failure"], "injected failure");
  EXPECT_FALSE(std::filesystem::exists(tmp / "out/frames/001.ply"));
  EXPECT_TRUE(std::filesystem::exists(tmp / "out/frames/002.ply"));

  // The first frame fails: nothing to track from, every frame fails, no shape.
  cb.load = [&](int i) -> std::optional<FrameFit> {
    return i == 0 ? std::optional<FrameFit>(fail(i)) : std::nullopt;
  };
  EXPECT_THROW(fit_scans(fitter, scans, {set.landmarks.front()}, cb), InvalidInput);
}

// The landmark distance limit and the other options are honoured by the main method: a given
// landmark 3 cm off its scan is refused under a 2 cm limit and accepted under the default 5 cm;
// out-of-range options are refused before any fitting, naming the option.
TEST(Pipeline, OptionsAreHonouredAndOutOfRangeOptionsRefused) {
  const TempDir tmp;
  const ScanSetFiles set = make_scans(tmp / "s", 1, 906, "", 0.02);
  const std::vector<Mesh> scans = read_meshes(set.scans);
  LandmarkPositions off = set.landmarks[0];
  const ScanIndex index(scans[0]);
  const Eigen::Vector3d n = index.N().row(index.nearest(off.row(1).transpose())).transpose();
  off.row(1) += 0.03 * n.transpose();  // the sternum 3 cm out along the scan's normal
  FitOptions o;
  o.mode = FitMode::kPostures;
  o.snap.max_distance = 0.02;
  const Fitter strict(proxy_test_model(), o);
  try {
    strict.fit_frame(scans[0], 0, off, nullptr);
    ADD_FAILURE() << "a landmark 3 cm off the scan passed a 2 cm limit";
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("sternum"), std::string::npos) << e.what();
  }
  o.snap.max_distance = 0.05;
  const FrameFit f = Fitter(proxy_test_model(), o).fit_frame(scans[0], 0, off, nullptr);
  EXPECT_TRUE(f.ok) << f.failure;
  EXPECT_GT(f.landmark_snap, 0.025);

  const auto refused = [&](const FitOptions& bad, const char* word) {
    try {
      const Fitter fitter(proxy_test_model(), bad);
      ADD_FAILURE() << "accepted: " << word;
    } catch (const InvalidInput& e) {
      EXPECT_NE(std::string(e.what()).find(word), std::string::npos) << e.what();
    }
  };
  for (double d : {0.0, -1.0, std::nan("")}) {
    FitOptions bad;
    bad.snap.max_distance = d;
    refused(bad, "landmark distance");
  }
  FitOptions nan_prior;
  nan_prior.prediction.motion_sigma = std::nan("");
  refused(nan_prior, "motion prior");
  FitOptions zero_weights;
  zero_weights.restriction.confidence = {0, 0};
  refused(zero_weights, "all zero");
  FitOptions huge_anchor;
  huge_anchor.restriction.reconstruction.anchor_weight = 1e300;
  refused(huge_anchor, "anchor");
  FitOptions smoothing;
  smoothing.scan_smoothing_iterations = 1000000;
  refused(smoothing, "smoothing");
  FitOptions hip_prior;
  hip_prior.landmark_posture.hip_bone_prior = -0.01;
  refused(hip_prior, "hip-bone prior");
  EXPECT_EQ(FitOptions::preset("paper").posture.hip_bone_prior, 0.0);
  EXPECT_GT(FitOptions::preset("default").posture.hip_bone_prior, 0.0);
  EXPECT_THROW(FitOptions::preset("fast"), InvalidInput);
  EXPECT_EQ(FitOptions::preset("paper").scale_source, ScaleSource::kShapeSpace);
  // The paper's bound is zᵀΣ⁻¹z ≤ 9 whatever the number of components; the default's grows with it.
  EXPECT_DOUBLE_EQ(FitOptions::preset("paper").restriction.bound_for(40), 9.0);
  EXPECT_FALSE(FitOptions::preset("paper").subject_skeleton);
  EXPECT_TRUE(FitOptions::preset("default").subject_skeleton);
  EXPECT_GT(FitOptions{}.restriction.bound_for(40), 40.0);
  FitOptions negative_bound;
  negative_bound.restriction.bound = -1;
  refused(negative_bound, "bound");
}

TEST(ScanInput, UnitsAreDetectedAndConverted) {
  // From the surface area (m², cm², mm²); a body in decimetres fits none of them.
  EXPECT_EQ(unit_factor_from_area(1.8), 1.0);
  EXPECT_EQ(unit_factor_from_area(1.8e4), 0.01);
  EXPECT_EQ(unit_factor_from_area(1.8e6), 0.001);
  EXPECT_EQ(unit_factor_from_area(180), 0.0);
  Mesh m = cylinder(0.15, 0.15, 1.7, 32, 20);
  m.V *= 1000;
  const PreparedScan p = prepare_scan(m, "scan.ply");
  EXPECT_EQ(p.unit_factor, 0.001);
  EXPECT_NEAR(p.mesh.V.col(1).maxCoeff() - p.mesh.V.col(1).minCoeff(), 1.7, 1e-9);
  ASSERT_EQ(p.messages.size(), 1u);
  EXPECT_NE(p.messages[0].find("millimetres"), std::string::npos);
  Mesh tiny = cylinder(0.15, 0.15, 1.7, 32, 20);
  tiny.V *= 10;  // 17 m: no unit makes it a person
  try {
    prepare_scan(tiny, "giant.ply");
    FAIL();
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("giant.ply"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("no person's"), std::string::npos);
  }
}

// A person lying along X (or crouching) has no height to go by: 0.3 m "tall" in millimetres
// was refused when the units came from the vertical extent. The area does not change.
TEST(ScanInput, LyingBodyInMillimetresIsConverted) {
  Mesh lying = cylinder(0.15, 0.15, 1.7, 32, 20);
  const Eigen::Matrix3d turn = Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitZ()).matrix();
  lying.V = lying.V * turn.transpose() * 1000.0;
  const Eigen::Vector3d extent = lying.V.colwise().maxCoeff() - lying.V.colwise().minCoeff();
  ASSERT_NEAR(extent.x(), 1700, 1e-6);
  ASSERT_LT(extent.y(), 301);
  const PreparedScan p = prepare_scan(lying, "lying.ply");
  EXPECT_EQ(p.unit_factor, 0.001);
  EXPECT_NEAR(p.mesh.V.col(0).maxCoeff() - p.mesh.V.col(0).minCoeff(), 1.7, 1e-9);
  ASSERT_EQ(p.messages.size(), 1u);
  EXPECT_NE(p.messages[0].find("lying.ply"), std::string::npos);
  EXPECT_NE(p.messages[0].find("millimetres"), std::string::npos);

  // Its landmarks, left in millimetres, are converted with it: their length along the body is
  // no person's in metres whatever the orientation (a set along the cylinder's axis, X).
  LandmarkPositions lm;
  for (int k = 0; k < kNumLandmarks; ++k)
    lm.row(k) = Eigen::RowVector3d(1700.0 * k / kNumLandmarks - 850, 150, 0);
  std::vector<LandmarkPositions> given{lm};
  const auto notes =
      check_fit_landmarks(given, {p.mesh}, {p.unit_factor}, {"lying.ply"}, true, "lm.json", true);
  EXPECT_NEAR(given[0](0, 0), lm(0, 0) * 0.001, 1e-12);
  bool converted = false;
  for (const std::string& n : notes) converted = converted || n.find("converted") != n.npos;
  EXPECT_TRUE(converted);
}

TEST(ScanInput, DebrisIsDroppedAndBadScansRejected) {
  Mesh body = cylinder(0.15, 0.15, 1.7, 256, 100);
  const Mesh speck = icosphere(0.01, 0);  // 12 vertices (0.05 %), far away
  Mesh both;
  both.V.resize(body.V.rows() + speck.V.rows(), 3);
  both.V << body.V, (speck.V.rowwise() + Eigen::RowVector3d(2, 0, 0));
  both.F.resize(body.F.rows() + speck.F.rows(), 3);
  both.F << body.F, (speck.F.array() + static_cast<int>(body.V.rows())).matrix();
  const PreparedScan p = prepare_scan(both, "s.ply");
  EXPECT_EQ(p.components, 1);
  EXPECT_EQ(p.dropped_vertices, speck.V.rows());
  EXPECT_EQ(p.mesh.V.rows(), body.V.rows());
  EXPECT_THROW(prepare_scan(Mesh{}, "empty.ply"), InvalidInput);
  Mesh nan = body;
  nan.V(3, 1) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(prepare_scan(nan, "nan.ply"), InvalidInput);
  Mesh cloud = body;
  cloud.F.resize(0, 3);
  EXPECT_THROW(prepare_scan(cloud, "cloud.ply"), InvalidInput);
}

TEST(ScanInput, LandmarksAreSnappedOrRejected) {
  const Mesh body = cylinder(0.15, 0.15, 1.7, 64, 40);
  const ScanIndex index(body);
  LandmarkPositions lm;
  for (int k = 0; k < kNumLandmarks; ++k) lm.row(k) = body.V.row(k * 10);
  LandmarkPositions off = lm;
  off.col(1).array() += 0.01;  // 1 cm off (rings are 4 cm apart)
  double snap = 0;
  const LandmarkPositions s = snap_landmarks(off, index, "lm.json", {}, &snap);
  EXPECT_LT((s - lm).norm(), 1e-12);
  EXPECT_NEAR(snap, 0.01, 0.002);
  off.row(5).array() += 1.0;  // a metre away from everything
  try {
    snap_landmarks(off, index, "lm.json");
    FAIL();
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find(kLandmarkNames[5]), std::string::npos) << e.what();
  }
}

TEST(FitCli, WritesItsOutputsAndResumes) {
  const TempDir tmp;
  // Coarse (15 mm) scans: this test is about the files, not the accuracy.
  const ScanSetFiles set = make_scans(tmp / "s", 3, 903, "squat", 0.015);
  write_model(proxy_test_model(), tmp / "model.npz");
  std::string args = "fit --model " + (tmp / "model.npz").string() + " --landmarks " +
                     (set.dir / "truth/landmarks.json").string() + " --out " +
                     (tmp / "fit").string();
  for (const auto& s : set.scans) args += " " + s.string();
  std::string out;
  ASSERT_EQ(testing::run_cli(args, &out), 0) << out;
  for (const char* f :
       {"result.json", "body_standard.ply", "frames/000.ply", "frames/002.ply", "motion.bvh"})
    EXPECT_TRUE(std::filesystem::exists(tmp / "fit" / f)) << f;
  nlohmann::json r;
  std::ifstream(tmp / "fit/result.json") >> r;
  EXPECT_EQ(r["frames"].size(), 3u);
  EXPECT_EQ(r["frames_failed"], 0);
  EXPECT_EQ(r["shape"]["coefficients"].size(),
            static_cast<size_t>(proxy_test_model().shape_space.num_components()));
  const Mesh first = read_mesh(tmp / "fit/body_standard.ply");
  // Steps 2 and 3 in numbers: E_nn kept pairs of the template, E_shape brought T_i near the scan.
  const nlohmann::json& f0 = r["frames"][0];
  EXPECT_GT(f0["posture_fit"]["scan"]["pairs"].get<int>(), 0) << f0["posture_fit"];
  EXPECT_LE(f0["posture_fit"]["scan"]["final_energy"].get<double>(),
            f0["posture_fit"]["scan"]["initial_energy"].get<double>());
  EXPECT_GT(f0["shape_fit"]["iterations"].get<int>(), 0) << f0["shape_fit"];
  EXPECT_LT(f0["shape_fit"]["mean_distance"].get<double>(), 0.015) << f0["shape_fit"];

  // Interrupted after frame 1: the state of frame 2 and the result are gone.
  std::filesystem::remove(tmp / "fit/result.json");
  std::filesystem::remove(tmp / "fit/state/002.json");
  ASSERT_EQ(testing::run_cli(args + " --resume", &out), 0) << out;
  EXPECT_NE(out.find("resumed"), std::string::npos) << out;
  const Mesh again = read_mesh(tmp / "fit/body_standard.ply");
  EXPECT_LT((again.V - first.V).cwiseAbs().maxCoeff(), 1e-9);
  // The resumed frames' records come back from their state unchanged.
  nlohmann::json resumed;
  std::ifstream(tmp / "fit/result.json") >> resumed;
  for (int i : {0, 1}) {
    EXPECT_EQ(resumed["frames"][i]["posture_fit"], r["frames"][i]["posture_fit"]) << i;
    EXPECT_EQ(resumed["frames"][i]["shape_fit"], r["frames"][i]["shape_fit"]) << i;
  }
  // A fresh run into the finished folder is refused before fitting and touches nothing;
  // --force and --resume exclude each other.
  EXPECT_NE(testing::run_cli(args, &out), 0);
  EXPECT_NE(out.find("--force"), std::string::npos) << out;
  EXPECT_TRUE(std::filesystem::exists(tmp / "fit/result.json"));
  EXPECT_NE(testing::run_cli(args + " --resume --force", &out), 0);

  // Bad input: a clear error, and no result written.
  const std::string bad_out = (tmp / "bad").string();
  std::string a2 = "fit --model " + (tmp / "model.npz").string() + " --landmarks " +
                   (set.dir / "truth/landmarks.json").string() + " --out " + bad_out +
                   " --weights 1,2 " + set.scans[0].string();
  EXPECT_NE(testing::run_cli(a2, &out), 0);
  EXPECT_NE(out.find("--weights"), std::string::npos) << out;
  EXPECT_FALSE(std::filesystem::exists(tmp / "bad/result.json"));
  // Postures mode with one landmark set for three scans.
  std::ofstream(tmp / "one.json") << R"({"format": "bodyshape-landmarks", "version": 1,
      "units": "m", "landmarks": )"
                                  << "{}}";
  std::string a3 = "fit --model " + (tmp / "model.npz").string() + " --landmarks " +
                   (tmp / "one.json").string() + " --out " + bad_out + " " + set.scans[0].string();
  EXPECT_NE(testing::run_cli(a3, &out), 0);
  EXPECT_NE(out.find("head_top"), std::string::npos) << out;  // the missing names are named
}

}  // namespace
}  // namespace bodyshape
