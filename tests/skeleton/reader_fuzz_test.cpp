// Fuzz-style robustness of the skeleton module's readers: every truncation and random byte
// mutations of valid files either parse or throw IOError — never crash, hang or throw anything
// else.
#include <gtest/gtest.h>

#include <random>

#include "bodyshape/core/error.h"
#include "bodyshape/io/atomic_file.h"
#include "bodyshape/skeleton/bvh.h"
#include "bodyshape/skeleton/makehuman_rig.h"
#include "test_util.h"

namespace bodyshape {
namespace {

template <typename Read>
void fuzz(const std::string& valid, const std::filesystem::path& file, Read read, int mutations) {
  int parsed = 0, rejected = 0;
  auto attempt = [&](const std::string& text) {
    write_text_atomic(file, text);
    try {
      read();
      ++parsed;
    } catch (const IOError& e) {
      ++rejected;
      EXPECT_NE(std::string(e.what()).find(file.filename().string()), std::string::npos)
          << e.what();
    }
  };
  attempt(valid);
  for (size_t n = 0; n < valid.size(); n += 3) attempt(valid.substr(0, n));
  std::mt19937_64 rng(123);
  std::uniform_int_distribution<size_t> pos(0, valid.size() - 1);
  std::uniform_int_distribution<int> byte(0, 255);
  for (int i = 0; i < mutations; ++i) {
    std::string t = valid;
    for (int k = 0; k < 3; ++k) t[pos(rng)] = static_cast<char>(byte(rng));
    attempt(t);
  }
  EXPECT_GT(rejected, 0);
  EXPECT_GT(parsed, 0);
}

TEST(SkeletonReaderFuzz, BvhNeverCrashes) {
  testing::TempDir dir;
  const std::string valid = std::string(
      "HIERARCHY\nROOT a\n{\n OFFSET 0 1 0\n CHANNELS 6 Xposition Yposition Zposition "
      "Zrotation Xrotation Yrotation\n JOINT b\n {\n  OFFSET 0 -1 0\n  CHANNELS 3 Zrotation "
      "Xrotation Yrotation\n  End Site\n  {\n   OFFSET 0 -1 0\n  }\n }\n}\nMOTION\nFrames: 2\n"
      "Frame Time: 0.04\n0 1 0 10 20 30 1 2 3\n0 1 0 0 0 0 4 5 6\n");
  fuzz(
      valid, dir / "f.bvh", [&] { read_bvh(dir / "f.bvh"); }, 150);
}

TEST(SkeletonReaderFuzz, RigFilesNeverCrash) {
  testing::TempDir dir;
  const std::string skel = R"({"bones": {"root": {"head": "h", "tail": "t", "parent": null},
    "c": {"head": "t", "tail": "u", "parent": "root"}}, "joints": {"h": [0], "t": [1, 2], "u": [3]}})";
  const std::string weights =
      R"({"weights": {"root": [[0, 1.0], [1, 0.5]], "c": [[1, 0.5], [3, 1]]}})";
  write_text_atomic(dir / "w.mhw", weights);
  fuzz(
      skel, dir / "s.mhskel", [&] { read_makehuman_rig(dir / "s.mhskel", dir / "w.mhw", 5); }, 100);
  write_text_atomic(dir / "s.mhskel", skel);
  fuzz(
      weights, dir / "w.mhw", [&] { read_makehuman_rig(dir / "s.mhskel", dir / "w.mhw", 5); }, 100);
}

}  // namespace
}  // namespace bodyshape
