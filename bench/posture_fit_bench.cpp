// Posture fitting (paper §5.2) on the MakeHuman body at full template resolution (13380
// vertices): E_lnd, one fixed-correspondence solve over all vertices, and E_nn (ICP) against a
// posed copy of the body, each for both solvers on the same problem (argument: 0 = L-BFGS, the
// paper's solver, 1 = LM on accumulated normal equations), plus the nearest-neighbour step of
// E_nn alone and the normal equations of one solver iteration.
//
// Wall time (UseRealTime) and process CPU time over all threads (MeasureProcessCPUTime) are
// reported; counters give iterations and, for E_nn, the per-stage split.
#include <benchmark/benchmark.h>

#include <numeric>

#include "../tests/fit/fit_fixtures.h"
#include "bodyshape/fit/posture_fit.h"

namespace bodyshape {
namespace {

SolverKind solver_of(int64_t arg) {
  return arg == 0 ? SolverKind::kLbfgs : SolverKind::kNormalEquationsLm;
}

void BM_PostureToPoints(benchmark::State& state) {
  const RiggedTemplate& t = testing::makehuman_base_template();
  const Vertices target = pose_template(t, testing::random_test_posture(3, 0.25));
  std::vector<int> all(static_cast<size_t>(t.V.rows()));
  std::iota(all.begin(), all.end(), 0);
  PostureFitOptions o;
  o.solver = solver_of(state.range(0));
  o.max_iterations = o.solver == SolverKind::kLbfgs ? 2000 : 100;
  PostureFitResult r;
  for (auto _ : state) r = fit_posture_to_points(t, all, target, identity_posture(), o);
  state.counters["iterations"] = r.iterations;
  state.counters["vertices"] = double(t.V.rows());
  state.counters["max_err_mm"] =
      1000 * (pose_template(t, r.posture) - target).rowwise().norm().maxCoeff();
  state.SetLabel(to_string(o.solver));
}
BENCHMARK(BM_PostureToPoints)
    ->DenseRange(0, 1)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->MeasureProcessCPUTime();

// One accumulation of JᵀJ and Jᵀr over all 13380 vertices (one normal-equations LM iteration
// costs one of these plus one energy evaluation).
void BM_PostureNormalEquations(benchmark::State& state) {
  const RiggedTemplate& t = testing::makehuman_base_template();
  const Vertices target = pose_template(t, testing::random_test_posture(3, 0.25));
  std::vector<int> all(static_cast<size_t>(t.V.rows()));
  std::iota(all.begin(), all.end(), 0);
  const Posture at = testing::random_test_posture(4, 0.25);
  for (auto _ : state) benchmark::DoNotOptimize(posture_normal_equations(t, all, target, at));
}
BENCHMARK(BM_PostureNormalEquations)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->MeasureProcessCPUTime();

struct ScanSetup {
  Mesh scan;
  std::unique_ptr<ScanIndex> index;
  LandmarkPositions landmarks;
  Posture init;  ///< E_lnd result, the start of E_nn for both solvers
};

const ScanSetup& scan_setup() {
  static std::unique_ptr<ScanSetup> s;
  if (!s) {
    const RiggedTemplate& t = testing::makehuman_base_template();
    s = std::make_unique<ScanSetup>();
    s->scan.V = pose_template(t, testing::random_test_posture(11, 0.2));
    s->scan.F = t.F;
    s->index = std::make_unique<ScanIndex>(s->scan);
    s->landmarks = landmark_positions(s->scan.V, hm08_landmarks());
    s->init =
        fit_posture_to_landmarks(t, s->landmarks, initial_posture_from_landmarks(t, s->landmarks))
            .posture;
  }
  return *s;
}

void BM_PostureToLandmarks(benchmark::State& state) {
  const RiggedTemplate& t = testing::makehuman_base_template();
  const ScanSetup& s = scan_setup();
  PostureFitOptions o;
  o.solver = solver_of(state.range(0));
  o.max_iterations = o.solver == SolverKind::kLbfgs ? 2000 : 100;
  const Posture init = initial_posture_from_landmarks(t, s.landmarks);
  PostureFitResult r;
  for (auto _ : state) r = fit_posture_to_landmarks(t, s.landmarks, init, o);
  state.counters["iterations"] = r.iterations;
  state.counters["energy"] = r.final_energy;
  state.SetLabel(to_string(o.solver));
}
BENCHMARK(BM_PostureToLandmarks)
    ->DenseRange(0, 1)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->MeasureProcessCPUTime();

void BM_PostureToScan(benchmark::State& state) {
  const RiggedTemplate& t = testing::makehuman_base_template();
  const ScanSetup& s = scan_setup();
  PostureFitOptions o;
  o.solver = solver_of(state.range(0));
  PostureFitResult r;
  double corr = 0, total = 0;
  for (auto _ : state) {
    r = fit_posture_to_scan(t, *s.index, s.init, o);
    corr += r.correspondence_seconds;
    total += r.seconds;
  }
  const double n = static_cast<double>(state.iterations());
  state.counters["icp"] = r.icp_iterations;
  state.counters["iterations"] = r.iterations;
  state.counters["correspondence_ms"] = 1000 * corr / n;
  state.counters["solve_ms"] = 1000 * (total - corr) / n;
  state.counters["mean_dist_mm"] = 1000 * r.mean_distance;
  state.counters["vertex_err_mm"] =
      1000 * (pose_template(t, r.posture) - s.scan.V).rowwise().norm().mean();
  state.SetLabel(to_string(o.solver));
}
BENCHMARK(BM_PostureToScan)
    ->DenseRange(0, 1)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->MeasureProcessCPUTime();

// The nearest-neighbour step of one ICP iteration: every template vertex (posed by the E_lnd
// result) to the scan, one query after the other (0) and as one parallel batch (1).
void BM_NearestNeighbours(benchmark::State& state) {
  const RiggedTemplate& t = testing::makehuman_base_template();
  const ScanSetup& s = scan_setup();
  const Vertices posed = pose_template(t, s.init);
  std::vector<int> nn(static_cast<size_t>(posed.rows()));
  std::vector<double> d2(nn.size());
  for (auto _ : state) {
    if (state.range(0)) {
      s.index->nearest(posed, nn, d2);
    } else {
      for (Eigen::Index j = 0; j < posed.rows(); ++j)
        nn[static_cast<size_t>(j)] =
            s.index->nearest(posed.row(j).transpose(), &d2[static_cast<size_t>(j)]);
    }
  }
  state.counters["queries"] = double(posed.rows());
  state.SetLabel(state.range(0) ? "parallel batch" : "sequential");
}
BENCHMARK(BM_NearestNeighbours)
    ->DenseRange(0, 1)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->MeasureProcessCPUTime();

}  // namespace
}  // namespace bodyshape
