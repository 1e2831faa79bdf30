// Paths listed in a folder's files stay inside the folder: absolute paths, "..", and symbolic
// links out of it are refused, naming the listing file.
#include "bodyshape/io/folder_path.h"

#include <gtest/gtest.h>

#include <fstream>

#include "bodyshape/core/error.h"
#include "test_util.h"

namespace bodyshape {
namespace {

namespace fs = std::filesystem;

TEST(FolderPath, InsideIsComponentWise) {
  const testing::TempDir tmp;
  fs::create_directories(tmp / "db/meshes");
  fs::create_directories(tmp / "dbx");
  EXPECT_TRUE(is_inside(tmp / "db/meshes/a.ply", tmp / "db"));
  EXPECT_TRUE(is_inside(tmp / "db/new/b.ply", tmp / "db"));  // need not exist
  EXPECT_TRUE(is_inside(tmp / "db/./meshes/../a.ply", tmp / "db"));
  EXPECT_FALSE(is_inside(tmp / "dbx/a.ply", tmp / "db"));  // a sibling sharing the prefix
  EXPECT_FALSE(is_inside(tmp / "db", tmp / "db"));
  EXPECT_FALSE(is_inside(tmp / "db/../a.ply", tmp / "db"));
  EXPECT_FALSE(is_inside("/etc/passwd", tmp / "db"));
}

TEST(FolderPath, EscapingEntriesAreRefusedNamingTheListing) {
  const testing::TempDir tmp;
  fs::create_directories(tmp / "db/meshes");
  std::ofstream(tmp / "secret.ply") << "ply";
  fs::create_directory_symlink(tmp.path(), tmp / "db/up");
  const fs::path listing = tmp / "db/database.json";
  EXPECT_EQ(path_inside(tmp / "db", "meshes/s0000_p00.ply", listing),
            tmp / "db/meshes/s0000_p00.ply");
  for (const std::string bad :
       {std::string("/etc/passwd"), (tmp / "secret.ply").string(), std::string("../secret.ply"),
        std::string("meshes/../../x.ply"), std::string("up/secret.ply"), std::string("")}) {
    try {
      path_inside(tmp / "db", bad, listing);
      ADD_FAILURE() << "accepted: " << bad;
    } catch (const IOError& e) {
      EXPECT_EQ(e.path(), listing.string()) << bad;
      EXPECT_NE(std::string(e.what()).find("\"" + bad + "\""), std::string::npos) << e.what();
    }
  }
}

}  // namespace
}  // namespace bodyshape
