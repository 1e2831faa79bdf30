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
