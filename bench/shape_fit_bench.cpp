// Shape fitting (paper §5.3) at full template resolution: the MakeHuman base body (13380
// vertices) fitted to a different subject in the same posture (MakeHuman apple-shape and
// stomach targets), scanned by the synthetic scanner (TSDF voxel 8 mm, tens of thousands of
// vertices, different sampling from the template).
#include <benchmark/benchmark.h>

#include "../tests/fit/fit_fixtures.h"
#include "../tests/test_util.h"
#include "bodyshape/fit/scan_term.h"
#include "bodyshape/fit/shape_fit.h"
#include "bodyshape/shape_space/laplace_coordinates.h"
#include "bodyshape/synth/makehuman.h"
#include "bodyshape/synth/scanner.h"

namespace bodyshape {
namespace {

struct Setup {
  Mesh subject;
  Mesh scan;
};

const Setup& setup() {
  static const Setup s = [] {
    const RiggedTemplate& t = testing::makehuman_base_template();
    const auto dir = testing::makehuman_dir() / "targets";
    Vertices all = Vertices::Zero(kMakeHumanVertexCount, 3);
    all.topRows(t.V.rows()) = t.V;
    read_target(dir / "bodyshapes/bodyshapes-elvs-man-apple.target").accumulate(1.0, all);
    read_target(dir / "stomach/stomach-pregnant-incr.target").accumulate(0.5, all);
    Setup out;
    out.subject.V = all.topRows(t.V.rows());
    out.subject.F = t.F;
    ScannerOptions so;
    so.voxel_size = 0.008;
    out.scan = scan({out.subject}, so).scan;
    return out;
  }();
  return s;
}

void BM_ShapeFit(benchmark::State& state) {
  const RiggedTemplate& t = testing::makehuman_base_template();
  const Setup& s = setup();
  const ScanIndex index(s.scan);
  ShapeFitOptions o;
  ShapeFitResult r;
  for (auto _ : state) r = fit_shape(t.V, t.F, index, o);
  state.counters["stages"] = double(r.stages.size());
  state.counters["icp"] = r.icp_iterations;
  state.counters["iterations"] = r.iterations;
  state.counters["template_v"] = double(t.V.rows());
  state.counters["scan_v"] = double(s.scan.V.rows());
  state.counters["mean_mm"] = 1000 * r.mean_distance;
  state.counters["p95_mm"] = 1000 * r.p95_distance;
  state.counters["truth_mm"] = 1000 * (r.V - s.subject.V).rowwise().norm().mean();
  state.counters["start_truth_mm"] = 1000 * (t.V - s.subject.V).rowwise().norm().mean();
}
BENCHMARK(BM_ShapeFit)->Unit(benchmark::kMillisecond)->Iterations(1);

// Step 4's scan term (fit/scan_term.h) at full resolution: the subject's body grown by 2 % about
// its centroid, so that most of it lies up to 2 cm outside the subject's scan, moved back inside.
void BM_ScanTerm(benchmark::State& state) {
  const RiggedTemplate& t = testing::makehuman_base_template();
  const Setup& s = setup();
  const ScanIndex index(s.scan);
  const LaplaceTopology topo(t.F, t.V);
  const Eigen::RowVector3d c = s.subject.V.colwise().mean();
  const Vertices grown = ((s.subject.V.rowwise() - c) * 1.02).rowwise() + c;
  const ScanTermOptions o;
  Vertices V;
  for (auto _ : state) V = apply_scan_term(grown, topo, index, o);
  state.counters["vertices"] = double(t.V.rows());
  state.counters["outside_before"] = share_outside(grown, index, 0.005, o.max_distance);
  state.counters["outside_after"] = share_outside(V, index, 0.005, o.max_distance);
}
BENCHMARK(BM_ScanTerm)->Unit(benchmark::kMillisecond)->Iterations(3);

}  // namespace
}  // namespace bodyshape
