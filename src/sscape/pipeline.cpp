#include "bodyshape/sscape/pipeline.h"

#include <chrono>
#include <limits>

#include "bodyshape/core/clock.h"
#include "bodyshape/core/error.h"
#include "bodyshape/fit/scan_index.h"
#include "bodyshape/geodesic/fast_marching.h"
#include "bodyshape/geodesic/sampling.h"

namespace bodyshape {
FitRun fit_sscape_scans(const SscapeModelFile& model, const std::vector<Mesh>& scans,
                        const std::vector<LandmarkPositions>& given,
                        const SscapeScansOptions& options) {
  const int n = static_cast<int>(scans.size());
  if (n == 0) throw InvalidInput("S-SCAPE fit: no scans");
  const bool postures = options.mode == FitMode::kPostures;
  if (postures && static_cast<int>(given.size()) != n)
    throw InvalidInput("S-SCAPE fit: postures mode needs one landmark set per scan, got " +
                       std::to_string(given.size()) + " for " + std::to_string(n));
  if (given.empty()) throw InvalidInput("S-SCAPE fit: no landmarks given for the first frame");
  auto report = [&](const std::string& stage, int done, int total) {
    if (options.progress) options.progress(stage, done, total);
  };
  std::vector<ScanIndex> trees;
  trees.reserve(size_t(n));
  for (const Mesh& s : scans) trees.emplace_back(s);

  FitRun run;
  run.frames.resize(size_t(n));
  std::vector<LandmarkPositions> landmarks(static_cast<size_t>(n));
  for (int i = 0; i < n; ++i) {
    FrameFit& f = run.frames[size_t(i)];
    f.index = i;
    if (postures || i == 0) {
      f.landmarks_given = true;
      f.landmarks = snap_landmarks(given[size_t(i)], trees[size_t(i)], "frame " + std::to_string(i),
                                   options.snap, &f.landmark_snap);
      landmarks[size_t(i)] = f.landmarks;
    }
  }
  // Sequence: each later frame's landmarks from the previous frame's body, fitted alone.
  if (!postures) {
    LandmarkSnapOptions anywhere;
    anywhere.max_distance = std::numeric_limits<double>::infinity();
    SscapeFitOptions single = options.fit;
    single.progress = nullptr;
    for (int i = 1; i < n; ++i) {
      report("track", i, n - 1);
      const auto t0 = Clock::now();
      const SscapeFitResult prev =
          fit_sscape(model.sscape, std::vector<Mesh>{scans[size_t(i - 1)]},
                     std::vector<LandmarkPositions>{landmarks[size_t(i - 1)]}, single);
      LandmarkPositions lm;
      for (int k = 0; k < kNumLandmarks; ++k)
        lm.row(k) = prev.posed[0].row(model.sscape.rigged.landmark_vertex[size_t(k)]);
      FrameFit& f = run.frames[size_t(i)];
      f.landmarks = landmarks[size_t(i)] =
          snap_landmarks(lm, trees[size_t(i)], "frame " + std::to_string(i), anywhere);
      f.seconds.landmarks = seconds_since(t0);
    }
  }

  SscapeFitOptions fo = options.fit;
  fo.progress = [&](int a, double mean) {
    if (options.fit.progress) options.fit.progress(a, mean);
    report("fit", a + 1, options.fit.max_alternations);
  };
  const SscapeFitResult r = fit_sscape(model.sscape, scans, landmarks, fo);
  const bool ok = r.status != SolverStatus::kFailed;
  const std::string summary = r.summary();
  for (int i = 0; i < n; ++i) {
    FrameFit& f = run.frames[size_t(i)];
    f.ok = ok;
    f.posture = r.postures[size_t(i)];
    f.fitted = f.body = r.posed[size_t(i)];
    f.seconds.shape = r.seconds / n;
    f.posture_summary = "S-SCAPE: " + summary;
    f.shape_summary = "S-SCAPE: joint fit of " + std::to_string(n) + " frame(s)";
    if (!ok) {
      f.failure = "S-SCAPE fit failed: " + summary;
      ++run.failed;
      continue;
    }
    distance_to_scan(f.body, trees[size_t(i)], f.mean_distance, f.p95_distance);
    f.fitted_landmarks =
        landmarks_on_scan(f.body, model.sscape.rigged.landmark_vertex, trees[size_t(i)]);
    run.shape.frames.push_back(i);
  }
  ShapeEstimate& est = run.shape;
  est.z = est.mean = r.coefficients;
  est.bounded = r.coefficients_at_bound > 0;
  est.body_standard = r.body_standard;
  est.skeleton = r.skeleton;
  est.measurements = measure_standard_posture(r.body_standard, model.measurement);
  {
    FastMarching fm(r.body_standard, model.sscape.rigged.F);
    AverageGeodesicOptions go;
    go.num_sources = options.scale_sources;
    est.scale = est.scale_of_z = average_geodesic_distance(fm, go).mean;
  }
  est.seconds = r.seconds;
  return run;
}

}  // namespace bodyshape
