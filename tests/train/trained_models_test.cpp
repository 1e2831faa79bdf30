#include "bodyshape/train/trained_models.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <string>

#include "train/train_fixtures.h"

namespace bodyshape {
namespace {

namespace fs = std::filesystem;
using testing::small_train_options;
using testing::small_trained_model;

// The cache is read only when its key.json holds the caller's key: trained once, then read (the
// database is not even asked for) with the same arrays; another key or a missing key.json (an
// interrupted run) trains again.
TEST(TrainedModels, TrainedOnceThenReadFromTheCacheUntilTheKeyChanges) {
  const auto& fixture = small_trained_model();
  const testing::TempDir tmp;
  int asked = 0;
  const auto database = [&]() -> const Database& {
    ++asked;
    return fixture.db;
  };
  TrainedModelsOptions o;
  o.train = small_train_options();
  o.cache = tmp / "models";
  o.key = {{"database", "small"}, {"seed", 5}};
  const TrainedModels first = train_models(database, o);
  EXPECT_FALSE(first.cached);
  EXPECT_EQ(asked, 1);
  ASSERT_TRUE(first.sscape.has_value());
  EXPECT_EQ(first.sscape->topology, first.ours.topology);
  EXPECT_GT(first.ours_seconds, 0);
  // The summaries describe the trained models (their components among it).
  EXPECT_NE(first.ours_summary.find(std::to_string(first.ours.shape_space.num_components()) +
                                    " components"),
            std::string::npos)
      << first.ours_summary;
  EXPECT_FALSE(first.sscape_summary.empty());
  EXPECT_TRUE(fs::exists(first.ours_file));
  EXPECT_TRUE(fs::exists(first.sscape_file));
  EXPECT_TRUE(fs::exists(o.cache / "key.json"));
  EXPECT_EQ(first.ours_file.parent_path(), o.cache);

  const TrainedModels second = train_models(database, o);
  EXPECT_TRUE(second.cached);
  EXPECT_EQ(asked, 1);
  EXPECT_EQ(second.ours.rigged.V, first.ours.rigged.V);
  EXPECT_EQ(second.ours.shape_space.variances, first.ours.shape_space.variances);
  EXPECT_EQ(second.ours_seconds, 0);

  // Without S-SCAPE and under another key: trained again, ours only.
  o.sscape = false;
  o.key["seed"] = 6;
  const TrainedModels third = train_models(database, o);
  EXPECT_FALSE(third.cached);
  EXPECT_EQ(asked, 2);
  EXPECT_FALSE(third.sscape.has_value());
  EXPECT_TRUE(train_models(database, o).cached);
  fs::remove(o.cache / "key.json");
  EXPECT_FALSE(train_models(database, o).cached);
  EXPECT_EQ(asked, 3);
}

// Without a cache folder nothing is written and every call trains.
TEST(TrainedModels, WithoutACacheEveryCallTrainsAndWritesNothing) {
  const auto& fixture = small_trained_model();
  int asked = 0;
  TrainedModelsOptions o;
  o.train = small_train_options();
  o.sscape = false;
  const TrainedModels m = train_models(
      [&]() -> const Database& {
        ++asked;
        return fixture.db;
      },
      o);
  EXPECT_FALSE(m.cached);
  EXPECT_EQ(asked, 1);
  EXPECT_EQ(m.ours.rigged.V, fixture.trained.model.rigged.V);
}

}  // namespace
}  // namespace bodyshape
