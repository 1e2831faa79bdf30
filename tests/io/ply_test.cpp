#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <bit>
#include <cstdint>
#include <cstring>
#include <limits>
#include <string>

#include "bodyshape/core/error.h"
#include "bodyshape/io/atomic_file.h"
#include "bodyshape/io/mesh_io.h"
#include "io/mesh_test_util.h"
#include "test_util.h"

namespace bodyshape {
namespace {

using testing::expect_io_error;

/// Builds binary PLY bodies byte by byte, in either byte order, independently of the writer.
struct Bytes {
  bool big_endian = false;
  std::string data;
  template <class T>
  Bytes& put(T value) {
    auto b = std::bit_cast<std::array<char, sizeof(T)>>(value);
    if (big_endian != (std::endian::native == std::endian::big)) std::reverse(b.begin(), b.end());
    data.append(b.data(), b.size());
    return *this;
  }
};

Mesh read_ply_text(const testing::TempDir& dir, const std::string& text,
                   const MeshReadOptions& options = {}) {
  const auto p = dir / "m.ply";
  write_text_atomic(p, text);
  return read_ply(p, options);
}

TEST(Ply, RoundTripBinaryAndAsciiIsBitExact) {
  testing::TempDir dir;
  for (const PlyFormat format : {PlyFormat::kBinaryLittleEndian, PlyFormat::kAscii}) {
    for (std::uint64_t seed = 1; seed <= 4; ++seed) {
      const Mesh m = testing::random_mesh(seed, 300, 500, seed % 2 == 0, seed >= 3);
      const auto p = dir / "rt.ply";
      write_ply(p, m, format);
      const Mesh r = read_ply(p);
      SCOPED_TRACE(format == PlyFormat::kAscii ? "ascii" : "binary");
      testing::expect_same_mesh(m, r);
      EXPECT_EQ(r.has_normals(), seed % 2 == 0);
      EXPECT_EQ(r.has_colors(), seed >= 3);
    }
  }
}

TEST(Ply, BinaryFileHasTheDeclaredLayout) {
  // x y z as double, one uchar count + 3 int32 per face: the exact size proves the types.
  testing::TempDir dir;
  const Mesh m = testing::random_mesh(11, 10, 7, false, false);
  const auto p = dir / "b.ply";
  write_ply(p, m);
  const std::string data = read_text_file(p);
  const std::size_t header_end = data.find("end_header\n") + std::strlen("end_header\n");
  EXPECT_EQ(data.size() - header_end, 10u * 24 + 7u * 13);
  EXPECT_NE(data.find("format binary_little_endian 1.0"), std::string::npos);
  EXPECT_NE(data.find("property double x"), std::string::npos);
}

TEST(Ply, AsciiWithExtraPropertiesAliasesQuadsAndOtherElements) {
  testing::TempDir dir;
  const Mesh m = read_ply_text(dir,
                               "ply\r\n"
                               "format ascii 1.0\r\n"
                               "comment made by hand\r\n"
                               "obj_info nothing\r\n"
                               "element vertex 4\r\n"
                               "property float32 x\r\n"
                               "property int16 confidence\r\n"
                               "property float y\r\n"
                               "property list uint8 int32 tags\r\n"
                               "property double z\r\n"
                               "property uint8 red\r\n"
                               "property uchar green\r\n"
                               "property uchar blue\r\n"
                               "property uchar alpha\r\n"
                               "element face 2\r\n"
                               "property uchar flags\r\n"
                               "property list uchar uint vertex_index\r\n"
                               "element edge 1\r\n"
                               "property int vertex1\r\n"
                               "property int vertex2\r\n"
                               "end_header\r\n"
                               "0 -5 0 0 0.5 1 2 3 255\r\n"
                               "1 7 0 2 10 20 0.25 4 5 6 255\r\n"
                               "1 1 1 0 0 7 8 9 255\r\n"
                               "+0 1 1 1 1 0 10 11 12 255\r\n"
                               "1 4 0 1 2 3\r\n"
                               "0 3 3 2 1\r\n"
                               "0 1\r\n");
  ASSERT_EQ(m.V.rows(), 4);
  EXPECT_EQ(m.V.row(0), Eigen::RowVector3d(0, 0, 0.5));
  EXPECT_EQ(m.V.row(1), Eigen::RowVector3d(1, 0, 0.25));
  EXPECT_EQ(m.V.row(3), Eigen::RowVector3d(0, 1, 0));
  ASSERT_EQ(m.C.rows(), 4);
  EXPECT_EQ(int(m.C(1, 0)), 4);
  EXPECT_EQ(int(m.C(3, 2)), 12);
  EXPECT_EQ(m.N.rows(), 0);
  // The quad splits as (v0 v1 v2), (v0 v2 v3).
  EXPECT_EQ(m.F, (Faces(3, 3) << 0, 1, 2, 0, 2, 3, 3, 2, 1).finished());
}

TEST(Ply, BinaryLittleAndBigEndianWithMixedTypes) {
  testing::TempDir dir;
  for (const bool big : {false, true}) {
    const std::string header = std::string("ply\nformat ") +
                               (big ? "binary_big_endian" : "binary_little_endian") +
                               " 1.0\n"
                               "element vertex 3\n"
                               "property float x\nproperty double y\nproperty short z\n"
                               "property list ushort char junk\n"
                               "property float nx\nproperty float ny\nproperty float nz\n"
                               "property float red\nproperty float green\nproperty float blue\n"
                               "element material 2\nproperty uint a\nproperty double b\n"
                               "element face 1\n"
                               "property list int ushort vertex_indices\n"
                               "element edge 2\nproperty list uchar int ends\n"
                               "end_header\n";
    Bytes b{big, header};
    for (int v = 0; v < 3; ++v) {
      b.put(float(v) + 0.5f).put(double(-v) / 3.0).put(std::int16_t(-300 * v));
      b.put(std::uint16_t(v));  // junk list of v chars
      for (int j = 0; j < v; ++j) b.put(std::int8_t(j));
      b.put(0.0f).put(0.0f).put(1.0f);
      b.put(0.0f).put(0.5f).put(1.0f);
    }
    b.put(std::uint32_t(9)).put(1.0).put(std::uint32_t(8)).put(2.0);
    b.put(std::int32_t(3)).put(std::uint16_t(2)).put(std::uint16_t(1)).put(std::uint16_t(0));
    b.put(std::uint8_t(2)).put(std::int32_t(0)).put(std::int32_t(1));
    b.put(std::uint8_t(1)).put(std::int32_t(2));
    const Mesh m = read_ply_text(dir, b.data);
    SCOPED_TRACE(big ? "big endian" : "little endian");
    ASSERT_EQ(m.V.rows(), 3);
    EXPECT_EQ(m.V(2, 0), 2.5);
    EXPECT_EQ(m.V(1, 1), -1.0 / 3.0);
    EXPECT_EQ(m.V(2, 2), -600.0);
    ASSERT_EQ(m.N.rows(), 3);
    EXPECT_EQ(m.N.row(1), Eigen::RowVector3d(0, 0, 1));
    ASSERT_EQ(m.C.rows(), 3);
    EXPECT_EQ(int(m.C(0, 1)), 128);  // 0.5 * 255 rounded
    EXPECT_EQ(int(m.C(0, 2)), 255);
    EXPECT_EQ(m.F, (Faces(1, 3) << 2, 1, 0).finished());
  }
}

TEST(Ply, ScaleOptionAndPointClouds) {
  testing::TempDir dir;
  const Mesh m =
      read_ply_text(dir,
                    "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\n"
                    "property float z\nend_header\n10 20 30\n1 2 3\n",
                    {.scale = 0.1});
  EXPECT_EQ(m.V(0, 2), 30.0 * 0.1);
  EXPECT_EQ(m.F.rows(), 0);
  // An empty face element needs no index list.
  const Mesh m2 =
      read_ply_text(dir,
                    "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\n"
                    "property float z\nelement face 0\nend_header\n1 2 3\n");
  EXPECT_EQ(m2.V.rows(), 1);
  EXPECT_EQ(m2.F.rows(), 0);
}

TEST(Ply, MalformedFilesGetSpecificErrors) {
  testing::TempDir dir;
  const auto p = dir / "bad.ply";
  const auto check = [&](const std::string& text, const std::string& phrase,
                         const MeshReadOptions& o = {}) {
    write_text_atomic(p, text);
    expect_io_error([&] { read_ply(p, o); }, p.string(), phrase);
  };
  const std::string xyz = "property float x\nproperty float y\nproperty float z\n";
  const std::string ascii3 = "ply\nformat ascii 1.0\nelement vertex 3\n" + xyz;
  const std::string face = "element face 1\nproperty list uchar int vertex_indices\n";
  const std::string body3 = "end_header\n0 0 0\n1 0 0\n0 1 0\n";

  check("", "empty file");
  check("plx\nformat ascii 1.0\n", ":1: not a PLY file");
  check("ply\nformat ascii 1.0\nelement vertex 3\n", "no end_header line");
  check("ply\nformat binary_middle_endian 1.0\nend_header\n",
        ":2: unknown PLY format 'binary_middle_endian'");
  check("ply\nformat ascii 1.0\nelement vertex 1\nproperty float128 x\nend_header\n",
        ":4: unknown property type 'float128'");
  check("ply\nformat ascii 1.0\nelement face 1\nproperty list float int vertex_indices\n",
        "list count type 'float' is not an integer type");
  check("ply\nformat ascii 1.0\nelement vertex 1x\n", "malformed count '1x'");
  check("ply\nformat ascii 1.0\nelement vertex -2\n", "negative count");
  check("ply\nformat ascii 1.0\nelement vertex 99999999999999999999999\n",
        "more than options.max_elements");
  check(ascii3 + body3, ":3: element 'vertex' declares 3 items, more than options.max_elements (2)",
        {.max_elements = 2});
  check("ply\nformat ascii 1.0\nproperty float x\n", "a property line before any element");
  check("ply\nformat ascii 1.0\nelement vertex 1\nelement vertex 1\n", "declared twice");
  check("ply\nformat ascii 1.0\nbogus line\nend_header\n", ":3: unknown header line");
  check("ply\nelement vertex 0\nend_header\n", "no format line");
  check("ply\nformat ascii 1.0\nelement face 0\n" + std::string("end_header\n"),
        "no vertex element");
  check(
      "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nend_header\n"
      "1 2\n",
      "the vertex element has no 'z' property");
  check(ascii3 + "element face 1\nproperty list uchar int corners\n" + body3 + "3 0 1 2\n",
        "no vertex_indices (or vertex_index) list");
  // ASCII with fewer elements than declared, a face index out of range, NaN/Inf, bad numbers.
  check(ascii3 + face + "end_header\n0.0000 0 0\n1.0000 0 0\n",
        ":12: truncated: the file ends in vertex 2 of the 3 the header declares");
  check(ascii3 + face + body3 + "3 0 1 3\n",
        ":13: face 0 references vertex 3 but the file has 3 vertices");
  check(ascii3 + face + body3 + "3 0 -1 2\n", "face 0 references vertex -1 but the file has 3");
  check(ascii3 + face + body3 + "5 0 1 2 0 1\n",
        "face 0 has 5 vertices; only triangles and quads are supported");
  check(ascii3 + face + body3 + "2 0 1\n", "face 0 has 2 vertices");
  check(ascii3 + face + "end_header\n0 0 0\n1 nan 0\n0 1 0\n3 0 1 2\n",
        ":11: vertex 1 has a non-finite y (nan)");
  check(ascii3 + face + "end_header\n0 0 0\n1 0 0\n0 1 -inf\n3 0 1 2\n",
        "vertex 2 has a non-finite z");
  check(ascii3 + face + "end_header\n0 0 0\n1 0 0\n0 1e 0\n3 0 1 2\n",
        ":12: malformed number '1e' in vertex 2");
  check(ascii3 + face + body3 + "3 0 1 2.0\n", ":13: malformed int '2.0' in face 0");
  check(ascii3 + "property uchar red\n" + "end_header\n0 0 0 1\n1 0 0 300\n0 1 0 2\n",
        "value '300' does not fit its type uchar in vertex 1");
  check(ascii3 + face + body3 + "3 0 1 2\n7\n", ":14: unexpected data '7' after the last element");
  check(ascii3 + "end_header\n0 0 0\n1 0 0\n",
        "element 'vertex' declares 3 items of 3 values but only 12 bytes follow the header");

  // Binary: a count that cannot fit the file, truncation, NaN, index out of range.
  const std::string bin3 = "ply\nformat binary_little_endian 1.0\nelement vertex 3\n" + xyz + face;
  Bytes good{false, bin3 + "end_header\n"};
  for (int v = 0; v < 3; ++v) good.put(float(v)).put(1.0f).put(2.0f);
  good.put(std::uint8_t(3)).put(0).put(1).put(2);
  ASSERT_NO_THROW(read_ply_text(dir, good.data));
  check("ply\nformat binary_little_endian 1.0\nelement vertex 50000000\n" + xyz + "end_header\n" +
            std::string(100, '\0'),
        "element 'vertex' declares 50000000 items of at least 12 bytes but only 100 bytes");
  check(good.data.substr(0, good.data.size() - 13),
        "element 'face' declares 1 items of at least 1 bytes but only 0 bytes");
  check(good.data.substr(0, good.data.size() - 2),
        "truncated: the file ends in face 0 of the 1 the header declares");
  check(good.data + "x", "1 bytes follow the last element");
  Bytes nan{false, bin3 + "end_header\n"};
  nan.put(0.0f).put(std::numeric_limits<float>::quiet_NaN()).put(0.0f);
  for (int v = 1; v < 3; ++v) nan.put(float(v)).put(1.0f).put(2.0f);
  nan.put(std::uint8_t(3)).put(0).put(1).put(2);
  check(nan.data, "vertex 0 has a non-finite y");
  Bytes out_of_range{false, bin3 + "end_header\n"};
  for (int v = 0; v < 3; ++v) out_of_range.put(float(v)).put(1.0f).put(2.0f);
  out_of_range.put(std::uint8_t(3)).put(0).put(1).put(40);
  check(out_of_range.data, "face 0 references vertex 40 but the file has 3 vertices");
  Bytes float_index{false, "ply\nformat binary_little_endian 1.0\nelement vertex 3\n" + xyz +
                               "element face 1\nproperty list uchar float vertex_indices\n"};
  check(float_index.data + "end_header\n", "non-integer type float");
  EXPECT_THROW(read_ply(dir / "missing.ply"), IOError);
}

TEST(Ply, WriterValidatesBeforeWriting) {
  testing::TempDir dir;
  const auto p = dir / "w.ply";
  const Mesh m = testing::random_mesh(5, 10, 5, true, true);
  Mesh bad = m;
  bad.F(0, 0) = -1;
  EXPECT_THROW(write_ply(p, bad), InvalidInput);
  bad = m;
  bad.C = Colors::Zero(9, 3);
  EXPECT_THROW(write_ply(p, bad, PlyFormat::kAscii), InvalidInput);
  bad = m;
  bad.N(4, 1) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(write_ply(p, bad), InvalidInput);
  bad = m;
  bad.V(9, 0) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(write_ply(p, bad), InvalidInput);
  EXPECT_FALSE(std::filesystem::exists(p));
  write_ply(p, m);
  EXPECT_TRUE(std::filesystem::exists(p));
}

}  // namespace
}  // namespace bodyshape
