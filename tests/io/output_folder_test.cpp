#include "bodyshape/io/output_folder.h"

#include <gtest/gtest.h>

#include <fstream>

#include "bodyshape/core/error.h"

namespace bodyshape {
namespace {

namespace fs = std::filesystem;

fs::path fresh_dir(const std::string& name) {
  const fs::path d = fs::path(::testing::TempDir()) / ("output_folder_" + name);
  fs::remove_all(d);
  return d;
}

void touch(const fs::path& p) {
  fs::create_directories(p.parent_path());
  std::ofstream(p) << "x";
}

TEST(OutputFolder, ASecondRunIntoTheSameFolderIsRefusedWhileTheFirstHoldsIt) {
  const fs::path d = fresh_dir("lock");
  {
    const OutputFolder first(d, OutputFolder::Mode::kFresh);
    EXPECT_THROW(OutputFolder(d, OutputFolder::Mode::kResume), IOError);
    EXPECT_THROW(OutputFolder(d, OutputFolder::Mode::kForce), IOError);
  }
  EXPECT_NO_THROW(OutputFolder(d, OutputFolder::Mode::kResume));  // released with the first
}

TEST(OutputFolder, AFreshRunRefusesAnEarlierRunsFilesForceClearsThemResumeKeepsThem) {
  const fs::path d = fresh_dir("modes");
  touch(d / "state" / "000.json");
  touch(d / "result.json");
  try {
    OutputFolder f(d, OutputFolder::Mode::kFresh);
    FAIL() << "a non-empty folder was accepted";
  } catch (const IOError& e) {
    EXPECT_NE(std::string(e.what()).find(d.string()), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("--force"), std::string::npos) << e.what();
  }
  EXPECT_TRUE(fs::exists(d / "result.json"));  // a refused run touches nothing
  {
    // A resumed run keeps the state but is not finished until it writes result.json again.
    const OutputFolder f(d, OutputFolder::Mode::kResume);
    EXPECT_TRUE(fs::exists(d / "state" / "000.json"));
    EXPECT_FALSE(fs::exists(d / "result.json"));
  }
  {
    const OutputFolder f(d, OutputFolder::Mode::kForce);
    EXPECT_FALSE(fs::exists(d / "state"));
  }
  EXPECT_NO_THROW(OutputFolder(d, OutputFolder::Mode::kFresh));  // only the lock file is left
}

TEST(OutputFolder, AFileInPlaceOfTheFolderIsAnErrorNamingIt) {
  const fs::path d = fresh_dir("file");
  touch(d);
  try {
    OutputFolder f(d, OutputFolder::Mode::kFresh);
    FAIL() << "a file was accepted as output folder";
  } catch (const IOError& e) {
    EXPECT_EQ(e.path(), d.string());
  }
  EXPECT_THROW(OutputFolder(d / "sub", OutputFolder::Mode::kFresh), IOError);
}

TEST(OutputFolder, AnOutputLargerThanTheFreeSpaceIsRefusedNamingTheFolder) {
  const fs::path d = fresh_dir("space") / "not" / "yet";  // the nearest existing ancestor counts
  EXPECT_NO_THROW(require_free_space(d, 1, "one byte"));
  try {
    require_free_space(d, std::uintmax_t(1) << 62, "4.6 EB of meshes");
    FAIL() << "4.6 EB fit on the disk";
  } catch (const IOError& e) {
    EXPECT_EQ(e.path(), d.string());
    EXPECT_NE(std::string(e.what()).find("needs about 4.6 EB for 4.6 EB of meshes"),
              std::string::npos)
        << e.what();
  }
  EXPECT_FALSE(fs::exists(d));
  EXPECT_EQ(format_bytes(812), "812 B");
  EXPECT_EQ(format_bytes(3.44e6), "3.4 MB");
  EXPECT_EQ(format_bytes(5.1e12), "5.1 TB");
}

}  // namespace
}  // namespace bodyshape
