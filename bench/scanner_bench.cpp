// Virtual scanner cost at the default 5 mm resolution on body-sized subjects (DESIGN §9, §12):
// ray casting (16 cameras, 2.5 mm pixels) and TSDF fusion + extraction, separately, on
//  - the MakeHuman base body (bare, 1.7 m; skipped if the assets are not found), and
//  - an analytic "mannequin" (torso, legs, arms, head: capped cylinders and a sphere, 1.8 m
//    tall, 2 m × 1 m × 1 m scan volume with the arms out), needing no assets.
// Counters: rays, hits, observed voxels, output faces, sparse grid MiB and the process's peak
// resident memory (getrusage) after the run.

#include <benchmark/benchmark.h>
#include <sys/resource.h>

#include <cstdlib>
#include <filesystem>

#include "bodyshape/io/mesh_io.h"
#include "bodyshape/mesh/primitives.h"
#include "bodyshape/mesh/topology.h"
#include "bodyshape/synth/makehuman.h"
#include "bodyshape/synth/scanner.h"

namespace {

using namespace bodyshape;
namespace fs = std::filesystem;

double peak_rss_mib() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return static_cast<double>(u.ru_maxrss) / 1024.0;  // ru_maxrss is in KiB on Linux
}

Mesh placed(Mesh m, const Eigen::Vector3d& t) {
  m.V.rowwise() += t.transpose();
  return m;
}

// Body-sized analytic subject: a list of intersecting closed meshes (a triangle soup).
std::vector<Mesh> mannequin() {
  std::vector<Mesh> parts;
  parts.push_back(placed(cylinder(0.17, 0.11, 0.65, 96, 24), {0, 0.85, 0}));   // torso
  parts.push_back(placed(cylinder(0.07, 0.07, 0.85, 64, 24), {-0.09, 0, 0}));  // legs
  parts.push_back(placed(cylinder(0.07, 0.07, 0.85, 64, 24), {0.09, 0, 0}));
  Mesh arm = cylinder(0.045, 0.045, 0.7, 48, 16);  // arms held out at 45°
  for (int side : {-1, 1}) {
    Mesh a = arm;
    const double c = std::cos(0.75 * M_PI), s = side * std::sin(0.75 * M_PI);
    for (Eigen::Index i = 0; i < a.V.rows(); ++i) {
      const double x = a.V(i, 0), y = a.V(i, 1);
      a.V(i, 0) = c * x - s * y;
      a.V(i, 1) = s * x + c * y;
    }
    if (side < 0) a.F.col(1).swap(a.F.col(2));  // keep outward orientation after the mirror
    parts.push_back(placed(a, {side * 0.17, 1.45, 0}));
  }
  parts.push_back(placed(icosphere(0.11, 4), {0, 1.62, 0}));  // head
  return parts;
}

std::vector<Mesh> makehuman_body() {
  const char* env = std::getenv("BODYSHAPE_ASSETS");
  const fs::path dir =
      env && *env ? fs::path(env) : fs::path(BODYSHAPE_SOURCE_DIR) / ".." / "shared" / "makehuman";
  if (!fs::exists(dir / "base" / "base.obj")) return {};
  return {read_base_body(dir).body()};
}

std::vector<Mesh> subject(int which) {
  return which == 0 ? mannequin() : makehuman_body();
}

std::vector<Camera> cameras_for(const std::vector<Mesh>& meshes, const ScannerOptions& o) {
  Eigen::Index n = 0;
  for (const Mesh& m : meshes) n += m.V.rows();
  Vertices all(n, 3);
  n = 0;
  for (const Mesh& m : meshes) all.middleRows(n, m.V.rows()) = m.V, n += m.V.rows();
  return scanner_cameras(bounding_box(all), o);
}

void BM_ScannerRayCast(benchmark::State& state) {
  const std::vector<Mesh> meshes = subject(static_cast<int>(state.range(0)));
  if (meshes.empty()) return state.SkipWithError("MakeHuman assets not found");
  const ScannerOptions o;
  const auto cams = cameras_for(meshes, o);
  std::size_t rays = 0, hits = 0;
  for (auto _ : state) {
    const auto maps = render_depth_maps(meshes, cams, o);
    rays = hits = 0;
    for (const auto& m : maps) rays += m.depth.size(), hits += m.num_hits();
    benchmark::DoNotOptimize(maps.data());
  }
  state.counters["rays"] = static_cast<double>(rays);
  state.counters["hits"] = static_cast<double>(hits);
  state.counters["Mrays_per_s"] = benchmark::Counter(static_cast<double>(rays) * 1e-6,
                                                     benchmark::Counter::kIsIterationInvariantRate);
  state.counters["peak_rss_MiB"] = peak_rss_mib();
}
BENCHMARK(BM_ScannerRayCast)
    ->Arg(0)
    ->Arg(1)
    ->Unit(benchmark::kMillisecond)
    ->Iterations(3)
    ->UseRealTime();

void BM_ScannerFusion(benchmark::State& state) {
  const std::vector<Mesh> meshes = subject(static_cast<int>(state.range(0)));
  if (meshes.empty()) return state.SkipWithError("MakeHuman assets not found");
  const ScannerOptions o;  // 5 mm voxels, 15 mm truncation
  const auto maps = render_depth_maps(meshes, cameras_for(meshes, o), o);
  ScanResult r;
  for (auto _ : state) {
    Mesh scan = fuse_depth_maps(maps, o, &r);
    r.scan = std::move(scan);
    benchmark::DoNotOptimize(r.scan.V.data());
  }
  state.counters["voxels"] = static_cast<double>(r.active_voxels);
  state.counters["faces"] = static_cast<double>(r.scan.F.rows());
  state.counters["grid_MiB"] = static_cast<double>(r.grid_memory_bytes) / (1024.0 * 1024.0);
  state.counters["integrate_s"] = r.fusion_seconds;
  state.counters["extract_s"] = r.extraction_seconds;
  state.counters["peak_rss_MiB"] = peak_rss_mib();
}
BENCHMARK(BM_ScannerFusion)
    ->Arg(0)
    ->Arg(1)
    ->Unit(benchmark::kMillisecond)
    ->Iterations(3)
    ->UseRealTime();

}  // namespace
