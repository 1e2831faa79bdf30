// Dispatch by extension, and the fuzz-style robustness test of every reader: truncated files
// and random byte mutations must give either a valid mesh or an IOError, never a crash (run
// under ASan/UBSan: -DBODYSHAPE_SANITIZE=ON) and never another exception type.

#include <gtest/gtest.h>

#include <fstream>
#include <random>
#include <string>
#include <vector>

#include "bodyshape/core/error.h"
#include "bodyshape/io/atomic_file.h"
#include "bodyshape/io/mesh_io.h"
#include "io/mesh_test_util.h"
#include "test_util.h"

namespace bodyshape {
namespace {

TEST(MeshIo, DispatchesByExtensionCaseInsensitively) {
  testing::TempDir dir;
  const Mesh m = testing::random_mesh(21, 50, 80, true, true);
  write_mesh(dir / "a.PLY", m);
  testing::expect_same_mesh(m, read_mesh(dir / "a.PLY"));
  // write_mesh(.ply) is binary little-endian.
  EXPECT_NE(read_text_file(dir / "a.PLY").find("format binary_little_endian"), std::string::npos);
  write_mesh(dir / "b.OBJ", m);
  Mesh no_colors = m;
  no_colors.C.resize(0, 3);  // OBJ carries no colours
  testing::expect_same_mesh(no_colors, read_mesh(dir / "b.OBJ"));
  // The extension decides, not the contents: OBJ text under a .ply name is not a PLY file.
  std::filesystem::copy_file(dir / "b.OBJ", dir / "c.ply");
  testing::expect_io_error([&] { read_mesh(dir / "c.ply"); }, (dir / "c.ply").string(),
                           "not a PLY file");
  testing::expect_io_error([&] { read_mesh(dir / "x.stl"); }, "x.stl",
                           "unknown mesh file extension '.stl'");
  testing::expect_io_error([&] { write_mesh(dir / "x", m); }, "x", "unknown mesh file extension");
  EXPECT_FALSE(std::filesystem::exists(dir / "x"));
  testing::expect_io_error([&] { read_mesh(dir / "missing.obj"); }, "missing.obj", "no such file");
}

/// Checks the invariants every successfully read mesh must satisfy.
void expect_valid(const Mesh& m, const std::string& what) {
  ASSERT_GT(m.V.rows(), 0) << what;
  EXPECT_TRUE(m.V.allFinite()) << what;
  if (m.F.rows() > 0) {
    EXPECT_GE(m.F.minCoeff(), 0) << what;
    EXPECT_LT(m.F.maxCoeff(), m.V.rows()) << what;
  }
  EXPECT_TRUE(m.N.rows() == 0 || m.N.rows() == m.V.rows()) << what;
  EXPECT_TRUE(m.N.allFinite()) << what;
  EXPECT_TRUE(m.C.rows() == 0 || m.C.rows() == m.V.rows()) << what;
}

/// Feeds `bytes` to every reader. Returns how many readers accepted it.
int feed_all_readers(const std::filesystem::path& file, const std::string& bytes,
                     const std::string& what) {
  // A fresh file each time, removed afterwards: truncating and rewriting one file makes ext4
  // flush it to disk every time (auto_da_alloc), which is slow.
  {
    std::ofstream out(file, std::ios::binary | std::ios::trunc);
    out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  }
  struct Remove {
    const std::filesystem::path& p;
    ~Remove() {
      std::error_code ec;
      std::filesystem::remove(p, ec);
    }
  } remove{file};
  int accepted = 0;
  const auto guarded = [&](const char* reader, const auto& read) {
    try {
      read();
      ++accepted;
    } catch (const IOError&) {
      // the expected outcome for a broken file
    } catch (const std::exception& e) {
      ADD_FAILURE() << reader << " threw a non-IOError on " << what << ": " << e.what();
    } catch (...) {
      ADD_FAILURE() << reader << " threw a non-std exception on " << what;
    }
  };
  guarded("read_obj", [&] {
    const ObjData d = read_obj(file);
    expect_valid(d.mesh, what);
    ASSERT_EQ(d.face_group.size(), d.mesh.F.rows()) << what;
    ASSERT_EQ(d.face_source.size(), d.mesh.F.rows()) << what;
    for (Eigen::Index t = 0; t < d.face_group.size(); ++t) {
      ASSERT_GE(d.face_group[t], 0) << what;
      ASSERT_LT(d.face_group[t], static_cast<int>(d.group_names.size())) << what;
    }
  });
  guarded("read_ply", [&] { expect_valid(read_ply(file), what); });
  guarded("read_ply(scale)", [&] { expect_valid(read_ply(file, {.scale = 1e300}), what); });
  return accepted;
}

/// Valid files of every format and variant, small so that all their truncations stay fast.
std::vector<std::pair<std::string, std::string>> seed_files(const testing::TempDir& dir) {
  std::vector<std::pair<std::string, std::string>> seeds;
  const Mesh plain = testing::random_mesh(31, 12, 16, false, false);
  const Mesh full = testing::random_mesh(32, 12, 16, true, true);
  write_obj(dir / "s1.obj", full);
  seeds.emplace_back("obj with normals", read_text_file(dir / "s1.obj"));
  seeds.emplace_back("obj by hand",
                     "# hand\nmtllib a.mtl\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\r\nvt 0 0\n"
                     "vt 1 1\nvn 0 0 1\ng body\nusemtl m\ns 1\nf 1/1/1 2/2/1 3/1/1 4/2/1\n"
                     "o other\nf -4//1 -2//1 -1//1\nf 1/1 3/2 4/1\n");
  write_ply(dir / "s2.ply", full, PlyFormat::kAscii);
  seeds.emplace_back("ply ascii", read_text_file(dir / "s2.ply"));
  write_ply(dir / "s3.ply", full, PlyFormat::kBinaryLittleEndian);
  seeds.emplace_back("ply binary with normals and colours", read_text_file(dir / "s3.ply"));
  write_ply(dir / "s4.ply", plain, PlyFormat::kBinaryLittleEndian);
  seeds.emplace_back("ply binary", read_text_file(dir / "s4.ply"));
  seeds.emplace_back("ply ascii with lists and extra elements",
                     "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\n"
                     "property list uchar int tags\nproperty float y\nproperty float z\n"
                     "property uchar red\nproperty uchar green\nproperty uchar blue\n"
                     "element face 2\nproperty list uchar int vertex_indices\n"
                     "element edge 1\nproperty list uint8 int ends\nend_header\n"
                     "0 0 0 0 1 2 3\n1 2 5 6 0 0 4 5 6\n1 0 1 0 7 8 9\n0 1 9 1 0 1 2 3\n"
                     "4 0 1 2 3\n3 0 2 3\n2 0 3\n");
  return seeds;
}

TEST(MeshIoFuzz, TruncatedAndMutatedFilesGiveAMeshOrAnIOError) {
  testing::TempDir dir;
  const auto seeds = seed_files(dir);
  const auto file = dir / "fuzz.bin";
  std::mt19937_64 rng(20140101);
  int cases = 0;
  int accepted = 0;

  // Every seed must itself be accepted by the reader of its format.
  for (const auto& [name, bytes] : seeds) {
    const bool is_obj = name.rfind("obj", 0) == 0;
    const auto p = dir / (is_obj ? "seed.obj" : "seed.ply");
    write_text_atomic(p, bytes);
    EXPECT_NO_THROW(read_mesh(p)) << name;
  }

  // Truncations: every length up to 400 bytes, then a stride so each file gives ~400 cases.
  for (const auto& [name, bytes] : seeds) {
    const std::size_t stride = std::max<std::size_t>(1, (bytes.size() - 400) / 400 + 1);
    for (std::size_t len = 0; len < bytes.size(); len += len < 400 ? 1 : stride) {
      accepted += feed_all_readers(file, bytes.substr(0, len),
                                   name + " truncated to " + std::to_string(len) + " bytes");
      ++cases;
      if (::testing::Test::HasFailure()) return;
    }
  }

  // Mutations: random byte changes, insertions, deletions and inserted troublesome tokens.
  const std::vector<std::string> tokens = {"-",
                                           "/",
                                           "//",
                                           "\n",
                                           "\r",
                                           " ",
                                           "nan",
                                           "inf",
                                           "-1",
                                           "0",
                                           "4294967295",
                                           "1e999",
                                           "9",
                                           "255",
                                           "f",
                                           "v",
                                           "#",
                                           "3 ",
                                           "\0",
                                           "end_header\n",
                                           "element vertex 99\n",
                                           "property list uchar int vertex_indices\n",
                                           "property double x\n",
                                           "-2147483648"};
  std::uniform_int_distribution<int> byte(0, 255);
  for (int round = 0; round < 2000; ++round) {
    const auto& [name, original] = seeds[static_cast<std::size_t>(round) % seeds.size()];
    std::string bytes = original;
    const int edits = 1 + static_cast<int>(rng() % 4);
    for (int e = 0; e < edits; ++e) {
      const std::size_t at = rng() % (bytes.size() + 1);
      switch (rng() % 4) {
        case 0:
          if (at < bytes.size()) bytes[at] = static_cast<char>(byte(rng));
          break;
        case 1:
          bytes.insert(bytes.begin() + static_cast<std::ptrdiff_t>(at),
                       static_cast<char>(byte(rng)));
          break;
        case 2:
          if (at < bytes.size()) bytes.erase(at, 1 + rng() % 8);
          break;
        default:
          bytes.insert(at, tokens[rng() % tokens.size()]);
      }
    }
    accepted += feed_all_readers(file, bytes, name + " mutation round " + std::to_string(round));
    ++cases;
    if (::testing::Test::HasFailure()) return;
  }
  // Both outcomes must occur, or the test exercises nothing (a reader that rejects everything
  // would pass the loop above).
  EXPECT_GT(accepted, 100);
  EXPECT_LT(accepted, 3 * cases);
  RecordProperty("cases", cases);
  RecordProperty("accepted", accepted);
  std::printf("[ fuzz     ] %d files, %d reader calls accepted of %d\n", cases, accepted,
              3 * cases);
}

}  // namespace
}  // namespace bodyshape
