// The S-SCAPE baseline's model file, its training from a database on the main method's template
// stage, and `bodyshape train|inspect|fit --method sscape` (DESIGN §7).
#include "bodyshape/model/sscape_model.h"

#include <gtest/gtest.h>

#include <fstream>

#include "bodyshape/core/error.h"
#include "bodyshape/io/atomic_file.h"
#include "bodyshape/io/mesh_io.h"
#include "bodyshape/io/npz.h"
#include "bodyshape/synth/database.h"
#include "bodyshape/synth/scan_set.h"
#include "fit/model_fixtures.h"
#include "test_util.h"

namespace bodyshape {
namespace {

using testing::proxy_test_model;
using testing::proxy_test_sscape_model;
using testing::TempDir;

Eigen::MatrixXd dense(const Eigen::SparseMatrix<double, Eigen::RowMajor>& m) {
  return m;
}

template <class Read>
std::string read_error(const std::filesystem::path& p, Read read) {
  try {
    (void)read(p);
  } catch (const IOError& e) {
    return e.what();
  } catch (const std::exception& e) {
    ADD_FAILURE() << "not an IOError: " << e.what();
    return e.what();
  }
  ADD_FAILURE() << p << " was accepted";
  return {};
}

void rewrite(const std::filesystem::path& from, const std::filesystem::path& to,
             const std::string& drop, const std::string& meta = {}) {
  const NpzReader r(from);
  NpzWriter w;
  for (const std::string& name : r.array_names())
    if (name != drop) w.add_raw(name, r.array(name));
  w.add_text("meta.json", meta.empty() ? r.text("meta.json") : meta);
  w.write(to);
}

TEST(SscapeModelFile, RoundTripIsExact) {
  const SscapeModelFile& m = proxy_test_sscape_model();
  const TempDir t;
  write_sscape_model(m, t / "s.npz");
  const SscapeModelFile r = read_sscape_model(t / "s.npz");
  EXPECT_EQ(r.topology, m.topology);
  EXPECT_EQ(r.sscape.rigged.V, m.sscape.rigged.V);
  EXPECT_EQ(r.sscape.rigged.F, m.sscape.rigged.F);
  EXPECT_EQ(r.sscape.rigged.skeleton.joints, m.sscape.rigged.skeleton.joints);
  EXPECT_EQ(dense(r.sscape.rigged.weights), dense(m.sscape.rigged.weights));
  EXPECT_EQ(r.sscape.rigged.landmark_vertex, m.sscape.rigged.landmark_vertex);
  EXPECT_EQ(dense(r.sscape.joint_regressor.weights), dense(m.sscape.joint_regressor.weights));
  EXPECT_EQ(r.sscape.mean, m.sscape.mean);
  EXPECT_EQ(r.sscape.components, m.sscape.components);
  EXPECT_EQ(r.sscape.variances, m.sscape.variances);
  EXPECT_EQ(r.sscape.total_variance, m.sscape.total_variance);
  EXPECT_EQ(r.sscape.num_samples, m.sscape.num_samples);
  EXPECT_EQ(r.measurement.faces, m.measurement.faces);
  EXPECT_EQ(r.measurement.torso_faces, m.measurement.torso_faces);
  EXPECT_EQ(r.measurement.chest_level, m.measurement.chest_level);
  EXPECT_EQ(r.measurement.waist_level, m.measurement.waist_level);
  EXPECT_EQ(r.measurement.hip_level, m.measurement.hip_level);
  EXPECT_EQ(r.training, m.training);
  // The same body from the same coefficients.
  const Eigen::VectorXd c = 0.5 * m.sscape.variances.cwiseSqrt();
  EXPECT_EQ(r.sscape.shape(c), m.sscape.shape(c));
}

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
  EXPECT_EQ(s.measurement.chest_level, m.measurement.chest_level);
  EXPECT_EQ(s.measurement.waist_level, m.measurement.waist_level);
  EXPECT_EQ(s.measurement.hip_level, m.measurement.hip_level);
  EXPECT_EQ(s.sscape.num_samples, 8);  // the 8 standard-posture meshes, not all 24
  EXPECT_GE(s.sscape.variances.sum() / s.sscape.total_variance, 0.97);
  EXPECT_EQ(s.training["method"], "sscape");
  EXPECT_EQ(s.training["num_meshes"], 24);
  // The Procrustes mean of bodies that share the rest frame stays within a millimetre of the
  // plain mean the main template is.
  EXPECT_LT((s.sscape.rigged.V - m.rigged.V).rowwise().norm().maxCoeff(), 1e-3);
}

TEST(SscapeModelFile, CorruptAndMismatchedKindsAreRejected) {
  const TempDir t;
  write_sscape_model(proxy_test_sscape_model(), t / "s.npz");
  write_model(proxy_test_model(), t / "m.npz");
  const auto sscape = [](const std::filesystem::path& p) { return read_sscape_model(p); };
  const auto ours = [](const std::filesystem::path& p) { return read_model(p); };
  // Each kind read as the other: the message names the file and what it is.
  std::string e = read_error(t / "s.npz", ours);
  EXPECT_NE(e.find("s.npz"), std::string::npos) << e;
  EXPECT_NE(e.find("S-SCAPE baseline model file"), std::string::npos) << e;
  e = read_error(t / "m.npz", sscape);
  EXPECT_NE(e.find("m.npz"), std::string::npos) << e;
  EXPECT_NE(e.find("main method"), std::string::npos) << e;
  EXPECT_EQ(model_file_format(t / "s.npz"), kSscapeModelFormatName);
  EXPECT_EQ(model_file_format(t / "m.npz"), kModelFormatName);
  // Another version, a missing array, a bad count, truncation, not a zip.
  const NpzReader r(t / "s.npz");
  nlohmann::json meta = nlohmann::json::parse(r.text("meta.json"));
  meta["version"] = 2;
  rewrite(t / "s.npz", t / "v2.npz", "", meta.dump());
  EXPECT_NE(read_error(t / "v2.npz", sscape).find("version 2"), std::string::npos);
  meta["version"] = 1;
  meta["num_components"] = 999;
  rewrite(t / "s.npz", t / "count.npz", "", meta.dump());
  EXPECT_NE(read_error(t / "count.npz", sscape).find("num_components"), std::string::npos);
  rewrite(t / "s.npz", t / "missing.npz", "sscape_variances");
  EXPECT_NE(read_error(t / "missing.npz", sscape).find("sscape_variances"), std::string::npos);
  rewrite(t / "s.npz", t / "nomeas.npz", "measurement_levels");
  EXPECT_NE(read_error(t / "nomeas.npz", sscape).find("measurement_levels"), std::string::npos);
  const std::string bytes = read_text_file(t / "s.npz");
  std::ofstream(t / "cut.npz", std::ios::binary) << bytes.substr(0, bytes.size() / 2);
  EXPECT_NE(read_error(t / "cut.npz", sscape).find("cut.npz"), std::string::npos);
  std::ofstream(t / "junk.npz") << "junk";
  EXPECT_NE(read_error(t / "junk.npz", sscape).find("junk.npz"), std::string::npos);
  // The untouched copy reads (the rewrite itself is faithful).
  rewrite(t / "s.npz", t / "same.npz", "");
  EXPECT_NO_THROW(read_sscape_model(t / "same.npz"));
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

// Sequence mode: landmarks given on frame 0 only, later frames tracked from the previous
// frame's fitted body; one shape for all frames.
TEST(SscapeFit, SequenceTracksLandmarksFromThePreviousFrame) {
  const TempDir t;
  ScanSetOptions so;
  so.out = t / "seq";
  so.seed = 907;
  so.resolution = "proxy:female1605";
  so.scanner.voxel_size = 0.015;
  // The first frames of the paper's 31-frame squat (small steps, as a sequence has).
  generate_sequence(testing::test_factory(), Motion::kSquat, 31, so);
  const ScanSetFiles set = read_scan_set(so.out);
  std::vector<Mesh> scans;
  for (size_t i = 0; i < 3; ++i) scans.push_back(read_mesh(set.scans[i]));
  SscapeScansOptions o;
  o.mode = FitMode::kSequence;
  const FitRun run = fit_sscape_scans(proxy_test_sscape_model(), scans, {set.landmarks[0]}, o);
  ASSERT_EQ(run.frames.size(), 3u);
  EXPECT_EQ(run.failed, 0);
  EXPECT_TRUE(run.frames[0].landmarks_given);
  for (size_t i = 0; i < 3; ++i) {
    const FrameFit& f = run.frames[i];
    const double lm = (f.landmarks - set.landmarks[i]).rowwise().norm().mean();
    const double truth = (f.body - read_mesh(set.truth_bodies[i]).V).rowwise().norm().mean();
    std::cout << "[ measured ] S-SCAPE squat frame " << i << ": landmark error " << lm * 1000
              << " mm, vertex error " << truth * 1000 << " mm, to scan " << f.mean_distance * 1000
              << " mm\n";
    if (i > 0) EXPECT_FALSE(f.landmarks_given);
    EXPECT_LT(lm, 0.05) << i;     // tracked landmarks stay on their body part
    EXPECT_LT(truth, 0.03) << i;  // a bare body: the fit is close to the truth
  }
  // One shape: every frame's body is the standard body posed.
  EXPECT_EQ(run.shape.frames, (std::vector<int>{0, 1, 2}));
  EXPECT_GT(run.shape.scale, 0);
  // Postures mode without one landmark set per scan is bad input.
  o.mode = FitMode::kPostures;
  EXPECT_THROW(fit_sscape_scans(proxy_test_sscape_model(), scans, {set.landmarks[0]}, o),
               InvalidInput);
}

}  // namespace
}  // namespace bodyshape
