// Mesh I/O throughput: the MakeHuman base mesh (read_obj, the body model's start-up cost) and
// the binary/ASCII PLY round trip of a database mesh of the same size.

#include <benchmark/benchmark.h>

#include <cstdlib>
#include <filesystem>

#include "bodyshape/io/mesh_io.h"

namespace {

namespace fs = std::filesystem;

fs::path base_obj() {
  const char* env = std::getenv("BODYSHAPE_ASSETS");
  const fs::path dir =
      env && *env ? fs::path(env) : fs::path(BODYSHAPE_SOURCE_DIR) / ".." / "shared" / "makehuman";
  return dir / "base" / "base.obj";
}

void BM_ReadBaseObj(benchmark::State& state) {
  for (auto _ : state) {
    const bodyshape::ObjData d = bodyshape::read_obj(base_obj(), {.scale = 0.1});
    benchmark::DoNotOptimize(d.mesh.V.data());
  }
}
BENCHMARK(BM_ReadBaseObj)->Unit(benchmark::kMillisecond);

void BM_PlyRoundTrip(benchmark::State& state) {
  const auto format = state.range(0) == 0 ? bodyshape::PlyFormat::kBinaryLittleEndian
                                          : bodyshape::PlyFormat::kAscii;
  const bodyshape::Mesh mesh = bodyshape::read_obj(base_obj(), {.scale = 0.1}).mesh;
  const fs::path out = fs::temp_directory_path() / "bodyshape_bench_mesh.ply";
  for (auto _ : state) {
    bodyshape::write_ply(out, mesh, format);
    const bodyshape::Mesh back = bodyshape::read_ply(out);
    benchmark::DoNotOptimize(back.V.data());
  }
  fs::remove(out);
}
BENCHMARK(BM_PlyRoundTrip)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

}  // namespace
