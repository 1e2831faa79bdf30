// Cost of the MakeHuman body model (DESIGN §12: measured here, never in timed tests): loading
// the base mesh and ~870 targets, generating one body, fitting a garment.
#include <benchmark/benchmark.h>

#include <filesystem>

#include "bodyshape/synth/clothes.h"
#include "bodyshape/synth/makehuman.h"
#include "bodyshape/synth/population.h"

namespace {

std::filesystem::path assets() {
  if (const char* env = std::getenv("BODYSHAPE_ASSETS"); env && *env) return env;
  return std::filesystem::path(BODYSHAPE_SOURCE_DIR) / ".." / "shared" / "makehuman";
}

const bodyshape::MakeHumanModel& model() {
  static const bodyshape::MakeHumanModel m(assets());
  return m;
}

void BM_LoadModel(benchmark::State& state) {
  for (auto _ : state) {
    bodyshape::MakeHumanModel m(assets());
    benchmark::DoNotOptimize(m.base_mesh().V.data());
  }
}
BENCHMARK(BM_LoadModel)->Unit(benchmark::kMillisecond)->Iterations(3);

void BM_ShapeOneBody(benchmark::State& state) {
  const auto subjects = bodyshape::sample_population(16, 1, model());
  size_t i = 0;
  for (auto _ : state) {
    const auto V = model().shape(subjects[i++ % subjects.size()]);
    benchmark::DoNotOptimize(V.data());
  }
}
BENCHMARK(BM_ShapeOneBody)->Unit(benchmark::kMillisecond);

void BM_FitGarment(benchmark::State& state) {
  const auto fit =
      bodyshape::read_proxy(assets() / "clothes/male_casualsuit01/male_casualsuit01.mhclo");
  const auto body = model().shape({});
  for (auto _ : state) {
    const auto V = bodyshape::fit_proxy(fit, body);
    benchmark::DoNotOptimize(V.data());
  }
}
BENCHMARK(BM_FitGarment)->Unit(benchmark::kMicrosecond);

}  // namespace
