// The command-line tool's options: every numeric option has a range and refuses NaN and
// infinity by name, an option that takes a list does not swallow the positional arguments, and
// a generator refuses an output its disk cannot hold. Each case runs the built tool.
#include <gtest/gtest.h>

#include <filesystem>
#include <string>
#include <vector>

#include "bodyshape/io/mesh_io.h"
#include "bodyshape/mesh/primitives.h"
#include "test_util.h"

namespace bodyshape {
namespace {

namespace fs = std::filesystem;
using testing::run_cli;

bool mentions(const std::string& text, const std::string& word) {
  return text.find(word) != std::string::npos;
}

struct BadOption {
  std::string command;  // the command line before the option
  std::string option;
  std::vector<std::string> values;
};

TEST(CliOptions, NumericOptionsRefuseOutOfRangeNanAndInfinityByName) {
  const testing::TempDir tmp;
  write_ply(tmp / "box.ply", box({0, 0, 0}, {0.3, 1.7, 0.2}));
  const std::string box = (tmp / "box.ply").string();
  const std::string out = (tmp / "out").string();
  const std::vector<BadOption> cases = {
      {"mesh info " + box, "--scale", {"nan", "inf", "0", "-1", "1e300"}},
      {"render " + box + " --out " + out + ".png", "--scan-opacity", {"nan", "-0.5", "2"}},
      {"render " + box + " --out " + out + ".png", "--width", {"0", "100000", "nan"}},
      {"render " + box + " --out " + out + ".png", "--height", {"-5", "100000"}},
      {"report " + out, "--scan-opacity", {"nan", "inf"}},
      {"report " + out, "--max-rows", {"0", "nan"}},
      {"report " + out, "--frames", {"-1", "100000"}},
      {"synth database --out " + out, "--random-fraction", {"nan", "1.5"}},
      {"synth database --out " + out, "--subjects", {"0", "100001"}},
      {"synth scan --out " + out, "--voxel", {"nan", "inf", "0"}},
      {"synth scan --out " + out, "--decimate", {"50", "-1", "nan", "1e9"}},
      {"synth sequence --out " + out, "--decimate", {"1"}},
      {"eval E4 --out " + out, "--decimate", {"99", "-5"}},
      {"synth sequence --out " + out, "--frames", {"0", "100000"}},
      {"demo --out " + out, "--voxel", {"nan", "1"}},
      {"eval E1 --out " + out, "--voxel", {"nan"}},
      {"bench fit --out " + out, "--subjects", {"0", "100000"}},
      {"bench fit --out " + out, "--postures", {"0", "100000"}},
      {"train --database " + tmp.path().string() + " --out " + out + ".npz",
       "--variance",
       {"nan", "inf", "1.5"}},
  };
  for (const BadOption& c : cases) {
    for (const std::string& v : c.values) {
      std::string text;
      const std::string args = c.command + " " + c.option + " " + v;
      EXPECT_NE(run_cli(args, &text), 0) << args;
      EXPECT_TRUE(mentions(text, c.option)) << args << "\n" << text;
      EXPECT_FALSE(mentions(text, "internal error")) << args << "\n" << text;
      EXPECT_FALSE(mentions(text, "options.")) << args << "\n" << text;  // a library field
    }
  }
  EXPECT_FALSE(fs::exists(tmp / "out"));
  EXPECT_FALSE(fs::exists(tmp / "out.png"));
}

TEST(CliOptions, HelpStatesTheRangesOfTheOptions) {
  std::string text;
  ASSERT_EQ(run_cli("fit --help", &text), 0);
  EXPECT_TRUE(mentions(text, "FLOAT in [0.001 - 1]")) << text;  // --max-landmark-distance
  ASSERT_EQ(run_cli("render --help", &text), 0);
  EXPECT_TRUE(mentions(text, "INT in [16 - 4096]")) << text;
  ASSERT_EQ(run_cli("mesh info --help", &text), 0);
  EXPECT_TRUE(mentions(text, "FLOAT in [1e-06 - 1e+06]")) << text;
}

TEST(CliOptions, RenderViewsDoNotSwallowTheMeshes) {
  const testing::TempDir tmp;
  write_ply(tmp / "box.ply", box({0, 0, 0}, {0.3, 1.7, 0.2}));
  std::string text;
  // The mesh after --views is a mesh, not a view.
  EXPECT_EQ(run_cli("render --views left " + (tmp / "box.ply").string() + " --out " +
                        (tmp / "a.png").string() + " --width 32 --height 48",
                    &text),
            0)
      << text;
  EXPECT_TRUE(fs::is_regular_file(tmp / "a.png")) << text;
  // Several views, comma separated; an unknown one is named.
  EXPECT_EQ(run_cli("render --views front,back " + (tmp / "box.ply").string() + " --out " +
                        (tmp / "b.png").string() + " --width 32 --height 48",
                    &text),
            0)
      << text;
  EXPECT_NE(run_cli("render --views top " + (tmp / "box.ply").string() + " --out " +
                        (tmp / "c.png").string(),
                    &text),
            0);
  EXPECT_TRUE(mentions(text, "--views")) << text;
  EXPECT_TRUE(mentions(text, "top")) << text;
  EXPECT_FALSE(fs::exists(tmp / "c.png"));
}

TEST(CliOptions, OutputThatIsAFolderIsNamedNotAFailedRename) {
  const testing::TempDir tmp;
  write_ply(tmp / "box.ply", box({0, 0, 0}, {0.3, 1.7, 0.2}));
  fs::create_directories(tmp / "picture.png");
  std::string text;
  EXPECT_EQ(run_cli("render " + (tmp / "box.ply").string() + " --out " +
                        (tmp / "picture.png").string() + " --width 32 --height 48",
                    &text),
            1);
  EXPECT_TRUE(mentions(text, (tmp / "picture.png").string() + ": is a folder")) << text;
  EXPECT_FALSE(mentions(text, "rename")) << text;
}

TEST(CliOptions, SynthDatabaseRefusesWhatTheDiskCannotHold) {
  const testing::TempDir tmp;
  std::string text;
  // 10⁸ meshes: petabytes. Refused at once, before the first mesh, naming the folder.
  EXPECT_EQ(run_cli("synth database --subjects 100000 --postures 1000 --resolution "
                    "proxy:female1605 --assets " +
                        testing::makehuman_dir().string() + " --out " + (tmp / "db").string(),
                    &text),
            1)
      << text;
  EXPECT_TRUE(mentions(text, (tmp / "db").string())) << text;
  EXPECT_TRUE(mentions(text, "100000000 meshes")) << text;
  EXPECT_TRUE(mentions(text, "free")) << text;
  EXPECT_FALSE(fs::exists(tmp / "db/meshes"));
}

}  // namespace
}  // namespace bodyshape
