// Benchmarks of the shape space (paper §4.2) and of the E_human reconstruction (paper §5.4) on
// the MakeHuman base body (13 380 vertices, the real template size).
//
// Assets: $BODYSHAPE_ASSETS, else ../shared/makehuman beside the source tree.
#include <benchmark/benchmark.h>

#include <cmath>
#include <cstdlib>
#include <random>

#include "bodyshape/shape_space/laplace_coordinates.h"
#include "bodyshape/shape_space/reconstruction.h"
#include "bodyshape/shape_space/shape_space.h"
#include "bodyshape/synth/makehuman.h"

namespace bodyshape {
namespace {

std::filesystem::path assets() {
  if (const char* env = std::getenv("BODYSHAPE_ASSETS"); env && *env) return env;
  return std::filesystem::path(BODYSHAPE_SOURCE_DIR) / ".." / "shared" / "makehuman";
}

const Mesh& body() {
  static const Mesh m = read_base_body(assets()).body();
  return m;
}

/// Arg-selectable first-neighbour rule: smallest index (paper's "arbitrary but fixed") or the
/// template's longest edge (the more stable frame, see LaplaceTopology).
const LaplaceTopology& topology(bool longest_edge = false) {
  static const LaplaceTopology smallest(body().F, body().V.rows());
  static const LaplaceTopology longest(body().F, body().V);
  return longest_edge ? longest : smallest;
}

/// A smooth random variant of the body (per-axis stretch fields), deterministic in `seed`.
Vertices variant(std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> U(-1, 1);
  const double ax = 0.08 * U(rng), ay = 0.05 * U(rng), az = 0.08 * U(rng);
  const double fx = 2 + U(rng), fz = 2 + U(rng), ph = 3 * U(rng);
  Vertices V = body().V;
  for (Eigen::Index i = 0; i < V.rows(); ++i) {
    const double y = body().V(i, 1);
    V(i, 0) *= 1 + ax * std::sin(fx * y + ph);
    V(i, 1) *= 1 + ay;
    V(i, 2) *= 1 + az * std::cos(fz * y - ph);
  }
  return V;
}

void BM_LaplaceTopology(benchmark::State& state) {
  for (auto _ : state) benchmark::DoNotOptimize(LaplaceTopology(body().F, body().V.rows()));
  state.counters["vertices"] = static_cast<double>(body().V.rows());
}
BENCHMARK(BM_LaplaceTopology)->Unit(benchmark::kMillisecond);

void BM_Encode(benchmark::State& state) {
  const Vertices V = variant(1);
  for (auto _ : state) benchmark::DoNotOptimize(laplace_coordinates(V, topology()));
}
BENCHMARK(BM_Encode)->Unit(benchmark::kMillisecond);

void BM_HumanEnergyAndGradient(benchmark::State& state) {
  const Vertices omega = laplace_coordinates(variant(1), topology());
  const Vertices V = variant(2);
  Vertices G;
  for (auto _ : state) benchmark::DoNotOptimize(human_energy(V, topology(), omega, &G));
}
BENCHMARK(BM_HumanEnergyAndGradient)->Unit(benchmark::kMillisecond);

/// PCA over k variants (k = 100 and 520, the paper's database size).
void BM_TrainShapeSpace(benchmark::State& state) {
  const int k = static_cast<int>(state.range(0));
  const Eigen::Index d = 3 * body().V.rows() + 1;
  Eigen::MatrixXd X(k, d);
  for (int i = 0; i < k; ++i)
    X.row(i) = feature_vector(laplace_coordinates(variant(100 + i), topology()), 1.0 + 0.01 * i)
                   .transpose();
  ShapeSpace S;
  for (auto _ : state) S = train_shape_space(X);
  state.counters["components"] = static_cast<double>(S.num_components());
}
BENCHMARK(BM_TrainShapeSpace)->Arg(100)->Arg(520)->Unit(benchmark::kMillisecond)->Iterations(1);

void BM_Project(benchmark::State& state) {
  Eigen::MatrixXd X(60, 3 * body().V.rows() + 1);
  for (int i = 0; i < 60; ++i)
    X.row(i) = feature_vector(laplace_coordinates(variant(100 + i), topology()), 1.0).transpose();
  ShapeSpaceOptions o;
  o.variance_kept = 0.99;
  const ShapeSpace S = train_shape_space(X, o);
  const Vertices V = variant(7);
  for (auto _ : state) benchmark::DoNotOptimize(S.project(V, topology(), 1.0));
  state.counters["components"] = static_cast<double>(S.num_components());
}
BENCHMARK(BM_Project)->Unit(benchmark::kMillisecond);

/// E_human reconstruction: start from one variant, target coordinates of another (a 13 380
/// vertex restriction step) by the paper's quasi-Newton method. Arg: first neighbour (0 smallest
/// index, 1 longest template edge).
void BM_Reconstruct(benchmark::State& state) {
  const LaplaceTopology& topo = topology(state.range(0) != 0);
  const Vertices omega = laplace_coordinates(variant(1), topo);
  const Vertices start = variant(2);
  ReconstructionResult r;
  for (auto _ : state) r = reconstruct_from_coordinates(start, topo, omega);
  state.counters["E0"] = r.initial_energy;
  state.counters["E"] = r.final_energy;
  state.counters["lbfgs_it"] = r.iterations;
  state.counters["status"] = static_cast<double>(r.status);
  state.SetLabel(r.message);
}
BENCHMARK(BM_Reconstruct)->DenseRange(0, 1)->Unit(benchmark::kMillisecond)->Iterations(1);

}  // namespace
}  // namespace bodyshape
