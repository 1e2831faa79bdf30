#include "bodyshape/eval/eval.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <iomanip>
#include <limits>
#include <optional>
#include <sstream>

#include "bodyshape/core/enum_names.h"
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

constexpr EnumNames<Experiment, 5> kExperimentNames{{{Experiment::kE1, "E1"},
                                                     {Experiment::kE2, "E2"},
                                                     {Experiment::kE3, "E3"},
                                                     {Experiment::kE4, "E4"},
                                                     {Experiment::kBudget, "budget"}}};

Experiment parse_experiment(const std::string& name) {
  return parse_enum(kExperimentNames, name, "experiment");
}

const char* to_string(Experiment e) {
  return enum_name(kExperimentNames, e);
}

EvalSizes default_sizes(Experiment e, bool quick) {
  EvalSizes s;
  // One training database for every protocol (so trained models are shared): the paper's
  // size, 114 subjects (its MPI database) × 4 postures, trained in about 2 minutes at proxy
  // resolution; the shape space's own representation error shrinks with the training population
  // and a small one's components follow the clothes. Quick: 8 × 2, the smallest that leaves the
  // posture-invariant space and the S-SCAPE PCA more than one component each.
  s.database_subjects = quick ? 8 : 114;
  s.database_postures = quick ? 2 : 4;
  s.canonical_landmarks = LandmarkModelOptions{}.canonical_landmarks;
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

std::vector<double> finite_entries(const std::vector<double>& e) {
  std::vector<double> out;
  for (double x : e)
    if (!std::isnan(x)) out.push_back(x);
  return out;
}

double finite_mean(const std::vector<double>& e) {
  const std::vector<double> f = finite_entries(e);
  if (f.empty()) return std::nan("");
  double sum = 0;
  for (double x : f) sum += x;
  return sum / static_cast<double>(f.size());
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

TruthErrors truth_errors(const FitRun& run, const ScanSetFiles& set) {
  const size_t n = set.scans.size();
  TruthErrors e;
  e.body.assign(n, std::nan(""));
  e.landmarks = e.fitted_landmarks = e.body;
  if (set.truth_bodies.size() != n || set.landmarks.size() != n)
    throw InvalidInput("truth_errors: the scan set " + set.dir.string() +
                       " has not one true body and landmark set per scan");
  for (const FrameFit& f : run.frames) {
    if (f.index < 0 || size_t(f.index) >= n)
      throw InvalidInput("truth_errors: frame " + std::to_string(f.index) + " is not one of the " +
                         std::to_string(n) + " scans of " + set.dir.string());
    if (!f.ok) continue;
    const size_t i = size_t(f.index);
    const Vertices truth = read_mesh(set.truth_bodies[i]).V;
    if (truth.rows() != f.body.rows())
      throw InvalidInput("truth_errors: the body of frame " + std::to_string(i) + " has " +
                         std::to_string(f.body.rows()) + " vertices, its truth " +
                         set.truth_bodies[i].string() + " " + std::to_string(truth.rows()));
    e.body[i] = (f.body - truth).rowwise().norm().mean();
    if (f.landmarks_given) continue;
    e.landmarks[i] = (f.landmarks - set.landmarks[i]).rowwise().norm().mean();
    e.fitted_landmarks[i] = (f.fitted_landmarks - set.landmarks[i]).rowwise().norm().mean();
  }
  return e;
}

}  // namespace bodyshape
