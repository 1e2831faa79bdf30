#include "bodyshape/eval/eval.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <iomanip>
#include <limits>
#include <optional>
#include <sstream>

#include "bodyshape/core/error.h"
#include "bodyshape/fit/fit_io.h"
#include "bodyshape/fit/pipeline.h"
#include "bodyshape/io/atomic_file.h"
#include "bodyshape/io/mesh_io.h"
#include "bodyshape/model/model.h"
#include "bodyshape/model/sscape_model.h"
#include "bodyshape/model/train.h"
#include "bodyshape/synth/database.h"
#include "bodyshape/synth/noise.h"
#include "bodyshape/synth/population.h"
#include "bodyshape/synth/scan_set.h"
#include "bodyshape/synth/scanner.h"
#include "bodyshape/synth/subject.h"
#include "context.h"

namespace bodyshape {

using namespace eval_internal;

Experiment parse_experiment(const std::string& name) {
  std::string n = name;
  for (char& c : n) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  if (n == "E1") return Experiment::kE1;
  if (n == "E2") return Experiment::kE2;
  if (n == "E3") return Experiment::kE3;
  if (n == "E4") return Experiment::kE4;
  if (n == "BUDGET") return Experiment::kBudget;
  throw InvalidInput("unknown experiment \"" + name + "\" (E1, E2, E3, E4 or budget)");
}

const char* to_string(Experiment e) {
  switch (e) {
    case Experiment::kE1:
      return "E1";
    case Experiment::kE2:
      return "E2";
    case Experiment::kE3:
      return "E3";
    case Experiment::kE4:
      return "E4";
    case Experiment::kBudget:
      return "budget";
  }
  return "?";
}

EvalSizes default_sizes(Experiment e, bool quick) {
  EvalSizes s;
  // One training database for all four experiments (so trained models are shared): the paper's
  // MPI database has 114 subjects; 20 generated subjects × 4 postures keep a full run within
  // an hour on 2 cores at proxy resolution. Quick: 8 × 2, the smallest that leaves the
  // posture-invariant space and the S-SCAPE PCA more than one component each.
  s.database_subjects = quick ? 8 : 20;
  s.database_postures = quick ? 2 : 4;
  s.canonical_landmarks = quick ? 150 : 300;  // 150 tracks as well (docs/RESULTS.md)
  switch (e) {
    case Experiment::kE1:
      s.test_postures = quick ? 1 : s.database_postures;  // every mesh of the test half
      break;
    case Experiment::kE2:
      // Paper: 18 scans of 4 subjects in up to 5 postures (Kinect Fusion); our scanner at 5 mm.
      s.test_subjects = quick ? 1 : 4;
      s.test_postures = quick ? 2 : 5;
      s.voxel = quick ? 0.02 : 0.005;
      break;
    case Experiment::kE3:
      s.frames = quick ? 3 : 31;  // paper: 31, frame 16 the deepest; quick: one drift pair
      s.voxel = quick ? 0.02 : 0.01;
      break;
    case Experiment::kE4:
      s.frames = quick ? 2 : 15;
      s.voxel = quick ? 0.02 : 0.01;
      break;
    case Experiment::kBudget:
      // Per population: held-out subjects in 5 postures, fitted jointly (DESIGN §11).
      s.test_subjects = quick ? 1 : 10;
      s.test_postures = quick ? 2 : 5;
      s.voxel = quick ? 0.02 : 0.005;
      break;
  }
  return s;
}

SampleStats sample_stats(std::vector<double> v) {
  SampleStats s;
  s.count = v.size();
  if (v.empty()) return s;
  double sum = 0;
  for (double x : v) sum += x;
  s.mean = sum / double(v.size());
  double ss = 0;
  for (double x : v) ss += (x - s.mean) * (x - s.mean);
  s.sd = std::sqrt(ss / double(v.size()));
  std::sort(v.begin(), v.end());
  auto q = [&](double p) { return v[size_t(std::ceil(p * double(v.size()))) - (p > 0 ? 1 : 0)]; };
  s.median = q(0.5);
  s.p95 = q(0.95);
  s.max = v.back();
  return s;
}

json to_json(const SampleStats& s) {
  return {{"mean", s.mean}, {"sd", s.sd},   {"median", s.median},
          {"p95", s.p95},   {"max", s.max}, {"count", s.count}};
}

std::vector<double> drift_pairs(const std::vector<double>& e) {
  std::vector<double> d;
  const size_t n = e.size();
  for (size_t i = 0; i < n / 2; ++i) {
    const double a = e[i], b = e[n - 1 - i];
    if (std::isnan(a) || std::isnan(b)) continue;
    d.push_back(std::abs(a - b));
  }
  return d;
}

std::string EvalResult::summary() const {
  std::ostringstream o;
  o << to_string(experiment) << ": " << fits << " fits"
    << (failed_fits ? " (" + std::to_string(failed_fits) + " failed)" : std::string()) << ", "
    << std::fixed << std::setprecision(1) << seconds << " s";
  if (metrics.contains("headline")) {
    for (const auto& [k, v] : metrics["headline"].items()) {
      o << "\n  " << k << ": ";
      if (v.is_number_float())
        o << std::setprecision(2) << v.get<double>();
      else
        o << v.dump();
    }
  }
  return o.str();
}

void apply_quick_caps(FitOptions& ours, SscapeScansOptions& sscape) {
  ours.shape.max_icp_iterations_per_stage = std::min(ours.shape.max_icp_iterations_per_stage, 2);
  int& restriction = ours.restriction.reconstruction.max_iterations;
  restriction = std::min(restriction, 100);
  sscape.fit.max_alternations = std::min(sscape.fit.max_alternations, 8);
}

// ---------------------------------------------------------------------------------------------
// E1: minimal clothing (paper §6.1, "Subjects in minimal tight clothing").

EvalResult run_e1(const BodyFactory& factory, const EvalOptions& options) {
  Context c(Experiment::kE1, factory, options);
  const int n = c.sizes.database_subjects, half = n / 2;
  const std::vector<int> train_subjects = range(0, half);
  const Trained t = c.train(train_subjects, "half");
  const Database& db = c.database();

  // The test meshes: postures 0..test_postures−1 of every subject of the second half.
  std::vector<const DatabaseEntry*> tests;
  for (const DatabaseEntry& e : db.meshes)
    if (e.subject >= half && e.posture < c.sizes.test_postures) tests.push_back(&e);
  std::vector<double> all[2];
  std::vector<double> per_fit[2];
  std::ostringstream csv;
  csv << "method,subject,posture,standard,mean_mm,median_mm,p95_mm,max_mm,seconds,status\n";
  int done = 0;
  c.progress("fit", 0, int(tests.size()));
  for (const DatabaseEntry* e : tests) {
    const Mesh mesh = read_mesh(e->file);
    LandmarkPositions lm;
    for (int k = 0; k < kNumLandmarks; ++k)
      lm.row(k) = mesh.V.row(t.ours.rigged.landmark_vertex[size_t(k)]);
    const std::string name =
        "subject" + std::to_string(e->subject) + "_posture" + std::to_string(e->posture);
    for (int m : {kOurs, kSscape}) {
      const FitOutcome f = c.fit(m, t, FitMode::kPostures, {mesh}, {lm}, name, {e->file.string()});
      SampleStats s;
      if (f.ok && f.run.frames[0].ok) {
        const std::vector<double> d = to_truth_mm(f.run.frames[0].body, mesh.V);
        s = sample_stats(d);
        append(all[m], d);
        per_fit[m].push_back(s.mean);
      }
      const bool ok = f.ok && f.run.frames[0].ok;
      csv << kMethod[m] << ',' << e->subject << ',' << e->posture << ',' << e->standard << ','
          << (ok ? fmt(s.mean) : "") << ',' << (ok ? fmt(s.median) : "") << ','
          << (ok ? fmt(s.p95) : "") << ',' << (ok ? fmt(s.max) : "") << ',' << fmt(f.seconds) << ','
          << (ok ? "ok" : "failed") << "\n";
    }
    c.progress("fit", ++done, int(tests.size()));
  }
  c.write_csv("e1_fits.csv", csv.str());
  c.write_csv("e1_cumulative.csv", cumulative_csv({{kMethod[0], all[0]}, {kMethod[1], all[1]}}));
  json per_method;
  for (int m : {kOurs, kSscape}) {
    per_method[kMethod[m]] = {{"vertex_error_mm", to_json(sample_stats(all[m]))},
                              {"per_fit_mean_error_mm", to_json(sample_stats(per_fit[m]))},
                              {"fits_ok", per_fit[m].size()}};
  }
  c.metrics["per_method"] = per_method;
  c.metrics["test_meshes"] = tests.size();
  c.metrics["test_subjects"] = range(half, n);
  c.metrics["protocol"] =
      "train both methods on subjects 0.." + std::to_string(half - 1) +
      " of the database, fit every mesh (postures < test_postures) of the others alone "
      "(postures mode, the 14 true landmarks given); error = distance of each result vertex to "
      "its ground-truth vertex";
  const double mo = sample_stats(all[0]).mean, ms = sample_stats(all[1]).mean;
  c.metrics["headline"] = {{"ours_mean_vertex_error_mm", mo},
                           {"sscape_mean_vertex_error_mm", ms},
                           {"ours_better", !all[0].empty() && !all[1].empty() && mo < ms}};
  c.progress("plots", 0, 1);
  Plot p;
  p.title = "E1 minimal clothing: " + std::to_string(tests.size()) + " held-out meshes";
  p.xlabel = "distance to the ground-truth vertex (mm)";
  p.ylabel = "vertices within the distance (%)";
  p.ymin = 0;
  p.ymax = 100;
  for (int m : {kOurs, kSscape})
    if (!all[m].empty()) p.series.push_back(cumulative_series(kMethodTitle[m], all[m]));
  if (!p.series.empty()) c.plot(p, "e1_cumulative");
  c.progress("plots", 1, 1);
  return c.finish();
}

// ---------------------------------------------------------------------------------------------
// E2: dressed static scans (paper §6.1, "Subjects in casual clothing").

EvalResult run_e2(const BodyFactory& factory, const EvalOptions& options) {
  Context c(Experiment::kE2, factory, options);
  const Trained t = c.train(all_subjects(c.sizes), "all");
  const int S = c.sizes.test_subjects, K = c.sizes.test_postures;
  constexpr const char* kMode[2] = {"single", "joint"};
  std::vector<double> dist[2][2];     // [method][mode]: every result vertex to its scan, mm
  std::vector<double> merr[2][2][4];  // [method][mode][measure]: estimate − truth, mm
  std::vector<std::array<double, 4>> curve[2];  // subject 0, the first k = 1..K postures
  std::ostringstream csv;
  csv << "method,mode,subject,postures,height_err_mm,waist_err_mm,chest_err_mm,hip_err_mm,"
         "mean_dist_to_scan_mm,seconds,status\n";
  json subjects = json::array();
  const int total_fits = 2 * S * (K + 1) + 2 * std::max(0, K - 2);
  for (int s = 0; s < S; ++s) {
    const std::uint64_t seed = c.options.seeds.e2 + std::uint64_t(s);
    const ShapeParameters person = sample_population(1, seed, factory.model())[0];
    const bool male = person.macro.gender >= 0.5;
    ScanSetOptions so = scan_options(c, c.out / "data" / "e2" / ("subject" + std::to_string(s)),
                                     seed, t.ours.topology);
    so.shape = person;
    so.clothes = {casual_clothes(male, s), "shoes03"};
    so.progress = [&](int d, int n) { c.progress("scans", d, n); };
    generate_scan_set(factory, K, so);
    const ScanSetFiles set = read_scan_set(so.out);
    const std::vector<Mesh> scans = read_meshes(set.scans);
    const Measurements truth = truth_in_topology(factory, person, t);
    json sj = {{"subject", s},
               {"seed", seed},
               {"male", male},
               {"clothes", so.clothes},
               {"truth_mm", measurements_mm(truth)},
               {"truth_hm08_mm", measurements_mm(set.truth)},
               {"scan_vertices", json::array()}};
    for (const Mesh& m : scans) sj["scan_vertices"].push_back(m.num_vertices());
    subjects.push_back(sj);

    // Fits the scans `idx` jointly (one scan: alone) and records distances and errors.
    auto run = [&](int m, int mode, const std::vector<int>& idx) -> std::array<double, 4> {
      std::vector<Mesh> in;
      std::vector<LandmarkPositions> lm;
      std::vector<std::string> files;
      std::string name = "e2_subject" + std::to_string(s) + "_postures";
      for (int i : idx) {
        in.push_back(scans[size_t(i)]);
        lm.push_back(set.landmarks[size_t(i)]);
        files.push_back(set.scans[size_t(i)].string());
        name += '_';  // (two appends: GCC 12 warns falsely (-Wrestrict) on "_" + std::string)
        name += std::to_string(i);
      }
      const FitOutcome f = c.fit(m, t, FitMode::kPostures, in, lm, name, files);
      c.progress("fit", c.result.fits, total_fits);
      std::array<double, 4> err{nan(), nan(), nan(), nan()};
      double mean_dist = nan();
      if (f.ok) {
        std::vector<double> d;
        for (const FrameFit& fr : f.run.frames)
          if (fr.ok) append(d, to_surface_mm(fr.body, in[size_t(fr.index)]));
        mean_dist = sample_stats(d).mean;
        err = measurement_errors_mm(f.run.shape.measurements, truth);
        if (mode >= 0) {
          append(dist[m][mode], d);
          for (int q = 0; q < 4; ++q) merr[m][mode][q].push_back(err[size_t(q)]);
        }
      }
      csv << kMethod[m] << ',' << (mode == 1 || idx.size() > 1 ? "joint" : "single") << ',' << s
          << ',' << idx.size();
      for (double e : err) csv << ',' << fmt(e);
      csv << ',' << fmt(mean_dist) << ',' << fmt(f.seconds) << ',' << (f.ok ? "ok" : "failed")
          << "\n";
      return err;
    };
    for (int m : {kOurs, kSscape}) {
      for (int p = 0; p < K; ++p) {
        const auto e = run(m, 0, {p});
        if (s == 0 && p == 0) curve[m].push_back(e);
      }
      if (s == 0)  // the curve's middle points: the first k postures jointly, 1 < k < K
        for (int k = 2; k < K; ++k) curve[m].push_back(run(m, -1, range(0, k)));
      const auto e = run(m, 1, range(0, K));
      if (s == 0 && K > 1) curve[m].push_back(e);
    }
  }
  c.metrics["subjects"] = subjects;
  c.write_csv("e2_fits.csv", csv.str());
  json per_method;
  for (int m : {kOurs, kSscape}) {
    for (int mode : {0, 1}) {
      json j = {{"distance_to_scan_mm", to_json(sample_stats(dist[m][mode]))}};
      for (int q = 0; q < 4; ++q) {
        std::vector<double> a = merr[m][mode][q];
        for (double& x : a) x = std::abs(x);
        j["measurement_error_mm"][kMeasure[q]] = to_json(sample_stats(merr[m][mode][q]));
        j["measurement_abs_error_mm"][kMeasure[q]] = to_json(sample_stats(a));
      }
      per_method[kMethod[m]][kMode[mode]] = j;
    }
  }
  c.metrics["per_method"] = per_method;
  json cj = json::array();
  for (size_t k = 0; k < curve[0].size(); ++k) {
    json row = {{"postures", k + 1}};
    for (int m : {kOurs, kSscape})
      for (int q = 0; q < 4; ++q)
        row[kMethod[m]][kMeasure[q]] = k < curve[m].size() && !std::isnan(curve[m][k][size_t(q)])
                                           ? json(curve[m][k][size_t(q)])
                                           : json(nullptr);
    cj.push_back(row);
  }
  c.metrics["postures_curve_subject0"] = cj;
  c.metrics["protocol"] =
      "both methods trained on all database subjects; held-out dressed subjects scanned in " +
      std::to_string(K) +
      " postures (posture 0 standard); each scan fitted alone (single) and all of a subject's "
      "postures jointly (joint), true landmarks given on every scan; distances from result "
      "vertices to the closest scan point; measurement errors = estimate − truth of the "
      "standard-posture body, truth measured on the true body in the models' topology by the same "
      "template (truth_mm; truth_hm08_mm on the hm08 body); subject 0 also fitted with its first k "
      "postures, k = 1.." +
      std::to_string(K);
  c.metrics["headline"] = {
      {"ours_single_mean_dist_to_scan_mm", sample_stats(dist[0][0]).mean},
      {"sscape_single_mean_dist_to_scan_mm", sample_stats(dist[1][0]).mean},
      {"ours_joint_height_abs_err_mm",
       per_method["ours"]["joint"]["measurement_abs_error_mm"]["height"]["mean"]},
      {"sscape_joint_height_abs_err_mm",
       per_method["sscape"]["joint"]["measurement_abs_error_mm"]["height"]["mean"]}};

  // CSV of the curve and the plots.
  {
    std::ostringstream o;
    o << "postures";
    for (int m : {kOurs, kSscape})
      for (int q = 0; q < 3; ++q) o << ',' << kMethod[m] << '_' << kMeasure[q] << "_abs_err_mm";
    o << "\n";
    for (size_t k = 0; k < curve[0].size(); ++k) {
      o << k + 1;
      for (int m : {kOurs, kSscape})
        for (int q = 0; q < 3; ++q)
          o << ',' << (k < curve[m].size() ? fmt(std::abs(curve[m][k][size_t(q)])) : "");
      o << "\n";
    }
    c.write_csv("e2_postures_curve.csv", o.str());
  }
  std::vector<std::pair<std::string, std::vector<double>>> sets;
  for (int m : {kOurs, kSscape})
    for (int mode : {0, 1})
      sets.emplace_back(std::string(kMethod[m]) + "_" + kMode[mode], dist[m][mode]);
  c.write_csv("e2_cumulative.csv", cumulative_csv(sets));
  c.progress("plots", 0, 3);
  Plot p;
  p.title = "E2 dressed static scans: " + std::to_string(S) + " subjects × " + std::to_string(K) +
            " postures";
  p.xlabel = "distance to the scan (mm)";
  p.ylabel = "vertices within the distance (%)";
  p.ymin = 0;
  p.ymax = 100;
  for (int m : {kOurs, kSscape})
    for (int mode : {0, 1})
      if (!dist[m][mode].empty())
        p.series.push_back(cumulative_series(
            std::string(kMethodTitle[m]) + ", " + (mode ? "joint fit" : "single scans"),
            dist[m][mode]));
  if (!p.series.empty()) c.plot(p, "e2_cumulative");
  c.progress("plots", 1, 3);
  Plot b;
  b.title = "E2 measurement errors (estimate − truth), mean ± sd";
  b.xlabel = "measurement";
  b.ylabel = "error (mm)";
  b.categories = {"height", "waist", "chest"};
  b.legend_position = "below";
  for (int m : {kOurs, kSscape})
    for (int mode : {0, 1}) {
      PlotSeries s;
      s.title = std::string(kMethodTitle[m]) + ", " + (mode ? "joint" : "single");
      for (int q = 0; q < 3; ++q) {
        const SampleStats st = sample_stats(merr[m][mode][q]);
        s.y.push_back(st.mean);
        s.error.push_back(st.sd);
      }
      b.series.push_back(s);
    }
  c.plot(b, "e2_measurements");
  c.progress("plots", 2, 3);
  Plot k;
  k.title = "E2 subject 0: measurement error against the number of postures";
  k.xlabel = "postures fitted jointly";
  k.ylabel = "absolute error (mm)";
  k.points = true;
  k.legend_position = "below";
  k.xtics = 1;
  k.xmin = 0.5;
  k.xmax = K + 0.5;
  for (int m : {kOurs, kSscape})
    for (int q = 0; q < 3; ++q) {
      PlotSeries s;
      s.title = std::string(kMethodTitle[m]) + ": " + kMeasure[q];
      for (size_t i = 0; i < curve[m].size(); ++i)
        if (!std::isnan(curve[m][i][size_t(q)])) {
          s.x.push_back(double(i + 1));
          s.y.push_back(std::abs(curve[m][i][size_t(q)]));
        }
      if (!s.x.empty()) k.series.push_back(s);
    }
  if (!k.series.empty()) c.plot(k, "e2_postures_curve");
  c.progress("plots", 3, 3);
  return c.finish();
}

// ---------------------------------------------------------------------------------------------
// E3: synthetic motion with noise (paper §6.2, "Synthetic motion sequences").

EvalResult run_e3(const BodyFactory& factory, const EvalOptions& options) {
  Context c(Experiment::kE3, factory, options);
  const Trained t = c.train(all_subjects(c.sizes), "all");
  const int N = c.sizes.frames;
  // A held-out bare subject (the paper's is minimally dressed) squatting: standing, squatting,
  // standing, symmetric about the middle frame.
  ScanSetOptions so =
      scan_options(c, c.out / "data" / "e3" / "clean", c.options.seeds.e3, t.ours.topology);
  so.progress = [&](int d, int n) { c.progress("scans", d, n); };
  generate_sequence(factory, Motion::kSquat, N, so);
  const ScanSetFiles set = read_scan_set(so.out);
  const std::vector<Mesh> clean = read_meshes(set.scans);

  // The paper's corruptions (§6.2): Gaussian noise, outliers (1/50 of the vertices along the
  // normal by U[0, 4r]), holes. The Gaussian σ: the paper's "variance of 5 % of the bounding
  // ball radius" is not a length; σ = 0.5 % of R (≈ 5 mm on an adult, R ≈ 1 m), the level the
  // project's docs use (docs/DATABASE.md), keeps the scan a recognisable body at 1 cm voxels.
  struct Condition {
    const char* name;
    const char* title;
    NoiseOptions noise;
  };
  std::vector<Condition> conditions(4);
  conditions[0] = {"clean", "no noise", {}};
  conditions[1] = {"gaussian", "Gaussian noise", {}};
  conditions[1].noise.gaussian = 0.005;
  conditions[2] = {"outliers", "outliers", {}};
  conditions[2].noise.outliers = 0.02;
  conditions[3] = {"holes", "holes", {}};
  conditions[3].noise.holes = 5;
  json cj = json::array();
  std::ostringstream csv;
  csv << "method,condition,frame,mean_dist_to_clean_mm,sd_dist_to_clean_mm,"
         "mean_truth_error_mm,landmark_error_mm,fitted_landmark_error_mm,status\n";
  // [method][condition][frame]
  std::vector<std::vector<std::vector<double>>> mean(2), sd(2), truth(2);
  json per_method;
  for (size_t ci = 0; ci < conditions.size(); ++ci) {
    const Condition& cond = conditions[ci];
    std::vector<Mesh> scans;
    std::vector<std::string> files;
    json noise_info = json::array();
    for (int i = 0; i < N; ++i) {
      if (ci == 0) {
        scans.push_back(clean[size_t(i)]);
        files.push_back(set.scans[size_t(i)].string());
        continue;
      }
      NoiseOptions no = cond.noise;
      no.seed = c.options.seeds.noise + 1000 * ci + std::uint64_t(i);
      NoiseResult nr = add_noise(clean[size_t(i)], no);
      const fs::path f = c.out / "data" / "e3" / cond.name / frame_name(i, ".ply");
      write_mesh(f, nr.mesh);
      files.push_back(f.string());
      noise_info.push_back(nr.summary());
      scans.push_back(std::move(nr.mesh));
      c.progress(std::string("noise: ") + cond.name, i + 1, N);
    }
    cj.push_back({{"name", cond.name},
                  {"spec", noise_spec(cond.noise)},
                  {"seeds", ci == 0 ? json(nullptr) : json(c.options.seeds.noise + 1000 * ci)},
                  {"frames", noise_info}});
    for (int m : {kOurs, kSscape}) {
      c.progress(std::string("fit ") + kMethod[m] + ": " + cond.name, 0, 1);
      const FitOutcome f = c.fit(m, t, FitMode::kSequence, scans, {set.landmarks[0]},
                                 std::string("e3_") + cond.name, files);
      std::vector<double> fm(size_t(N), nan()), fs(size_t(N), nan()), ft(size_t(N), nan());
      // Landmark tracking (issue 5: within 3 cm of the truth on average): the step-1 landmarks
      // and the fitted T_i's landmark vertices, mean over the 14, per tracked frame.
      std::vector<double> lp(size_t(N), nan()), lf(size_t(N), nan());
      std::vector<double> pooled;
      int failed = 0;
      if (f.ok) {
        for (const FrameFit& fr : f.run.frames) {
          if (!fr.ok) {
            ++failed;
            continue;
          }
          const auto d = to_surface_mm(fr.body, clean[size_t(fr.index)]);
          const SampleStats st = sample_stats(d);
          fm[size_t(fr.index)] = st.mean;
          fs[size_t(fr.index)] = st.sd;
          ft[size_t(fr.index)] =
              sample_stats(to_truth_mm(fr.body, read_mesh(set.truth_bodies[size_t(fr.index)]).V))
                  .mean;
          const LandmarkPositions& truth_lm = set.landmarks[size_t(fr.index)];
          if (fr.index > 0) {
            lp[size_t(fr.index)] = 1000 * (fr.landmarks - truth_lm).rowwise().norm().mean();
            lf[size_t(fr.index)] = 1000 * (fr.fitted_landmarks - truth_lm).rowwise().norm().mean();
          }
          append(pooled, d);
        }
      } else {
        failed = N;
      }
      for (int i = 0; i < N; ++i)
        csv << kMethod[m] << ',' << cond.name << ',' << i + 1 << ',' << fmt(fm[size_t(i)]) << ','
            << fmt(fs[size_t(i)]) << ',' << fmt(ft[size_t(i)]) << ',' << fmt(lp[size_t(i)]) << ','
            << fmt(lf[size_t(i)]) << ',' << (std::isnan(fm[size_t(i)]) ? "failed" : "ok") << "\n";
      const std::vector<double> drift = drift_pairs(fm);
      auto finite_only = [](const std::vector<double>& v) {
        std::vector<double> out;
        for (double x : v)
          if (!std::isnan(x)) out.push_back(x);
        return out;
      };
      const std::vector<double> truth_ok = finite_only(ft);
      per_method[kMethod[m]][cond.name] = {
          {"distance_to_clean_mm", to_json(sample_stats(pooled))},
          {"truth_error_mm_per_frame_mean", to_json(sample_stats(truth_ok))},
          {"truth_error_drift_mm", to_json(sample_stats(drift_pairs(ft)))},
          {"landmark_error_mm", to_json(sample_stats(finite_only(lp)))},
          {"fitted_landmark_error_mm", to_json(sample_stats(finite_only(lf)))},
          {"drift_mm", to_json(sample_stats(drift))},
          {"frames_failed", failed},
          {"seconds", f.seconds}};
      mean[size_t(m)].push_back(fm);
      sd[size_t(m)].push_back(fs);
      truth[size_t(m)].push_back(ft);
    }
  }
  c.write_csv("e3_frames.csv", csv.str());
  c.metrics["conditions"] = cj;
  c.metrics["per_method"] = per_method;
  c.metrics["subject"] = {{"seed", c.options.seeds.e3}, {"clothes", json::array()}};
  c.metrics["protocol"] =
      "a held-out bare subject's " + std::to_string(N) +
      "-frame squat (symmetric about the middle frame) scanned, and corrupted by Gaussian noise, "
      "outliers or holes; both methods track it (landmarks given on frame 1 only); per frame "
      "the distance of every result vertex to the closest point of the uncorrupted scan; drift "
      "= |err(i) − err(N+1−i)| of the per-frame mean errors";
  json head;
  for (int m : {kOurs, kSscape})
    for (const Condition& cond : conditions) {
      head[std::string(kMethod[m]) + "_" + cond.name + "_mean_mm"] =
          per_method[kMethod[m]][cond.name]["distance_to_clean_mm"]["mean"];
      head[std::string(kMethod[m]) + "_" + cond.name + "_max_drift_mm"] =
          per_method[kMethod[m]][cond.name]["drift_mm"]["max"];
    }
  c.metrics["headline"] = head;
  for (int m : {kOurs, kSscape}) {
    c.progress("plots", m, 2);
    Plot p;
    p.title = std::string("E3 squat, ") + kMethodTitle[m] + ": distance to the uncorrupted scan";
    p.xlabel = "frame";
    p.ylabel = "distance, mean ± sd (mm)";
    p.legend_position = "below";
    p.xtics = N > 15 ? 5 : 1;
    p.xmin = 0.5;
    p.xmax = N + 0.5;
    for (size_t ci = 0; ci < conditions.size(); ++ci) {
      PlotSeries s;
      s.title = conditions[ci].title;
      for (int i = 0; i < N; ++i)
        if (!std::isnan(mean[size_t(m)][ci][size_t(i)])) {
          // Conditions side by side: a small x offset keeps the error bars apart.
          s.x.push_back(i + 1 + (double(ci) - 1.5) * 0.06);
          s.y.push_back(mean[size_t(m)][ci][size_t(i)]);
          s.error.push_back(sd[size_t(m)][ci][size_t(i)]);
        }
      if (!s.x.empty()) p.series.push_back(s);
    }
    if (!p.series.empty()) c.plot(p, std::string("e3_") + kMethod[m] + "_per_frame");
  }
  c.progress("plots", 2, 2);
  return c.finish();
}

// ---------------------------------------------------------------------------------------------
// E4: dressed motion (DESIGN §11, beyond the paper).

EvalResult run_e4(const BodyFactory& factory, const EvalOptions& options) {
  Context c(Experiment::kE4, factory, options);
  const Trained t = c.train(all_subjects(c.sizes), "all");
  const int N = c.sizes.frames;
  const Motion motions[3] = {Motion::kWalk, Motion::kKick, Motion::kDance};
  std::ostringstream csv, mcsv;
  csv << "method,motion,frame,truth_error_mean_mm,truth_error_sd_mm,inside_percent,"
         "mean_dist_to_scan_mm,status\n";
  mcsv << "method,motion,height_err_mm,waist_err_mm,chest_err_mm,hip_err_mm\n";
  std::vector<double> merr[2][4];
  std::vector<double> truth_all[2], inside_all[2];
  // [method][motion] per-frame series
  std::vector<double> te[2][3], in[2][3];
  json per_method, subjects = json::array();
  for (int mi = 0; mi < 3; ++mi) {
    const std::string motion = to_string(motions[mi]);
    const std::uint64_t seed = c.options.seeds.e4 + std::uint64_t(mi);
    const ShapeParameters person = sample_population(1, seed, factory.model())[0];
    const bool male = person.macro.gender >= 0.5;
    ScanSetOptions so = scan_options(c, c.out / "data" / "e4" / motion, seed, t.ours.topology);
    so.shape = person;
    so.clothes = {casual_clothes(male, mi + 1), "shoes03"};
    so.progress = [&](int d, int n) { c.progress("scans: " + motion, d, n); };
    generate_sequence(factory, motions[mi], N, so);
    const ScanSetFiles set = read_scan_set(so.out);
    const std::vector<Mesh> scans = read_meshes(set.scans);
    const Measurements truth = truth_in_topology(factory, person, t);
    subjects.push_back({{"motion", motion},
                        {"seed", seed},
                        {"male", male},
                        {"clothes", so.clothes},
                        {"truth_mm", measurements_mm(truth)},
                        {"truth_hm08_mm", measurements_mm(set.truth)}});
    for (int m : {kOurs, kSscape}) {
      c.progress(std::string("fit ") + kMethod[m] + ": " + motion, 0, 1);
      const FitOutcome f = c.fit(m, t, FitMode::kSequence, scans, {set.landmarks[0]},
                                 "e4_" + motion, strings(set.scans));
      te[m][mi].assign(size_t(N), nan());
      in[m][mi].assign(size_t(N), nan());
      std::vector<double> sdv(size_t(N), nan()), dv(size_t(N), nan());
      if (f.ok) {
        for (const FrameFit& fr : f.run.frames) {
          if (!fr.ok) continue;
          const size_t i = size_t(fr.index);
          const SampleStats st =
              sample_stats(to_truth_mm(fr.body, read_mesh(set.truth_bodies[i]).V));
          te[m][mi][i] = st.mean;
          sdv[i] = st.sd;
          in[m][mi][i] = 100.0 * fraction_inside(fr.body, scans[i], c.options.inside_tolerance);
          dv[i] = sample_stats(to_surface_mm(fr.body, scans[i])).mean;
          truth_all[m].push_back(st.mean);
          inside_all[m].push_back(in[m][mi][i]);
        }
        const auto e = measurement_errors_mm(f.run.shape.measurements, truth);
        mcsv << kMethod[m] << ',' << motion;
        for (int q = 0; q < 4; ++q) {
          merr[m][q].push_back(e[size_t(q)]);
          mcsv << ',' << fmt(e[size_t(q)]);
        }
        mcsv << "\n";
        per_method[kMethod[m]][motion]["measurement_error_mm"] = {
            {"height", e[0]}, {"waist", e[1]}, {"chest", e[2]}, {"hip", e[3]}};
      }
      for (int i = 0; i < N; ++i)
        csv << kMethod[m] << ',' << motion << ',' << i + 1 << ',' << fmt(te[m][mi][size_t(i)])
            << ',' << fmt(sdv[size_t(i)]) << ',' << fmt(in[m][mi][size_t(i)]) << ','
            << fmt(dv[size_t(i)]) << ',' << (std::isnan(te[m][mi][size_t(i)]) ? "failed" : "ok")
            << "\n";
      std::vector<double> ok_te, ok_in;
      for (int i = 0; i < N; ++i)
        if (!std::isnan(te[m][mi][size_t(i)])) {
          ok_te.push_back(te[m][mi][size_t(i)]);
          ok_in.push_back(in[m][mi][size_t(i)]);
        }
      per_method[kMethod[m]][motion]["truth_error_mm_per_frame_mean"] =
          to_json(sample_stats(ok_te));
      per_method[kMethod[m]][motion]["inside_percent"] = to_json(sample_stats(ok_in));
      per_method[kMethod[m]][motion]["seconds"] = f.seconds;
    }
  }
  for (int m : {kOurs, kSscape}) {
    per_method[kMethod[m]]["all"]["truth_error_mm_per_frame_mean"] =
        to_json(sample_stats(truth_all[m]));
    per_method[kMethod[m]]["all"]["inside_percent"] = to_json(sample_stats(inside_all[m]));
    for (int q = 0; q < 4; ++q)
      per_method[kMethod[m]]["all"]["measurement_error_mm"][kMeasure[q]] =
          to_json(sample_stats(merr[m][q]));
  }
  c.write_csv("e4_frames.csv", csv.str());
  c.write_csv("e4_measurements.csv", mcsv.str());
  c.metrics["per_method"] = per_method;
  c.metrics["subjects"] = subjects;
  c.metrics["protocol"] =
      "held-out dressed subjects walking, kicking, dancing (" + std::to_string(N) +
      " frames each), tracked by both methods with landmarks given on frame 1 only; per frame "
      "the mean distance of each result vertex to its ground-truth vertex and the share of "
      "result vertices inside the scan (signed distance ≤ inside_tolerance_m); measurement "
      "errors (estimate − truth) of the one shape estimate per sequence";
  c.metrics["headline"] = {{"ours_truth_error_mm", sample_stats(truth_all[0]).mean},
                           {"sscape_truth_error_mm", sample_stats(truth_all[1]).mean},
                           {"ours_inside_percent", sample_stats(inside_all[0]).mean},
                           {"sscape_inside_percent", sample_stats(inside_all[1]).mean}};
  c.progress("plots", 0, 3);
  auto per_frame_plot = [&](const std::string& name, const std::string& title,
                            const std::string& ylabel, std::vector<double>(&v)[2][3]) {
    Plot p;
    p.title = title;
    p.xlabel = "frame";
    p.ylabel = ylabel;
    p.points = true;
    p.legend_position = "below";
    p.xtics = N > 15 ? 5 : 1;
    for (int m : {kOurs, kSscape})
      for (int mi = 0; mi < 3; ++mi) {
        PlotSeries s;
        s.title = std::string(kMethodTitle[m]) + ", " + to_string(motions[mi]);
        for (int i = 0; i < N; ++i)
          if (!std::isnan(v[m][mi][size_t(i)])) {
            s.x.push_back(i + 1);
            s.y.push_back(v[m][mi][size_t(i)]);
          }
        if (!s.x.empty()) p.series.push_back(s);
      }
    if (!p.series.empty()) c.plot(p, name);
  };
  per_frame_plot("e4_truth_error", "E4 dressed motion: error of the estimated body",
                 "mean distance to the ground-truth vertex (mm)", te);
  c.progress("plots", 1, 3);
  per_frame_plot("e4_inside", "E4 dressed motion: estimated body inside the scan",
                 "vertices inside the scan (%)", in);
  c.progress("plots", 2, 3);
  Plot b;
  b.title = "E4 measurement errors (estimate − truth), mean ± sd over the motions";
  b.xlabel = "measurement";
  b.ylabel = "error (mm)";
  b.categories = {"height", "waist", "chest", "hip"};
  b.legend_position = "below";
  for (int m : {kOurs, kSscape}) {
    PlotSeries s;
    s.title = kMethodTitle[m];
    for (int q = 0; q < 4; ++q) {
      const SampleStats st = sample_stats(merr[m][q]);
      s.y.push_back(st.mean);
      s.error.push_back(st.sd);
    }
    b.series.push_back(s);
  }
  c.plot(b, "e4_measurements");
  c.progress("plots", 3, 3);
  return c.finish();
}

EvalResult run_experiment(Experiment e, const BodyFactory& factory, const EvalOptions& options) {
  switch (e) {
    case Experiment::kE1:
      return run_e1(factory, options);
    case Experiment::kE2:
      return run_e2(factory, options);
    case Experiment::kE3:
      return run_e3(factory, options);
    case Experiment::kE4:
      return run_e4(factory, options);
    case Experiment::kBudget:
      return run_budget(factory, options);
  }
  throw InvalidInput("eval: unknown experiment");
}

}  // namespace bodyshape
