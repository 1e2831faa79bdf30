// Posture fitting (paper §5.2) on the MakeHuman body: E_lnd, one fixed-correspondence solve
// over all 13380 vertices, and E_nn against a posed copy of the body, for both solvers.
#include <benchmark/benchmark.h>

#include <numeric>

#include "../tests/fit/fit_fixtures.h"
#include "bodyshape/fit/posture_fit.h"

namespace bodyshape {
namespace {

void BM_PostureToPoints(benchmark::State& state) {
  const RiggedTemplate& t = testing::makehuman_base_template();
  const Vertices target = pose_template(t, testing::random_test_posture(3, 0.25));
  std::vector<int> all(static_cast<size_t>(t.V.rows()));
  std::iota(all.begin(), all.end(), 0);
  PostureFitOptions o;
  o.solver = state.range(0) ? SolverKind::kLbfgs : SolverKind::kLevenbergMarquardt;
  o.max_iterations = state.range(0) ? 2000 : 100;
  PostureFitResult r;
  for (auto _ : state) r = fit_posture_to_points(t, all, target, identity_posture(), o);
  state.counters["iterations"] = r.iterations;
  state.counters["vertices"] = double(t.V.rows());
  state.SetLabel(to_string(o.solver));
}
BENCHMARK(BM_PostureToPoints)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

void BM_PostureToScan(benchmark::State& state) {
  const RiggedTemplate& t = testing::makehuman_base_template();
  Mesh scan;
  scan.V = pose_template(t, testing::random_test_posture(11, 0.2));
  scan.F = t.F;
  const ScanIndex index(scan);
  const LandmarkPositions lm = landmark_positions(scan.V, hm08_landmarks());
  const Posture init =
      fit_posture_to_landmarks(t, lm, initial_posture_from_landmarks(t, lm)).posture;
  PostureFitResult r;
  for (auto _ : state) r = fit_posture_to_scan(t, index, init);
  state.counters["icp"] = r.icp_iterations;
  state.counters["iterations"] = r.iterations;
}
BENCHMARK(BM_PostureToScan)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace bodyshape
