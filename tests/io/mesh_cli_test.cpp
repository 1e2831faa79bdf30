// `bodyshape mesh info`: its JSON against analytic values of known meshes.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <string>

#include "bodyshape/io/atomic_file.h"
#include "bodyshape/io/mesh_io.h"
#include "bodyshape/mesh/primitives.h"
#include "test_util.h"

namespace bodyshape {
namespace {

/// Two meshes as one: the vertices of `b` follow those of `a`.
Mesh concatenate(const Mesh& a, const Mesh& b) {
  Mesh m;
  m.V.resize(a.V.rows() + b.V.rows(), 3);
  m.V << a.V, b.V;
  m.F.resize(a.F.rows() + b.F.rows(), 3);
  m.F << a.F, (b.F.array() + static_cast<int>(a.V.rows())).matrix();
  return m;
}

nlohmann::json run_info(const std::string& args) {
  std::string out;
  const int code = testing::run_cli("mesh info " + args, &out);
  EXPECT_EQ(code, 0) << out;
  return nlohmann::json::parse(out);
}

TEST(MeshIoCli, InfoOfAGridAndABox) {
  testing::TempDir dir;
  // A 2 x 1 grid of 4 x 2 cells: 15 vertices, 16 triangles, area 2, one boundary loop through
  // the 12 border vertices. Plus a closed unit box far away: a second component, no boundary.
  Mesh m = concatenate(grid(2.0, 1.0, 4, 2), box({10, 10, 10}, {11, 12, 13}));
  m.V.conservativeResize(m.V.rows() + 1, 3);  // one isolated vertex
  m.V.row(m.V.rows() - 1) << -1, 0, 0;
  const auto p = dir / "m.ply";
  write_ply(p, m);
  const nlohmann::json j = run_info("\"" + p.string() + "\"");
  EXPECT_EQ(j["vertices"], m.V.rows());
  EXPECT_EQ(j["triangles"], m.F.rows());
  EXPECT_EQ(j["components"], 2);
  EXPECT_EQ(j["isolated_vertices"], 1);
  EXPECT_EQ(j["boundary_loops"], 1);
  EXPECT_EQ(j["boundary_loop_lengths"][0], 12);
  EXPECT_NEAR(j["surface_area"].get<double>(), 2.0 + 2 * (1 * 2 + 2 * 3 + 1 * 3), 1e-12);
  EXPECT_EQ(j["bounding_box"]["min"], nlohmann::json({-1.0, 0.0, 0.0}));
  EXPECT_EQ(j["bounding_box"]["max"], nlohmann::json({11.0, 12.0, 13.0}));
  EXPECT_EQ(j["has_normals"], false);

  // Scale applies to lengths and areas.
  const nlohmann::json s = run_info("--scale 0.5 \"" + p.string() + "\"");
  EXPECT_NEAR(s["surface_area"].get<double>(), 0.25 * j["surface_area"].get<double>(), 1e-12);
  EXPECT_EQ(s["bounding_box"]["max"][2], 6.5);
}

TEST(MeshIoCli, InfoListsObjGroupsAndRejectsBadFiles) {
  testing::TempDir dir;
  const auto p = dir / "g.obj";
  write_text_atomic(p, "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\ng a\nf 1 2 3 4\ng b\nf 1 3 4\n");
  const nlohmann::json j = run_info("\"" + p.string() + "\"");
  ASSERT_EQ(j["groups"].size(), 2u);
  EXPECT_EQ(j["groups"][0]["name"], "a");
  EXPECT_EQ(j["groups"][0]["triangles"], 2);
  EXPECT_EQ(j["groups"][1]["triangles"], 1);

  write_text_atomic(p, "v 0 0 0\nf 1 2 3\n");
  std::string out;
  EXPECT_EQ(testing::run_cli("mesh info \"" + p.string() + "\"", &out), 1);
  EXPECT_NE(out.find(p.string() + ":2: face 1 references vertex 2 but the file has 1 vertices"),
            std::string::npos)
      << out;
}

}  // namespace
}  // namespace bodyshape
