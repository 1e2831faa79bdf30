#include "bodyshape/io/npz.h"

#include <gtest/gtest.h>

#include <cstdlib>
#include <fstream>

#include "bodyshape/core/error.h"
#include "bodyshape/io/atomic_file.h"
#include "test_util.h"

namespace bodyshape {
namespace {

using RowMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

TEST(Npz, RoundTripIsBitExact) {
  testing::TempDir dir;
  RowMatrix a = RowMatrix::Random(7, 3);
  a(0, 0) = 1e-300;
  a(1, 1) = -0.0;
  Eigen::VectorXd v = Eigen::VectorXd::LinSpaced(5, 0, 1);
  Eigen::Matrix<int, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> f(2, 3);
  f << 0, 1, 2, 2, 3, -4;
  NpzWriter w;
  w.add("a", a);
  w.add("v", v, true);
  w.add_int("faces", f);
  w.add_text("meta.json", "{\"k\": 1}");
  w.write(dir / "m.npz");
  NpzReader r(dir / "m.npz");
  EXPECT_EQ(r.array("a").to_double(), a);
  EXPECT_EQ(r.array("v").shape, std::vector<std::int64_t>{5});
  EXPECT_EQ(RowMatrix(r.array("v").to_double()), RowMatrix(v));
  EXPECT_EQ(r.array("faces").to_int().cast<int>(), f);
  EXPECT_EQ(r.text("meta.json"), "{\"k\": 1}");
  EXPECT_THROW(r.array("b"), IOError);
}

TEST(Npz, NumpyLoadsIt) {
  // The model file must open with numpy alone (docs/MODEL.md): ask the system Python.
  if (std::system("/usr/bin/python3 -c 'import numpy' 2>/dev/null") != 0) {
    GTEST_SKIP() << "python3-numpy is not installed (scripts/install-deps.sh installs it)";
  }
  testing::TempDir dir;
  RowMatrix a(2, 3);
  a << 1, 2, 3, 4, 5, 6.5;
  NpzWriter w;
  w.add("a", a);
  w.write(dir / "m.npz");
  const std::string cmd =
      "/usr/bin/python3 -c \"import numpy as np; d = np.load('" + (dir / "m.npz").string() +
      "'); a = d['a']; assert a.shape == (2, 3) and a[1, 2] == 6.5 and a.dtype == np.float64\"";
  EXPECT_EQ(std::system(cmd.c_str()), 0);
}

TEST(Npz, CorruptAndTruncatedArchivesFailCleanly) {
  testing::TempDir dir;
  NpzWriter w;
  w.add("a", RowMatrix::Random(100, 10));
  w.write(dir / "m.npz");
  const std::string bytes = read_text_file(dir / "m.npz");
  const NpzReader original(dir / "m.npz");
  // Every truncation length in a stride, and byte flips through the file: IOError, never a crash.
  int errors = 0, total = 0;
  for (size_t len = 0; len < bytes.size(); len += 97) {
    write_text_atomic(dir / "t.npz", bytes.substr(0, len));
    ++total;
    try {
      NpzReader r(dir / "t.npz");
    } catch (const IOError&) {
      ++errors;
    }
  }
  EXPECT_EQ(errors, total);
  for (size_t pos = 0; pos < bytes.size(); pos += 131) {
    std::string b = bytes;
    b[pos] = static_cast<char>(b[pos] ^ 0x5a);
    write_text_atomic(dir / "f.npz", b);
    try {
      NpzReader r(dir / "f.npz");
      // A flip that survives (e.g. in an unused header field) must still give intact data:
      // the bytes themselves, not only the size (a flip in the deflate stream that inflates to
      // the right length is caught by the CRC only).
      EXPECT_EQ(r.array("a").size(), 1000);
      EXPECT_EQ(r.array("a").data, original.array("a").data) << "flip at byte " << pos;
    } catch (const IOError&) {
    }
  }
  write_text_atomic(dir / "x.npz", "not a zip at all");
  EXPECT_THROW(NpzReader(dir / "x.npz"), IOError);
  EXPECT_THROW(NpzReader(dir / "missing.npz"), IOError);
}

// Every damaged member is reported with the file, the member and a reason a person can act on,
// never libzip's "No error".
TEST(Npz, DamagedMembersAreNamedWithAReason) {
  testing::TempDir dir;
  NpzWriter w;
  w.add("landmark_node_covariance", RowMatrix::Random(200, 20));
  w.write(dir / "m.npz");
  const std::string bytes = read_text_file(dir / "m.npz");
  int member_errors = 0;
  for (size_t pos = 0; pos < bytes.size(); pos += 7) {
    std::string b = bytes;
    b[pos] = static_cast<char>(b[pos] ^ 0x21);
    write_text_atomic(dir / "f.npz", b);
    try {
      NpzReader r(dir / "f.npz");
    } catch (const IOError& e) {
      const std::string m = e.what();
      EXPECT_EQ(e.path(), (dir / "f.npz").string()) << m;
      EXPECT_EQ(m.find("No error"), std::string::npos) << "flip at byte " << pos << ": " << m;
      EXPECT_EQ(m.find("()"), std::string::npos) << "flip at byte " << pos << ": " << m;
      if (m.find("member landmark_node_covariance.npy is corrupt") != std::string::npos) {
        ++member_errors;
        EXPECT_NE(m.find("damaged"), std::string::npos) << m;
      }
    }
  }
  EXPECT_GT(member_errors, 0);
}

TEST(Npz, NpyHeaderValidation) {
  NpyArray a{"<f8", {2, 2}, std::vector<std::uint8_t>(32, 0)};
  auto bytes = encode_npy(a);
  EXPECT_EQ((bytes.size() - 32) % 64, 0u);
  EXPECT_NO_THROW(decode_npy(bytes, "x"));
  bytes.pop_back();
  EXPECT_THROW(decode_npy(bytes, "x"), IOError);
  EXPECT_THROW(encode_npy(NpyArray{"<c16", {1}, std::vector<std::uint8_t>(16)}), InvalidInput);
  EXPECT_THROW(encode_npy(NpyArray{"<f8", {3}, std::vector<std::uint8_t>(16)}), InvalidInput);
}

}  // namespace
}  // namespace bodyshape
