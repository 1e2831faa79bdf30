// Benchmarks of the geodesic module on body-sized meshes: the MakeHuman hm08 body (the "body"
// group of base.obj, largest component, metres) and icospheres of a body's surface area
// (1.9 m², radius 0.39 m) with 10k and 41k vertices. Argument 0 = body, 1 = icosphere 10k,
// 2 = icosphere 41k.
//
// The workloads are those of the pipeline: truncated marching at 20 cm (one per candidate label
// of the landmark step, DESIGN §4), a full march, the 20-radius descriptors of 200 candidates,
// farthest-point sampling of 300 points, the canonical form (300 landmarks), and the scale s.
#include <benchmark/benchmark.h>

#include <cstdlib>
#include <filesystem>
#include <memory>
#include <random>

#include "bodyshape/geodesic/canonical_form.h"
#include "bodyshape/geodesic/disk_area.h"
#include "bodyshape/geodesic/fast_marching.h"
#include "bodyshape/geodesic/sampling.h"
#include "bodyshape/io/mesh_io.h"
#include "bodyshape/mesh/primitives.h"
#include "bodyshape/mesh/topology.h"
#include "bodyshape/synth/makehuman.h"

namespace {

using namespace bodyshape;

Mesh load_body() {
  const char* env = std::getenv("BODYSHAPE_ASSETS");
  const std::filesystem::path dir =
      env ? std::filesystem::path(env)
          : std::filesystem::path(BODYSHAPE_SOURCE_DIR) / ".." / "shared" / "makehuman";
  Mesh body = read_base_body(dir).body();
  // Largest connected component (geodesics between components are undefined).
  int count = 0;
  const Eigen::VectorXi comp = connected_components(body.F, body.V.rows(), &count);
  std::vector<int> size(static_cast<size_t>(count), 0);
  for (Eigen::Index v = 0; v < comp.size(); ++v) ++size[static_cast<size_t>(comp[v])];
  const int big = static_cast<int>(std::max_element(size.begin(), size.end()) - size.begin());
  std::vector<int> keep;
  for (Eigen::Index f = 0; f < body.F.rows(); ++f)
    if (comp[body.F(f, 0)] == big) keep.push_back(static_cast<int>(f));
  return submesh(body, keep);
}

const FastMarching& solver(int which) {
  static std::unique_ptr<FastMarching> cache[3];
  if (!cache[which]) {
    const Mesh m = which == 0 ? load_body() : icosphere(0.39, which == 1 ? 5 : 6);
    cache[which] = std::make_unique<FastMarching>(m);
  }
  return *cache[which];
}

std::vector<int> random_vertices(int n, int count, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_int_distribution<int> u(0, n - 1);
  std::vector<int> v(static_cast<size_t>(count));
  for (int& x : v) x = u(rng);
  return v;
}

void label(benchmark::State& state, const FastMarching& fm) {
  static const char* names[3] = {"hm08 body", "icosphere 10k", "icosphere 41k"};
  state.SetLabel(std::string(names[state.range(0)]) + ", " + std::to_string(fm.num_vertices()) +
                 " vertices");
}

void BM_Precompute(benchmark::State& state) {
  const int which = static_cast<int>(state.range(0));
  const Mesh m = which == 0 ? load_body() : icosphere(0.39, which == 1 ? 5 : 6);
  for (auto _ : state) benchmark::DoNotOptimize(FastMarching(m));
  label(state, solver(which));
}

void BM_TruncatedMarch20cm(benchmark::State& state) {
  FastMarching fm = solver(static_cast<int>(state.range(0)));
  const auto src = random_vertices(fm.num_vertices(), 256, 1);
  size_t i = 0, reached = 0, runs = 0;
  for (auto _ : state) {
    fm.march(src[i++ % src.size()], 0.20);
    reached += fm.reached().size();
    ++runs;
  }
  state.counters["reached"] = static_cast<double>(reached) / static_cast<double>(runs);
  label(state, fm);
}

void BM_FullMarch(benchmark::State& state) {
  FastMarching fm = solver(static_cast<int>(state.range(0)));
  const auto src = random_vertices(fm.num_vertices(), 16, 2);
  size_t i = 0;
  for (auto _ : state) fm.march(src[i++ % src.size()]);
  label(state, fm);
}

void BM_DiskDescriptors200(benchmark::State& state) {
  const FastMarching& fm = solver(static_cast<int>(state.range(0)));
  const auto src = random_vertices(fm.num_vertices(), 200, 3);
  const Eigen::VectorXd radii = descriptor_radii();
  for (auto _ : state) benchmark::DoNotOptimize(disk_area_descriptors(fm, src, radii));
  label(state, fm);
}

void BM_FarthestPoints300(benchmark::State& state) {
  FastMarching fm = solver(static_cast<int>(state.range(0)));
  FarthestPointOptions o;
  o.count = 300;
  for (auto _ : state) benchmark::DoNotOptimize(farthest_point_sampling(fm, o));
  label(state, fm);
}

void BM_AverageGeodesicDistance64(benchmark::State& state) {
  FastMarching fm = solver(static_cast<int>(state.range(0)));
  for (auto _ : state) benchmark::DoNotOptimize(average_geodesic_distance(fm));
  label(state, fm);
}

void BM_CanonicalForm300(benchmark::State& state) {
  const FastMarching& fm = solver(static_cast<int>(state.range(0)));
  double stress = 0;
  for (auto _ : state) stress = canonical_form(fm).stress;
  state.counters["stress"] = stress;
  label(state, fm);
}

BENCHMARK(BM_Precompute)->DenseRange(0, 2)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_TruncatedMarch20cm)->DenseRange(0, 2)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_FullMarch)->DenseRange(0, 2)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_DiskDescriptors200)->DenseRange(0, 2)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_FarthestPoints300)->DenseRange(0, 2)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_AverageGeodesicDistance64)
    ->DenseRange(0, 2)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK(BM_CanonicalForm300)
    ->DenseRange(0, 2)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->Iterations(2);

}  // namespace
