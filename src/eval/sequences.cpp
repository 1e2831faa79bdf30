// The evaluation protocols E3 (noisy squat) and E4 (dressed motion); eval.h.
#include "bodyshape/eval/eval.h"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <iomanip>
#include <iterator>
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
      std::vector<double> fm(size_t(N), nan()), fs(size_t(N), nan());
      // The body and the landmark tracking against the truth (the step-1 landmarks and the
      // fitted T_i's landmark vertices, mean over the 14, per tracked frame), mm.
      TruthErrors te;
      if (f.ok) te = truth_errors(f.run, set);
      auto mm = [&](const std::vector<double>& v) {
        std::vector<double> out(size_t(N), nan());
        for (size_t i = 0; i < v.size(); ++i) out[i] = 1000 * v[i];
        return out;
      };
      const std::vector<double> ft = mm(te.body), lp = mm(te.landmarks),
                                lf = mm(te.fitted_landmarks);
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
      const std::vector<double> truth_ok = finite_entries(ft);
      per_method[kMethod[m]][cond.name] = {
          {"distance_to_clean_mm", to_json(sample_stats(pooled))},
          {"truth_error_mm_per_frame_mean", to_json(sample_stats(truth_ok))},
          {"truth_error_drift_mm", to_json(sample_stats(drift_pairs(ft)))},
          {"landmark_error_mm", to_json(sample_stats(finite_entries(lp)))},
          {"fitted_landmark_error_mm", to_json(sample_stats(finite_entries(lf)))},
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
    p.legend = LegendPosition::kBelow;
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

// The tracked landmarks of a sequence (frames 2..N) against the true ones: per frame the mean
// over the 14, and the worst single landmark.
struct TrackedLandmarks {
  std::vector<double> mean;
  double worst = 0;
  std::string where;
  int frames_over = 0;  // frames with a landmark more than 30 mm off

  void add(const LandmarkPositions& estimate, const LandmarkPositions& truth, int frame) {
    const Eigen::VectorXd d = (estimate - truth).rowwise().norm() * 1000;
    Eigen::Index k = 0;
    const double dmax = d.maxCoeff(&k);
    mean.push_back(d.mean());
    frames_over += dmax > 30;
    if (dmax > worst) {
      worst = dmax;
      where = std::string(kLandmarkNames[size_t(k)]) + ", frame " + std::to_string(frame + 1);
    }
  }
  json to_json_value() const {
    return {{"per_frame_mean", to_json(sample_stats(mean))},
            {"worst", worst},
            {"worst_at", where},
            {"frames_over_30_mm", frames_over}};
  }
};

// E4's sequences: three motions in casual suits, and a dance in a dress (a skirt that swings
// away from the legs, the hardest case for "the body lies under the clothes").
struct E4Sequence {
  const char* name;
  Motion motion;
  bool dress;  ///< female_elegantsuit01 on a female subject; else a casual suit
};
constexpr E4Sequence kE4Sequences[] = {{"walk", Motion::kWalk, false},
                                       {"kick", Motion::kKick, false},
                                       {"dance", Motion::kDance, false},
                                       {"dress", Motion::kDance, true}};
constexpr int kNumE4 = int(std::size(kE4Sequences));

EvalResult run_e4(const BodyFactory& factory, const EvalOptions& options) {
  Context c(Experiment::kE4, factory, options);
  const Trained t = c.train(all_subjects(c.sizes), "all");
  const std::vector<BodyPart> parts = body_parts(t.ours.rigged);
  const int N = c.sizes.frames;
  std::ostringstream csv, mcsv, pcsv;
  csv << "method,sequence,frame,truth_error_mean_mm,truth_error_sd_mm,inside_percent,"
         "mean_dist_to_scan_mm,status\n";
  mcsv << "method,sequence,height_err_mm,waist_err_mm,chest_err_mm,hip_err_mm\n";
  pcsv << "method,sequence,part,outside_percent\n";
  std::vector<double> merr[2][4];
  std::vector<double> truth_all[2], inside_all[2];
  // [method][sequence] per-frame series
  std::vector<double> te[2][kNumE4], in[2][kNumE4];
  json per_method, subjects = json::array();
  for (int mi = 0; mi < kNumE4; ++mi) {
    const E4Sequence& sq = kE4Sequences[mi];
    const std::string name = sq.name;
    const std::uint64_t seed = c.options.seeds.e4 + std::uint64_t(mi);
    // The dress needs a woman: the first female of the seed's draws.
    ShapeParameters person = sample_population(1, seed, factory.model())[0];
    for (std::uint64_t k = 1; sq.dress && person.macro.gender >= 0.5; ++k)
      person = sample_population(1, seed + 1000 * k, factory.model())[0];
    const bool male = person.macro.gender >= 0.5;
    ScanSetOptions so = scan_options(c, c.out / "data" / "e4" / name, seed, t.ours.topology);
    so.shape = person;
    so.clothes = {sq.dress ? "female_elegantsuit01" : casual_clothes(male, mi + 1), "shoes03"};
    so.progress = [&](int d, int n) { c.progress("scans: " + name, d, n); };
    generate_sequence(factory, sq.motion, N, so);
    const ScanSetFiles set = read_scan_set(so.out);
    const std::vector<Mesh> scans = read_meshes(set.scans);
    const Measurements truth = truth_in_topology(factory, person, t);
    subjects.push_back({{"sequence", name},
                        {"motion", to_string(sq.motion)},
                        {"seed", seed},
                        {"male", male},
                        {"clothes", so.clothes},
                        {"truth_mm", measurements_mm(truth)},
                        {"truth_hm08_mm", measurements_mm(set.truth)}});
    for (int m : {kOurs, kSscape}) {
      c.progress(std::string("fit ") + kMethod[m] + ": " + name, 0, 1);
      const FitOutcome f = c.fit(m, t, FitMode::kSequence, scans, {set.landmarks[0]}, "e4_" + name,
                                 strings(set.scans));
      te[m][mi].assign(size_t(N), nan());
      in[m][mi].assign(size_t(N), nan());
      std::vector<double> sdv(size_t(N), nan()), dv(size_t(N), nan());
      // Per body part: result vertices more than the tolerance outside the scan, all frames.
      std::array<double, kNumBodyParts> outside{}, counted{};
      // Step 1's landmarks, and the landmark vertices of the fitted T_i (on the scan).
      TrackedLandmarks predicted, fitted;
      if (f.ok) {
        for (const FrameFit& fr : f.run.frames) {
          if (!fr.ok) continue;
          const size_t i = size_t(fr.index);
          const SampleStats st =
              sample_stats(to_truth_mm(fr.body, read_mesh(set.truth_bodies[i]).V));
          te[m][mi][i] = st.mean;
          sdv[i] = st.sd;
          if (!fr.landmarks_given) {
            predicted.add(fr.landmarks, set.landmarks[i], int(i));
            fitted.add(fr.fitted_landmarks, set.landmarks[i], int(i));
          }
          const Eigen::VectorXd sd = signed_distances(fr.body, scans[i]);
          int inside = 0;
          for (Eigen::Index v = 0; v < sd.size(); ++v) {
            const bool out = sd(v) > c.options.inside_tolerance;
            inside += !out;
            const size_t q = size_t(parts[size_t(v)]);
            outside[q] += out;
            counted[q] += 1;
          }
          in[m][mi][i] = 100.0 * inside / double(sd.size());
          dv[i] = sample_stats(to_surface_mm(fr.body, scans[i])).mean;
          truth_all[m].push_back(st.mean);
          inside_all[m].push_back(in[m][mi][i]);
        }
        const auto e = measurement_errors_mm(f.run.shape.measurements, truth);
        mcsv << kMethod[m] << ',' << name;
        for (int q = 0; q < 4; ++q) {
          merr[m][q].push_back(e[size_t(q)]);
          mcsv << ',' << fmt(e[size_t(q)]);
        }
        mcsv << "\n";
        per_method[kMethod[m]][name]["measurement_error_mm"] = {
            {"height", e[0]}, {"waist", e[1]}, {"chest", e[2]}, {"hip", e[3]}};
        for (int q = 0; q < kNumBodyParts; ++q) {
          const double pct =
              counted[size_t(q)] > 0 ? 100.0 * outside[size_t(q)] / counted[size_t(q)] : nan();
          per_method[kMethod[m]][name]["outside_percent_by_part"]
                    [std::string(kBodyPartNames[size_t(q)])] = pct;
          pcsv << kMethod[m] << ',' << name << ',' << kBodyPartNames[size_t(q)] << ',' << fmt(pct)
               << "\n";
        }
      }
      for (int i = 0; i < N; ++i)
        csv << kMethod[m] << ',' << name << ',' << i + 1 << ',' << fmt(te[m][mi][size_t(i)]) << ','
            << fmt(sdv[size_t(i)]) << ',' << fmt(in[m][mi][size_t(i)]) << ',' << fmt(dv[size_t(i)])
            << ',' << (std::isnan(te[m][mi][size_t(i)]) ? "failed" : "ok") << "\n";
      std::vector<double> ok_te, ok_in;
      for (int i = 0; i < N; ++i)
        if (!std::isnan(te[m][mi][size_t(i)])) {
          ok_te.push_back(te[m][mi][size_t(i)]);
          ok_in.push_back(in[m][mi][size_t(i)]);
        }
      per_method[kMethod[m]][name]["truth_error_mm_per_frame_mean"] = to_json(sample_stats(ok_te));
      per_method[kMethod[m]][name]["inside_percent"] = to_json(sample_stats(ok_in));
      per_method[kMethod[m]][name]["seconds"] = f.seconds;
      per_method[kMethod[m]][name]["landmark_error_mm"] = predicted.to_json_value();
      per_method[kMethod[m]][name]["fitted_landmark_error_mm"] = fitted.to_json_value();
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
  c.write_csv("e4_outside_by_part.csv", pcsv.str());
  c.metrics["per_method"] = per_method;
  c.metrics["subjects"] = subjects;
  c.metrics["protocol"] =
      "held-out dressed subjects walking, kicking, dancing in casual suits and dancing in a "
      "dress (" +
      std::to_string(N) +
      " frames each), tracked by both methods with landmarks given on frame 1 only; per frame "
      "the mean distance of each result vertex to its ground-truth vertex and the share of "
      "result vertices inside the scan (signed distance ≤ inside_tolerance_m), per body part "
      "the share outside over all frames; the distance to the true landmarks of step 1's "
      "landmarks and of the fitted body's (frames 2..N; per frame the mean over the 14, and "
      "the worst single one); measurement errors "
      "(estimate − truth) of the one shape estimate per sequence";
  c.metrics["headline"] = {{"ours_truth_error_mm", sample_stats(truth_all[0]).mean},
                           {"sscape_truth_error_mm", sample_stats(truth_all[1]).mean},
                           {"ours_inside_percent", sample_stats(inside_all[0]).mean},
                           {"sscape_inside_percent", sample_stats(inside_all[1]).mean}};
  c.progress("plots", 0, 3);
  auto per_frame_plot = [&](const std::string& name, const std::string& title,
                            const std::string& ylabel, std::vector<double>(&v)[2][kNumE4]) {
    Plot p;
    p.title = title;
    p.xlabel = "frame";
    p.ylabel = ylabel;
    p.points = true;
    p.legend = LegendPosition::kBelow;
    p.xtics = N > 15 ? 5 : 1;
    for (int m : {kOurs, kSscape})
      for (int mi = 0; mi < kNumE4; ++mi) {
        PlotSeries s;
        s.title = std::string(kMethodTitle[m]) + ", " + kE4Sequences[mi].name;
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
  b.legend = LegendPosition::kBelow;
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

}  // namespace bodyshape
