// `bodyshape info` and library_versions(): every library of the build, each with a version.
#include "bodyshape/io/build_info.h"

#include <gtest/gtest.h>

#include <Eigen/Core>
#include <regex>
#include <string>

#include "test_util.h"

namespace bodyshape {
namespace {

TEST(BuildInfo, EveryLibraryOfTheBuildIsListedWithItsVersion) {
  const std::vector<LibraryVersion> libs = library_versions();
  // The libraries CMakeLists.txt links the bodyshape library with (find_package and
  // pkg_check_modules), and the header-only ones it includes.
  for (const char* name :
       {"Eigen", "nlohmann_json", "nanoflann", "Embree", "OpenVDB", "meshoptimizer", "CHOLMOD",
        "libcurl", "OpenSSL", "libzip", "libcsv", "Boost.Math", "OpenMP", "LBFGSpp", "stb"}) {
    bool found = false;
    for (const LibraryVersion& l : libs) {
      if (l.name != name) continue;
      found = true;
      EXPECT_FALSE(l.version.empty()) << name;
      EXPECT_FALSE(l.use.empty()) << name;
    }
    EXPECT_TRUE(found) << name << " is not listed";
  }
  const std::string eigen = std::to_string(EIGEN_WORLD_VERSION) + "." +
                            std::to_string(EIGEN_MAJOR_VERSION) + "." +
                            std::to_string(EIGEN_MINOR_VERSION);
  EXPECT_EQ(libs.front().version, eigen);
  EXPECT_TRUE(std::regex_search(compiler_version(), std::regex("C\\+\\+2[0-9]")))
      << compiler_version();
}

TEST(BuildInfo, CliPrintsEveryLibraryAndVersion) {
  std::string out;
  ASSERT_EQ(testing::run_cli("info", &out), 0) << out;
  EXPECT_NE(out.find("bodyshape " BODYSHAPE_VERSION), std::string::npos) << out;
  for (const LibraryVersion& l : library_versions())
    EXPECT_NE(out.find("  " + l.name + " " + l.version + ": " + l.use + "\n"), std::string::npos)
        << l.name << "\n"
        << out;
  // The tool's own parser, and a version number for every versioned library.
  EXPECT_TRUE(std::regex_search(out, std::regex("CLI11 [0-9]+\\.[0-9]+"))) << out;
  for (const char* name :
       {"Eigen", "nlohmann_json", "Embree", "OpenVDB", "libcurl", "libzip", "libcsv", "nanoflann"})
    EXPECT_TRUE(std::regex_search(out, std::regex(std::string("  ") + name + " [0-9]+\\.[0-9]+")))
        << name << "\n"
        << out;
}

}  // namespace
}  // namespace bodyshape
