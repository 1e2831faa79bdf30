#include "fit/model_fixtures.h"

#include <functional>
#include <optional>
#include <string>

#include "bodyshape/synth/database.h"
#include "bodyshape/train/trained_models.h"
#include "test_util.h"

namespace bodyshape::testing {

namespace fs = std::filesystem;

const BodyFactory& test_factory() {
  static const BodyFactory factory(makehuman_dir());
  return factory;
}

fs::path test_cache_dir() {
  const fs::path exe = fs::read_symlink("/proc/self/exe");
  const auto stamp = fs::last_write_time(exe).time_since_epoch().count();
  return fs::temp_directory_path() / "bodyshape-test-cache" /
         (std::to_string(fs::file_size(exe)) + "-" + std::to_string(stamp));
}

namespace {

// The test databases: 8 subjects × 3 postures, seed 11, in the given topology (or others).
void generate_test_database(const fs::path& out, const std::string& resolution, int subjects = 8,
                            std::uint64_t seed = 11) {
  DatabaseOptions o;
  o.out = out;
  o.subjects = subjects;
  o.postures = 3;
  o.seed = seed;
  o.resolution = resolution;
  generate_database(test_factory(), o);
}

}  // namespace

void generate_proxy_test_database(const fs::path& out) {
  generate_test_database(out, "proxy:female1605");
}

namespace {

// Models trained on a test database (which `generate` writes into a temporary folder, only when
// they are trained) by the library's runner, cached in test_cache_dir()/name; once per test
// process. Concurrent test processes may train the same models: every file is written atomically.
TrainedModels trained(const std::string& name, const std::function<void(const fs::path&)>& generate,
                      bool sscape) {
  TrainedModelsOptions o;
  o.train.assets_dir = makehuman_dir();
  o.sscape = sscape;
  o.cache = test_cache_dir() / name;
  o.key = {{"fixture", name}};  // the folder is per test build already
  std::optional<TempDir> tmp;
  std::optional<Database> db;
  return train_models(
      [&]() -> const Database& {
        tmp.emplace();
        generate(*tmp / "db");
        db = read_database(*tmp / "db");
        return *db;
      },
      o);
}

const TrainedModels& proxy_test_models() {
  static const TrainedModels models =
      trained("proxy", generate_proxy_test_database, /*sscape=*/true);
  return models;
}

}  // namespace

const SscapeModelFile& proxy_test_sscape_model() {
  return *proxy_test_models().sscape;
}

const Model& proxy_test_model() {
  return proxy_test_models().ours;
}

const Model& tracking_test_model() {
  static const Model model =
      trained(
          "tracking",
          [](const fs::path& out) { generate_test_database(out, "proxy:female1605", 12, 1007); },
          false)
          .ours;
  return model;
}

const Model& full_test_model() {
  static const Model model =
      trained(
          "full", [](const fs::path& out) { generate_test_database(out, "full"); }, false)
          .ours;
  return model;
}

}  // namespace bodyshape::testing
