#include "bodyshape/io/atomic_file.h"

#include <gtest/gtest.h>

#include <stdexcept>

#include "bodyshape/core/error.h"
#include "test_util.h"

namespace bodyshape {
namespace {

TEST(AtomicFile, WritesAndReadsBack) {
  testing::TempDir dir;
  const auto p = dir / "sub/out.txt";
  write_text_atomic(p, "hello\n");
  EXPECT_EQ(read_text_file(p), "hello\n");
}

TEST(AtomicFile, FailingWriterLeavesNoFileAndKeepsOldContents) {
  testing::TempDir dir;
  const auto p = dir / "out.txt";
  EXPECT_THROW(write_file_atomic(p,
                                 [](std::ostream& o) {
                                   o << "partial";
                                   throw std::runtime_error("boom");
                                 }),
               std::runtime_error);
  EXPECT_FALSE(std::filesystem::exists(p));
  write_text_atomic(p, "old");
  EXPECT_THROW(write_file_atomic(p,
                                 [](std::ostream& o) {
                                   o << "new partial";
                                   throw std::runtime_error("boom");
                                 }),
               std::runtime_error);
  EXPECT_EQ(read_text_file(p), "old");
  // No temporaries left behind.
  int n = 0;
  for ([[maybe_unused]] auto& e : std::filesystem::directory_iterator(dir.path())) ++n;
  EXPECT_EQ(n, 1);
}

// A target that is a folder, or below a file, is named before the writer runs (not as a failed
// rename after all the work).
TEST(AtomicFile, TargetThatIsAFolderIsNamedBeforeWriting) {
  testing::TempDir dir;
  std::filesystem::create_directories(dir / "taken");
  bool called = false;
  const auto writer = [&](std::ostream& o) {
    called = true;
    o << "x";
  };
  try {
    write_file_atomic(dir / "taken", writer);
    FAIL();
  } catch (const IOError& e) {
    EXPECT_EQ(e.path(), (dir / "taken").string());
    EXPECT_NE(std::string(e.what()).find("is a folder"), std::string::npos) << e.what();
    EXPECT_EQ(std::string(e.what()).find("rename"), std::string::npos) << e.what();
  }
  write_text_atomic(dir / "file", "x");
  try {
    write_file_atomic(dir / "file" / "below.txt", writer);
    FAIL();
  } catch (const IOError& e) {
    EXPECT_EQ(e.path(), (dir / "file" / "below.txt").string());
    EXPECT_NE(std::string(e.what()).find("is a file, not a folder"), std::string::npos) << e.what();
  }
  EXPECT_FALSE(called);
  EXPECT_TRUE(std::filesystem::is_directory(dir / "taken"));
}

TEST(AtomicFile, MissingFileNamesThePath) {
  try {
    read_text_file("/nonexistent/dir/file.txt");
    FAIL();
  } catch (const IOError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/dir/file.txt: no such file"),
              std::string::npos);
  }
}

}  // namespace
}  // namespace bodyshape
