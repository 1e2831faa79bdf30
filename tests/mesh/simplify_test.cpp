#include "bodyshape/mesh/simplify.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "bodyshape/core/error.h"
#include "bodyshape/mesh/primitives.h"
#include "bodyshape/mesh/topology.h"

namespace bodyshape {
namespace {

// Enclosed volume by the divergence theorem (positive for outward faces).
double volume(const Mesh& m) {
  double v = 0;
  for (Eigen::Index f = 0; f < m.F.rows(); ++f)
    v += m.V.row(m.F(f, 0)).dot(m.V.row(m.F(f, 1)).cross(m.V.row(m.F(f, 2)))) / 6;
  return v;
}

// V − E + F of the faces' vertices.
long euler_characteristic(const Mesh& m) {
  return long(m.V.rows()) - long(edges(m.F).rows()) + long(m.F.rows());
}

TEST(Simplify, DecimatesASphereToTheTargetOnItsSurfaceWithItsTopology) {
  // 40 962 vertices of a 30 cm sphere to 2 000: the survivors are input vertices (on the sphere
  // exactly), the surface stays a closed, outward sphere (χ = 2, every edge in two faces), and
  // its volume is the inscribed polyhedron's: below the sphere's by about the mean sagitta.
  const double R = 0.3;
  const Mesh in = icosphere(R, 6);
  const SimplifyResult r = simplify(in, 2000);
  const Mesh& m = r.mesh;
  EXPECT_LE(m.V.rows(), 2000);
  EXPECT_GE(m.V.rows(), 1900);
  ASSERT_EQ(r.source_vertex.size(), m.V.rows());
  for (Eigen::Index i = 0; i < m.V.rows(); ++i) {
    ASSERT_EQ(m.V.row(i), in.V.row(r.source_vertex(i))) << i;
    if (i > 0) ASSERT_LT(r.source_vertex(i - 1), r.source_vertex(i));
  }
  EXPECT_EQ(euler_characteristic(m), 2);
  EXPECT_TRUE(boundary_loops(m.F).empty());
  const double sphere = 4.0 / 3.0 * M_PI * R * R * R;
  // An edge of about sqrt(4πR²/(2·2000)·4/√3) ≈ 1.7 cm has a sagitta of ℓ²/(8R) ≈ 0.12 mm.
  EXPECT_LT(volume(m), sphere);
  EXPECT_GT(volume(m), 0.99 * sphere);
  EXPECT_GT(r.error, 0);
  EXPECT_LT(r.error, 0.005);
  const Normals n = face_normals(m.V, m.F);
  for (Eigen::Index f = 0; f < m.F.rows(); ++f) {
    const Eigen::RowVector3d c = (m.V.row(m.F(f, 0)) + m.V.row(m.F(f, 1)) + m.V.row(m.F(f, 2))) / 3;
    ASSERT_GT(n.row(f).dot(c), 0) << "face " << f << " turned inward";
  }
}

TEST(Simplify, KeepsAHolesBorderAndCarriesColoursAndNormals) {
  // A sphere with its top cap cut off (an open scan): the hole's border stays one loop (χ = 1),
  // colours follow their vertices, normals are re-estimated outward.
  const double R = 0.3;
  Mesh sphere = icosphere(R, 5);
  sphere.C.resize(sphere.V.rows(), 3);
  for (Eigen::Index i = 0; i < sphere.V.rows(); ++i)
    sphere.C.row(i) =
        ((sphere.V.row(i) / R + Eigen::RowVector3d::Ones()) * 127).cast<std::uint8_t>();
  sphere.N = vertex_normals(sphere.V, sphere.F);
  std::vector<int> keep;
  for (Eigen::Index f = 0; f < sphere.F.rows(); ++f)
    if (sphere.V(sphere.F(f, 0), 1) < 0.8 * R && sphere.V(sphere.F(f, 1), 1) < 0.8 * R &&
        sphere.V(sphere.F(f, 2), 1) < 0.8 * R)
      keep.push_back(int(f));
  const Mesh open = submesh(sphere, keep);
  ASSERT_EQ(boundary_loops(open.F).size(), 1u);
  const SimplifyResult r = simplify(open, 1000);
  const Mesh& m = r.mesh;
  EXPECT_LE(m.V.rows(), 1000);
  EXPECT_GE(m.V.rows(), 900);
  EXPECT_EQ(boundary_loops(m.F).size(), 1u);
  EXPECT_EQ(euler_characteristic(m), 1);
  ASSERT_TRUE(m.has_colors());
  ASSERT_TRUE(m.has_normals());
  for (Eigen::Index i = 0; i < m.V.rows(); ++i) {
    ASSERT_EQ(m.C.row(i), open.C.row(r.source_vertex(i)));
    ASSERT_NEAR(m.N.row(i).norm(), 1, 1e-9);
    ASSERT_GT(m.N.row(i).dot(m.V.row(i)) / R, 0.9) << i;
  }
}

TEST(Simplify, AMeshUnderTheTargetKeepsItsFacesAndLosesOnlyUnreferencedVertices) {
  Mesh in = icosphere(1.0, 2);  // 162 vertices
  const Eigen::Index n = in.V.rows();
  in.V.conservativeResize(n + 1, 3);
  in.V.row(n) = Eigen::RowVector3d(5, 5, 5);  // not in any face
  const SimplifyResult r = simplify(in, 1000);
  EXPECT_EQ(r.mesh.V, in.V.topRows(n));
  EXPECT_EQ(r.mesh.F, in.F);
  EXPECT_EQ(r.error, 0);
}

TEST(Simplify, RefusesBadInput) {
  const Mesh in = icosphere(1.0, 2);
  EXPECT_THROW(simplify(in, 3), InvalidInput);
  Mesh nan = in;
  nan.V(7, 1) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(simplify(nan, 100), InvalidInput);
  Mesh bad = in;
  bad.F(3, 2) = int(in.V.rows());
  EXPECT_THROW(simplify(bad, 100), InvalidInput);
}

}  // namespace
}  // namespace bodyshape
