// The evaluation protocols E1 (minimal clothing) and E2 (dressed static scans); eval.h.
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
#include "bodyshape/synth/database.h"
#include "bodyshape/synth/noise.h"
#include "bodyshape/synth/population.h"
#include "bodyshape/synth/scan_set.h"
#include "bodyshape/synth/scanner.h"
#include "bodyshape/synth/subject.h"
#include "bodyshape/train/train.h"
#include "context.h"

namespace bodyshape {

using namespace eval_internal;

// ---------------------------------------------------------------------------------------------
// E1: minimal clothing (paper §6.1, "Subjects in minimal tight clothing").

EvalResult run_e1(const BodyFactory& factory, const EvalOptions& options) {
  Context c(Experiment::kE1, factory, options);
  c.fit_ours.clothing = Clothing::kMinimal;  // E1's meshes are the bare database bodies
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
  b.legend = LegendPosition::kBelow;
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
  k.legend = LegendPosition::kBelow;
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

}  // namespace bodyshape
