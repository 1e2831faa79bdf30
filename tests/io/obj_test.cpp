#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>
#include <string>

#include "bodyshape/core/error.h"
#include "bodyshape/io/atomic_file.h"
#include "bodyshape/io/mesh_io.h"
#include "io/mesh_test_util.h"
#include "test_util.h"

namespace bodyshape {
namespace {

using testing::expect_io_error;

ObjData read_obj_text(const testing::TempDir& dir, const std::string& text,
                      const MeshReadOptions& options = {}) {
  const auto p = dir / "m.obj";
  write_text_atomic(p, text);
  return read_obj(p, options);
}

TEST(Obj, ReadsTrianglesQuadsGroupsAndKeepsVertexOrder) {
  testing::TempDir dir;
  const ObjData d = read_obj_text(dir,
                                  "# comment\n"
                                  "mtllib x.mtl\n"
                                  "v 0 0 0\n"
                                  "v 1 0 0\n"
                                  "v 1 1 0\n"
                                  "v 0 1 0   # trailing comment\n"
                                  "v +2 -3.5e-1 1E2\n"
                                  "vt 0 0\nvt 1 0\nvt 1 1\n"
                                  "f 1 2 3\n"
                                  "g left arm\n"
                                  "usemtl skin\ns 1\n"
                                  "f 1/1 2/2 3/3 4/1\n"
                                  "g body\n"
                                  "f -5 -4 -1\n"
                                  "o thing\n"
                                  "f 2/3 3/2 5/1\n");
  const Mesh& m = d.mesh;
  ASSERT_EQ(m.V.rows(), 5);
  EXPECT_EQ(m.V(4, 0), 2.0);
  EXPECT_EQ(m.V(4, 1), -0.35);
  EXPECT_EQ(m.V(4, 2), 100.0);
  EXPECT_EQ(m.V(3, 1), 1.0);
  ASSERT_EQ(m.F.rows(), 5);
  // The quad splits as (v0 v1 v2), (v0 v2 v3).
  const Faces expected = (Faces(5, 3) << 0, 1, 2, 0, 1, 2, 0, 2, 3, 0, 1, 4, 1, 2, 4).finished();
  EXPECT_EQ(m.F, expected);
  ASSERT_EQ(d.group_names.size(), 4u);
  EXPECT_EQ(d.group_names[0], "");
  EXPECT_EQ(d.group_names[1], "left arm");
  EXPECT_EQ(d.group_names[2], "body");
  EXPECT_EQ(d.group_names[3], "thing");
  EXPECT_EQ(d.face_group, (Eigen::VectorXi(5) << 0, 1, 1, 2, 3).finished());
  EXPECT_EQ(d.face_source, (Eigen::VectorXi(5) << 0, 1, 1, 2, 3).finished());
  EXPECT_EQ(m.N.rows(), 0);
  EXPECT_EQ(m.C.rows(), 0);
}

TEST(Obj, CrlfLineEndingsAndForwardReferences) {
  testing::TempDir dir;
  const ObjData d = read_obj_text(dir, "g a\r\nf 1 2 3\r\nv 0 0 0\r\nv 1 0 0\r\nv 0 1 0\r\n");
  EXPECT_EQ(d.mesh.V.rows(), 3);
  EXPECT_EQ(d.mesh.F, (Faces(1, 3) << 0, 1, 2).finished());
  ASSERT_EQ(d.group_names.size(), 1u);
  EXPECT_EQ(d.group_names[0], "a");  // no '\r' left in the name
}

TEST(Obj, KeepsNormalsOnlyWhenUniquePerVertex) {
  testing::TempDir dir;
  const std::string verts = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nvn 0 0 1\nvn 0 0 -1\n";
  // Unique and complete: each vertex always gets the same normal.
  ObjData d = read_obj_text(dir, verts + "f 1//1 2//1 3//2\nf 2//1 4//2 3//2\n");
  ASSERT_EQ(d.mesh.N.rows(), 4);
  EXPECT_EQ(d.mesh.N.row(0), Eigen::RowVector3d(0, 0, 1));
  EXPECT_EQ(d.mesh.N.row(2), Eigen::RowVector3d(0, 0, -1));
  EXPECT_EQ(d.mesh.N.row(3), Eigen::RowVector3d(0, 0, -1));
  // Vertex 3 gets two different normals: dropped.
  d = read_obj_text(dir, verts + "f 1//1 2//1 3//2\nf 2//1 4//2 3//1\n");
  EXPECT_EQ(d.mesh.N.rows(), 0);
  // Vertex 4 has no normal (a corner without vn): dropped.
  d = read_obj_text(dir, verts + "f 1//1 2//1 3//2\nf 2//1 4 3//2\n");
  EXPECT_EQ(d.mesh.N.rows(), 0);
  // One vn per v, referenced as v//v: kept as listed, even for a vertex no face uses.
  d = read_obj_text(dir, verts + "vn 1 0 0\nvn 0 1 0\nf 1//1 2//2 3//3\n");
  ASSERT_EQ(d.mesh.N.rows(), 4);
  EXPECT_EQ(d.mesh.N.row(3), Eigen::RowVector3d(0, 1, 0));
  // v/vt/vn form.
  d = read_obj_text(dir, verts + "vt 0 0\nf 1/1/1 2/1/1 3/1/2 4/1/2\n");
  ASSERT_EQ(d.mesh.N.rows(), 4);
  EXPECT_EQ(d.mesh.N(1, 2), 1.0);
}

TEST(Obj, ScaleOption) {
  testing::TempDir dir;
  MeshReadOptions o;
  o.scale = 0.1;
  const ObjData d = read_obj_text(dir, "v 1 2 30\nv 0 0 0\nv 1 1 1\nf 1 2 3\n", o);
  EXPECT_EQ(d.mesh.V(0, 0), 1.0 * 0.1);
  EXPECT_EQ(d.mesh.V(0, 2), 30.0 * 0.1);
  o.scale = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(read_obj_text(dir, "v 1 2 3\n", o), InvalidInput);
}

TEST(Obj, MalformedFilesGetSpecificErrors) {
  testing::TempDir dir;
  const auto p = dir / "bad.obj";
  const std::string tri = "v 0 0 0\nv 1 0 0\nv 0 1 0\n";
  const auto check = [&](const std::string& text, const std::string& phrase,
                         const MeshReadOptions& o = {}) {
    write_text_atomic(p, text);
    expect_io_error([&] { read_obj(p, o); }, p.string(), phrase);
  };
  check("", "empty file");
  check("# only a comment\n", "no vertices");
  check(tri + "f 1 2 4\n", ":4: face 1 references vertex 4 but the file has 3 vertices");
  check(tri + "f 1 2 3\nf 1 2 40\n", ":5: face 2 references vertex 40 but the file has 3 vertices");
  check(tri + "f 0 1 2\n", ":4: face 1 has vertex index 0");
  check(tri + "f 1 2 -4\n", "face 1 references vertex -4 but only 3 vertices precede it");
  check(tri + "f 1 2\n", "face 1 has 2 vertices; only triangles and quads are supported");
  check(tri + "v 1 1 1\nv 2 2 2\nf 1 2 3 4 5\n", "face 1 has 5 vertices");
  check(tri + "v 1 nan 0\n", ":4: vertex 4 has a non-finite coordinate 'nan'");
  check(tri + "v 1 0 -inf\n", "vertex 4 has a non-finite coordinate '-inf'");
  check(tri + "v 1 0 1e999\n", "vertex 4 has a coordinate '1e999' too large for a double");
  check(tri + "v 1 0.5x 0\n", ":4: malformed number '0.5x' in vertex 4");
  check(tri + "v 1 0\n", "vertex 4 has 2 coordinates, expected 3");
  check(tri + "f 1/a 2 3\n", "malformed index 'a' in face 1");
  check(tri + "f 1/1/1/1 2 3\n", "malformed face corner in face 1");
  check(tri + "vt 0 0\nf 1/2 2/1 3/1\n",
        "face 1 references texture coordinate 2 but the file has 1");
  check(tri + "vn 0 0 1\nf 1//1 2//2 3//1\n",
        "face 1 references normal 2 but the file has 1 normals");
  check(tri + "vn 0 0\n", "normal 1 has 2 components");
  check(tri + "f 1 2 99999999999\n", "face 1 references vertex 99999999999");
  check(std::string("v 0 0 0\n\0\n", 10), "NUL bytes");
  MeshReadOptions small;
  small.max_elements = 2;
  check(tri, ":3: more than 2 vertices (options.max_elements)", small);
  check("v 0 0 0\nv 1 0 0\nf 1 2 1\nf 1 2 1\nf 2 1 1\n", "more than 2 triangles", small);
  EXPECT_THROW(read_obj(dir / "missing.obj"), IOError);
}

TEST(Obj, RoundTripIsBitExactAndKeepsOrder) {
  testing::TempDir dir;
  for (const std::uint64_t seed : {1u, 2u, 3u}) {
    Mesh m = testing::random_mesh(seed, 200, 300, /*normals=*/seed != 2, /*colors=*/false);
    const auto p = dir / "rt.obj";
    write_obj(p, m);
    const ObjData d = read_obj(p);
    testing::expect_same_mesh(m, d.mesh, /*check_colors=*/false);
  }
}

TEST(Obj, WriterValidatesBeforeWriting) {
  testing::TempDir dir;
  const auto p = dir / "w.obj";
  Mesh m = testing::random_mesh(7, 10, 5, false, false);
  Mesh bad = m;
  bad.F(2, 1) = 10;
  EXPECT_THROW(write_obj(p, bad), InvalidInput);
  bad = m;
  bad.V(3, 2) = std::numeric_limits<double>::infinity();
  EXPECT_THROW(write_obj(p, bad), InvalidInput);
  bad = m;
  bad.N = Normals::Zero(3, 3);
  EXPECT_THROW(write_obj(p, bad), InvalidInput);
  EXPECT_FALSE(std::filesystem::exists(p));
}

TEST(Obj, ReadsMakeHumanBaseMesh) {
  const auto path = testing::makehuman_dir() / "base" / "base.obj";
  const ObjData d = read_obj(path);
  const Mesh& m = d.mesh;
  ASSERT_EQ(m.V.rows(), 19158);
  EXPECT_EQ(m.N.rows(), 0);  // base.obj has no vn lines
  EXPECT_TRUE(m.V.allFinite());
  EXPECT_GE(m.F.minCoeff(), 0);
  EXPECT_LT(m.F.maxCoeff(), 19158);
  // Every f line of base.obj is a quad: two triangles each, from consecutive sources.
  ASSERT_EQ(m.F.rows() % 2, 0);
  EXPECT_EQ(d.face_source[m.F.rows() - 1], m.F.rows() / 2 - 1);
  const auto body = std::find(d.group_names.begin(), d.group_names.end(), "body");
  ASSERT_NE(body, d.group_names.end());
  const int body_index = static_cast<int>(body - d.group_names.begin());
  int body_faces = 0;
  int body_max = -1;
  for (Eigen::Index t = 0; t < m.F.rows(); ++t) {
    if (d.face_group[t] != body_index) continue;
    ++body_faces;
    body_max = std::max(body_max, m.F.row(t).maxCoeff());
  }
  EXPECT_GT(body_faces, 20000);
  EXPECT_LT(body_max, 13380);  // the body group uses the first 13380 vertices (DESIGN §8)
  EXPECT_EQ(body_max, 13379);

  MeshReadOptions o;
  o.scale = 0.1;
  const ObjData scaled = read_obj(path, o);
  ASSERT_EQ(scaled.mesh.V.rows(), 19158);
  EXPECT_EQ(scaled.mesh.F, m.F);
  for (Eigen::Index v = 0; v < m.V.rows(); v += 97) {
    for (int k = 0; k < 3; ++k) EXPECT_EQ(scaled.mesh.V(v, k), m.V(v, k) * 0.1);
  }
  // MakeHuman stands about 17 dm tall.
  const double height = m.V.col(1).maxCoeff() - m.V.col(1).minCoeff();
  EXPECT_GT(height, 10.0);
  EXPECT_LT(height, 25.0);
}

TEST(Obj, ReadsEveryMakeHumanClothesAndProxyMesh) {
  int files = 0;
  for (const char* folder : {"clothes", "proxymeshes"}) {
    for (const auto& e :
         std::filesystem::recursive_directory_iterator(testing::makehuman_dir() / folder)) {
      if (e.path().extension() != ".obj") continue;
      const ObjData d = read_obj(e.path(), {.scale = 0.1});
      EXPECT_GT(d.mesh.V.rows(), 100) << e.path();
      EXPECT_GT(d.mesh.F.rows(), 100) << e.path();
      EXPECT_LT(d.mesh.F.maxCoeff(), d.mesh.V.rows()) << e.path();
      EXPECT_TRUE(d.mesh.V.allFinite()) << e.path();
      ++files;
    }
  }
  EXPECT_GE(files, 20);
}

}  // namespace
}  // namespace bodyshape
