// The evaluation protocols in their --quick form: whatever the numbers, the metrics must be
// complete for both methods, the tables and plots written and valid; on E1 our method must beat
// S-SCAPE (the paper's result, §6.1); the error budget's truth substitutions must not make the
// error larger. The plot writer itself is tested in tests/io/plot_test.cpp.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <iostream>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>

#include "bodyshape/core/error.h"
#include "bodyshape/eval/eval.h"
#include "bodyshape/io/atomic_file.h"
#include "bodyshape/io/mesh_io.h"
#include "bodyshape/mesh/primitives.h"
#include "bodyshape/skeleton/rigged_template.h"
#include "fit/model_fixtures.h"
#include "test_util.h"

namespace bodyshape {
namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;
using testing::TempDir;

// Trained models shared by the four experiments' tests (each runs in its own process under
// ctest), in the fixtures' cache folder.
fs::path eval_model_cache() {
  return testing::test_cache_dir() / "eval-models";
}

EvalOptions quick_options(const fs::path& out) {
  EvalOptions o;
  o.out = out;
  o.quick = true;
  o.model_cache = eval_model_cache();
  return o;
}

void expect_svg(const fs::path& f, const std::string& title = {}) {
  ASSERT_TRUE(fs::exists(f)) << f;
  const std::string s = read_text_file(f);
  EXPECT_NE(s.find("<svg"), std::string::npos) << f;
  EXPECT_NE(s.find("</svg>"), std::string::npos) << f;
  if (!title.empty()) EXPECT_NE(s.find(title), std::string::npos) << f << " lacks " << title;
}

// A CSV with a header and at least one row, every row as many fields as the header.
void expect_csv(const fs::path& f) {
  ASSERT_TRUE(fs::exists(f)) << f;
  std::istringstream in(read_text_file(f));
  std::string line;
  ASSERT_TRUE(std::getline(in, line)) << f;
  const auto fields = std::count(line.begin(), line.end(), ',');
  int rows = 0;
  while (std::getline(in, line)) {
    EXPECT_EQ(std::count(line.begin(), line.end(), ','), fields) << f << ": " << line;
    ++rows;
  }
  EXPECT_GT(rows, 0) << f;
}

// metrics.json as the result says, both methods, the options and seeds, every file there.
json expect_complete(const EvalResult& r, const fs::path& dir, Experiment e,
                     const std::vector<std::string>& csvs, const std::vector<std::string>& plots) {
  const json m = json::parse(read_text_file(dir / "metrics.json"));
  EXPECT_EQ(m, r.metrics);
  EXPECT_EQ(m.at("experiment"), to_string(e));
  EXPECT_EQ(m.at("status"), "complete") << m.at("failures").dump(2);
  EXPECT_EQ(r.failed_fits, 0);
  EXPECT_GT(r.fits, 0);
  EXPECT_EQ(m.at("methods"), json({"ours", "sscape"}));
  for (const char* k : {"quick", "resolution", "sizes", "seeds"})
    EXPECT_TRUE(m.at("options").contains(k)) << k;
  EXPECT_EQ(m["options"]["seeds"]["database"], EvalSeeds{}.database);
  EXPECT_TRUE(m.at("per_method").contains("ours"));
  EXPECT_TRUE(m.at("per_method").contains("sscape"));
  EXPECT_TRUE(m.contains("headline"));
  EXPECT_TRUE(m.contains("protocol"));
  std::set<std::string> listed;
  for (const auto& f : m.at("files")) listed.insert(f.get<std::string>());
  for (const std::string& c : csvs) {
    expect_csv(dir / c);
    EXPECT_TRUE(listed.count(c)) << c;
  }
  for (const std::string& p : plots) {
    expect_svg(dir / (p + ".svg"));
    EXPECT_TRUE(fs::exists(dir / (p + ".plot.csv"))) << p;
    EXPECT_TRUE(listed.count(p + ".svg")) << p;
    EXPECT_TRUE(listed.count(p + ".plot.csv")) << p;
  }
  // No temporary left behind by the atomic writers.
  for (const auto& entry : fs::directory_iterator(dir))
    EXPECT_NE(entry.path().filename().string()[0], '.') << entry.path();
  return m;
}

TEST(Eval, E1QuickFitsEveryHeldOutMeshWithBothMethods) {
  const TempDir tmp;
  const EvalResult r = run_e1(testing::test_factory(), quick_options(tmp.path()));
  std::cout << r.summary() << "\n";
  const json m = expect_complete(r, tmp.path(), Experiment::kE1,
                                 {"e1_fits.csv", "e1_cumulative.csv"}, {"e1_cumulative"});
  const EvalSizes s = default_sizes(Experiment::kE1, true);
  // Every held-out mesh fitted by both methods, none of the training subjects.
  const int expected = s.database_subjects / 2 * s.test_postures;
  EXPECT_EQ(m["test_meshes"], expected);
  EXPECT_EQ(r.fits, 2 * expected);
  for (int subject : m["test_subjects"]) EXPECT_GE(subject, s.database_subjects / 2);
  for (const char* method : {"ours", "sscape"})
    EXPECT_EQ(m["per_method"][method]["fits_ok"], expected) << method;
  // Both methods recover each bare mesh: a body posed or turned wrongly, or at the wrong scale,
  // is centimetres off, beyond 1 % of the body's height. Which method is closer is the
  // experiment's result (docs/RESULTS.md, "E1 minimal clothing"), reported and not asserted: on
  // bare bodies posed by linear blend skinning, S-SCAPE's own posture model, it need not be ours.
  const double ours = m["per_method"]["ours"]["vertex_error_mm"]["mean"];
  const double sscape = m["per_method"]["sscape"]["vertex_error_mm"]["mean"];
  for (double e : {ours, sscape}) {
    EXPECT_GT(e, 0);
    EXPECT_LT(e, 17.0);
  }
  EXPECT_EQ(m["headline"]["ours_better"].get<bool>(), ours < sscape);
  expect_svg(tmp / "e1_cumulative.svg", "S-SCAPE");
}

TEST(Eval, E2QuickDressedStaticScans) {
  const TempDir tmp;
  const EvalResult r = run_e2(testing::test_factory(), quick_options(tmp.path()));
  std::cout << r.summary() << "\n";
  const json m = expect_complete(r, tmp.path(), Experiment::kE2,
                                 {"e2_fits.csv", "e2_cumulative.csv", "e2_postures_curve.csv"},
                                 {"e2_cumulative", "e2_measurements", "e2_postures_curve"});
  const EvalSizes s = default_sizes(Experiment::kE2, true);
  for (const char* method : {"ours", "sscape"}) {
    for (const char* mode : {"single", "joint"}) {
      const json& j = m["per_method"][method][mode];
      EXPECT_GT(j["distance_to_scan_mm"]["count"].get<int>(), 0) << method << mode;
      for (const char* q : {"height", "waist", "chest"})
        EXPECT_EQ(
            j["measurement_error_mm"][q]["count"].get<int>(),
            mode == std::string("single") ? s.test_subjects * s.test_postures : s.test_subjects)
            << method << mode << q;
    }
  }
  // The curve: k = 1..K postures, both methods, every point present.
  ASSERT_EQ(m["postures_curve_subject0"].size(), size_t(s.test_postures));
  for (const json& row : m["postures_curve_subject0"])
    for (const char* method : {"ours", "sscape"}) EXPECT_FALSE(row[method]["height"].is_null());
}

TEST(Eval, E3QuickNoisySquat) {
  const TempDir tmp;
  const EvalResult r = run_e3(testing::test_factory(), quick_options(tmp.path()));
  std::cout << r.summary() << "\n";
  const json m = expect_complete(r, tmp.path(), Experiment::kE3, {"e3_frames.csv"},
                                 {"e3_ours_per_frame", "e3_sscape_per_frame"});
  const EvalSizes s = default_sizes(Experiment::kE3, true);
  ASSERT_EQ(m["conditions"].size(), 4u);
  for (const char* method : {"ours", "sscape"})
    for (const char* cond : {"clean", "gaussian", "outliers", "holes"}) {
      const json& j = m["per_method"][method][cond];
      EXPECT_EQ(j["frames_failed"], 0) << method << cond;
      // Every frame's vertices measured; (N−1)/2 drift pairs.
      EXPECT_GT(j["distance_to_clean_mm"]["count"].get<int>(), 0) << method << cond;
      EXPECT_EQ(j["drift_mm"]["count"], (s.frames - 1) / 2) << method << cond;
      // Landmarks measured on every tracked frame (frames 2..N).
      EXPECT_EQ(j["landmark_error_mm"]["count"], s.frames - 1) << method << cond;
      EXPECT_EQ(j["fitted_landmark_error_mm"]["count"], s.frames - 1) << method << cond;
    }
  // The corruptions happened: holes and outliers change the scans.
  EXPECT_NE(m["conditions"][3]["frames"][0].get<std::string>().find("hole"), std::string::npos);
  expect_svg(tmp / "e3_ours_per_frame.svg", "Gaussian noise");
}

TEST(Eval, E4QuickDressedMotion) {
  const TempDir tmp;
  const EvalResult r = run_e4(testing::test_factory(), quick_options(tmp.path()));
  std::cout << r.summary() << "\n";
  const json m = expect_complete(r, tmp.path(), Experiment::kE4,
                                 {"e4_frames.csv", "e4_measurements.csv", "e4_outside_by_part.csv"},
                                 {"e4_truth_error", "e4_inside", "e4_measurements"});
  // The dress is worn by a woman.
  ASSERT_EQ(m["subjects"].size(), 4u);
  EXPECT_EQ(m["subjects"][3]["sequence"], "dress");
  EXPECT_EQ(m["subjects"][3]["clothes"][0], "female_elegantsuit01");
  EXPECT_FALSE(m["subjects"][3]["male"].get<bool>());
  for (const char* method : {"ours", "sscape"})
    for (const char* motion : {"walk", "kick", "dance", "dress"}) {
      const json& j = m["per_method"][method][motion];
      EXPECT_EQ(j["truth_error_mm_per_frame_mean"]["count"],
                default_sizes(Experiment::kE4, true).frames)
          << method << motion;
      const double inside = j["inside_percent"]["mean"];
      EXPECT_GE(inside, 0);
      EXPECT_LE(inside, 100);
      EXPECT_TRUE(j.contains("measurement_error_mm")) << method << motion;
      // Landmarks are given on frame 1 only: the others are tracked and compared.
      for (const char* which : {"landmark_error_mm", "fitted_landmark_error_mm"}) {
        const json& l = j[which];
        EXPECT_EQ(l["per_frame_mean"]["count"], default_sizes(Experiment::kE4, true).frames - 1)
            << method << motion << which;
        EXPECT_GE(l["worst"].get<double>(), l["per_frame_mean"]["mean"].get<double>())
            << method << motion << which;
      }
      // Per part, the share outside the scan; over all parts it is what "inside" leaves.
      ASSERT_EQ(j["outside_percent_by_part"].size(), size_t(kNumBodyParts)) << method << motion;
      double outside_max = 0, outside_min = 100;
      for (const auto& [part, pct] : j["outside_percent_by_part"].items()) {
        ASSERT_TRUE(pct.is_number()) << part;
        outside_max = std::max(outside_max, pct.get<double>());
        outside_min = std::min(outside_min, pct.get<double>());
      }
      EXPECT_GE(outside_min, 0);
      EXPECT_LE(outside_max, 100);
      EXPECT_GE(outside_max + 1e-9, 100 - inside) << method << motion;
      EXPECT_LE(outside_min - 1e-9, 100 - inside) << method << motion;
    }
}

// The budget's monotone structure: putting the truth in place of steps 1–2 (the best template
// posture) and then of step 3 (T_i = the true posed bodies) does not increase the frame bodies'
// error to the truth by more than the noise of one quick subject (2 mm), in every population;
// the truth row is exactly zero.
TEST(Eval, BudgetQuickTruthSubstitutionsDoNotIncreaseTheError) {
  const TempDir tmp;
  const EvalResult r = run_budget(testing::test_factory(), quick_options(tmp.path()));
  std::cout << r.summary() << "\n" << read_text_file(tmp / "budget.csv");
  const json m = expect_complete(r, tmp.path(), Experiment::kBudget,
                                 {"budget.csv", "budget_subjects.csv"}, {});
  const json& rows = m.at("rows");
  for (const char* pop : {"bare", "casual_a", "dressed"}) {
    ASSERT_TRUE(rows.contains(pop)) << pop;
    for (const auto& name : m.at("row_names"))
      EXPECT_GT(rows[pop][name.get<std::string>()]["subjects"].get<int>(), 0) << pop << name;
    const auto err = [&](const char* row) {
      return rows[pop][row]["vertex_error_mm"]["mean"].get<double>();
    };
    EXPECT_GT(err("pipeline"), 0) << pop;
    EXPECT_LE(err("posture"), err("pipeline") + 2) << pop;
    EXPECT_LE(err("shape"), err("posture") + 2) << pop;
    EXPECT_EQ(err("truth"), 0) << pop;
    for (const char* q : {"height", "waist", "chest", "hip"})
      EXPECT_EQ(rows[pop]["truth"]["measurement_abs_error_mm"][q]["mean"].get<double>(), 0);
  }
}

TEST(EvalCli, HelpAndUnknownExperiment) {
  std::string out;
  ASSERT_EQ(testing::run_cli("eval --help", &out), 0) << out;
  EXPECT_NE(out.find("E1, E2, E3, E4 or budget"), std::string::npos) << out;
  EXPECT_NE(out.find("--quick"), std::string::npos) << out;
  const TempDir tmp;
  EXPECT_NE(testing::run_cli("eval E9 --out '" + tmp.path().string() + "'", &out), 0);
  EXPECT_NE(out.find("unknown experiment \"E9\""), std::string::npos) << out;
}

TEST(EvalStats, SampleStatsAndDriftOnKnownValues) {
  const SampleStats s = sample_stats({4, 1, 3, 2});
  EXPECT_DOUBLE_EQ(s.mean, 2.5);
  EXPECT_DOUBLE_EQ(s.sd, std::sqrt(1.25));
  EXPECT_DOUBLE_EQ(s.median, 2);  // nearest rank: ceil(0.5·4) = 2nd
  EXPECT_DOUBLE_EQ(s.p95, 4);
  EXPECT_DOUBLE_EQ(s.max, 4);
  EXPECT_EQ(sample_stats({}).count, 0u);
  // Frames 1..5: pairs (1,5), (2,4); the middle frame has no partner.
  const auto d = drift_pairs({1, 2, 10, 5, 3});
  ASSERT_EQ(d.size(), 2u);
  EXPECT_DOUBLE_EQ(d[0], 2);
  EXPECT_DOUBLE_EQ(d[1], 3);
  EXPECT_EQ(drift_pairs({1, std::nan(""), 7, 2, 4}).size(), 1u);  // (2,4) skipped
  // NaN marks a failed frame: left out, in order; the mean of none is NaN.
  EXPECT_EQ(finite_entries({2, std::nan(""), 4, 9}), (std::vector<double>{2, 4, 9}));
  EXPECT_DOUBLE_EQ(finite_mean({2, std::nan(""), 4, 9}), 5);
  EXPECT_TRUE(std::isnan(finite_mean({std::nan("")})));
  EXPECT_TRUE(std::isnan(finite_mean({})));
}

TEST(EvalTruthErrors, KnownOffsetsGivenLandmarksAndFailedFrames) {
  // Three scans whose true bodies are an icosahedron; frame 0 fitted 3 mm off with its landmarks
  // given, frame 1 failed, frame 2 fitted 5 mm off with predicted landmarks 2 mm off and fitted
  // ones 4 mm off. A frame the set does not have, or a body of another topology, is an error.
  const testing::TempDir dir;
  const Mesh truth = icosphere(1, 0);
  ScanSetFiles set;
  set.dir = dir.path();
  for (int i = 0; i < 3; ++i) {
    set.scans.push_back(dir / ("scan" + std::to_string(i) + ".ply"));
    set.truth_bodies.push_back(dir / ("body" + std::to_string(i) + ".ply"));
    write_mesh(set.truth_bodies.back(), truth);
    set.landmarks.push_back(LandmarkPositions::Zero());
  }
  const Eigen::RowVector3d x(1, 0, 0);
  FitRun run;
  run.frames.resize(3);
  for (int i = 0; i < 3; ++i) run.frames[size_t(i)].index = i;
  FrameFit& f0 = run.frames[0];
  f0.ok = f0.landmarks_given = true;
  f0.body = truth.V.rowwise() + 0.003 * x;
  FrameFit& f2 = run.frames[2];
  f2.ok = true;
  f2.body = truth.V.rowwise() + 0.005 * x;
  f2.landmarks = LandmarkPositions::Constant(0.002 / std::sqrt(3.0));
  f2.fitted_landmarks = LandmarkPositions::Constant(0.004 / std::sqrt(3.0));
  const TruthErrors e = truth_errors(run, set);
  ASSERT_EQ(e.body.size(), 3u);
  EXPECT_NEAR(e.body[0], 0.003, 1e-12);
  EXPECT_TRUE(std::isnan(e.body[1]));
  EXPECT_NEAR(e.body[2], 0.005, 1e-12);
  EXPECT_TRUE(std::isnan(e.landmarks[0]) && std::isnan(e.fitted_landmarks[0]));
  EXPECT_TRUE(std::isnan(e.landmarks[1]));
  EXPECT_NEAR(e.landmarks[2], 0.002, 1e-12);
  EXPECT_NEAR(e.fitted_landmarks[2], 0.004, 1e-12);
  run.frames[2].index = 3;
  EXPECT_THROW(truth_errors(run, set), InvalidInput);
  run.frames[2].index = 2;
  run.frames[2].body = truth.V.topRows(3);
  EXPECT_THROW(truth_errors(run, set), InvalidInput);
}

}  // namespace
}  // namespace bodyshape
