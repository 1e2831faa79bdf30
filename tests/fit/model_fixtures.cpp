#include "fit/model_fixtures.h"

#include <mutex>
#include <string>

#include "bodyshape/model/sscape_model.h"
#include "bodyshape/model/train.h"
#include "bodyshape/synth/database.h"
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

void generate_proxy_test_database(const fs::path& out) {
  DatabaseOptions o;
  o.out = out;
  o.subjects = 8;
  o.postures = 3;
  o.seed = 11;
  o.resolution = "proxy:female1605";
  generate_database(test_factory(), o);
}

const SscapeModelFile& proxy_test_sscape_model() {
  static std::once_flag once;
  static SscapeModelFile model;
  std::call_once(once, [] {
    const fs::path cache = cache_dir();
    const fs::path file = cache / "proxy_sscape_model.npz";
    if (fs::exists(file)) {
      model = read_sscape_model(file);
      return;
    }
    const TempDir tmp;
    generate_proxy_test_database(tmp / "db");
    TrainOptions to;
    to.assets_dir = makehuman_dir();
    model = train_sscape_model(read_database(tmp / "db"), to).model;
    fs::create_directories(cache);
    write_sscape_model(model, file);  // atomic: concurrent test processes may race harmlessly
  });
  return model;
}

const Model& proxy_test_model() {
  static std::once_flag once;
  static Model model;
  std::call_once(once, [] {
    const fs::path cache = cache_dir();
    const fs::path file = cache / "proxy_model.npz";
    if (fs::exists(file)) {
      model = read_model(file);
      return;
    }
    const TempDir tmp;
    generate_proxy_test_database(tmp / "db");
    TrainOptions to;
    to.assets_dir = makehuman_dir();
    to.landmark.canonical_landmarks = 150;
    model = train_model(read_database(tmp / "db"), to).model;
    fs::create_directories(cache);
    write_model(model, file);  // atomic: concurrent test processes may race harmlessly
  });
  return model;
}

const Model& full_test_model() {
  static std::once_flag once;
  static Model model;
  std::call_once(once, [] {
    const fs::path cache = cache_dir();
    const fs::path file = cache / "full_model.npz";
    if (fs::exists(file)) {
      model = read_model(file);
      return;
    }
    const TempDir tmp;
    DatabaseOptions o;
    o.out = tmp / "db";
    o.subjects = 8;
    o.postures = 3;
    o.seed = 11;
    o.resolution = "full";
    generate_database(test_factory(), o);
    TrainOptions to;
    to.assets_dir = makehuman_dir();
    to.landmark.canonical_landmarks = 150;
    model = train_model(read_database(tmp / "db"), to).model;
    fs::create_directories(cache);
    write_model(model, file);  // atomic: concurrent test processes may race harmlessly
  });
  return model;
}

}  // namespace bodyshape::testing
