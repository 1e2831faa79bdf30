#include "fit/model_fixtures.h"

#include <functional>
#include <string>

#include "bodyshape/model/sscape_model.h"
#include "bodyshape/synth/database.h"
#include "bodyshape/train/sscape_train.h"
#include "bodyshape/train/train.h"
#include "test_util.h"

namespace bodyshape::testing {

namespace fs = std::filesystem;

const BodyFactory& test_factory() {
  static const BodyFactory factory(makehuman_dir());
  return factory;
}

namespace {

// A key that changes with every build of the tests, so a cached model never outlives the code
// that trained it.
fs::path cache_dir() {
  const fs::path exe = fs::read_symlink("/proc/self/exe");
  const auto stamp = fs::last_write_time(exe).time_since_epoch().count();
  return fs::temp_directory_path() / "bodyshape-test-cache" /
         (std::to_string(fs::file_size(exe)) + "-" + std::to_string(stamp));
}

}  // namespace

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

// A model read from the cache, or trained (from a database `generate` writes into a temporary
// folder) and then cached; once per test process.
template <class M>
M cached(const std::string& name, M (*read)(const fs::path&),
         void (*write)(const M&, const fs::path&),
         const std::function<void(const fs::path&)>& generate,
         const std::function<M(const Database&, const TrainOptions&)>& train,
         int canonical_landmarks = 0) {
  const fs::path file = cache_dir() / name;
  if (fs::exists(file)) return read(file);
  const TempDir tmp;
  generate(tmp / "db");
  TrainOptions to;
  to.assets_dir = makehuman_dir();
  if (canonical_landmarks > 0) to.landmark.canonical_landmarks = canonical_landmarks;
  M model = train(read_database(tmp / "db"), to);
  fs::create_directories(file.parent_path());
  write(model, file);  // atomic: concurrent test processes may race harmlessly
  return model;
}

}  // namespace

const SscapeModelFile& proxy_test_sscape_model() {
  static const SscapeModelFile model = cached<SscapeModelFile>(
      "proxy_sscape_model.npz", read_sscape_model, write_sscape_model, generate_proxy_test_database,
      [](const Database& db, const TrainOptions& to) { return train_sscape_model(db, to).model; });
  return model;
}

const Model& proxy_test_model() {
  static const Model model = cached<Model>(
      "proxy_model.npz", read_model, write_model, generate_proxy_test_database,
      [](const Database& db, const TrainOptions& to) { return train_model(db, to).model; }, 150);
  return model;
}

const Model& tracking_test_model() {
  static const Model model = cached<Model>(
      "proxy_tracking_model.npz", read_model, write_model,
      [](const fs::path& out) { generate_test_database(out, "proxy:female1605", 12, 1007); },
      [](const Database& db, const TrainOptions& to) { return train_model(db, to).model; });
  return model;
}

const Model& full_test_model() {
  static const Model model = cached<Model>(
      "full_model.npz", read_model, write_model,
      [](const fs::path& out) { generate_test_database(out, "full"); },
      [](const Database& db, const TrainOptions& to) { return train_model(db, to).model; }, 150);
  return model;
}

}  // namespace bodyshape::testing
