#include "bodyshape/mesh/subdivision.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>

#include "bodyshape/core/error.h"
#include "bodyshape/geodesic/disk_area.h"
#include "bodyshape/geodesic/fast_marching.h"
#include "bodyshape/mesh/primitives.h"
#include "bodyshape/mesh/topology.h"

namespace bodyshape {
namespace {

// Counts: one new vertex per edge, four faces per face; the Euler characteristic is kept.
TEST(LoopSubdivision, CountsAndEulerCharacteristic) {
  const Mesh m = icosphere(1.0, 1);
  const Mesh s = loop_subdivide(m);
  EXPECT_EQ(s.V.rows(), m.V.rows() + edges(m.F).rows());
  EXPECT_EQ(s.F.rows(), 4 * m.F.rows());
  EXPECT_EQ(s.V.rows() - edges(s.F).rows() + s.F.rows(), 2);
  EXPECT_TRUE(boundary_loops(s.F).empty());
}

// The masks are affine combinations, so subdivision commutes with affine maps.
TEST(LoopSubdivision, AffineInvariant) {
  const Mesh m = cylinder(0.3, 0.2, 1.0, 12, 4);
  Eigen::Matrix3d A;
  A << 1.2, 0.3, -0.1, 0.0, 0.8, 0.4, 0.2, -0.5, 1.1;
  const Eigen::RowVector3d t(0.5, -1.0, 2.0);
  Mesh moved = m;
  moved.V = (m.V * A.transpose()).rowwise() + t;
  const Mesh a = loop_subdivide(moved);
  const Mesh b = loop_subdivide(m);
  const Vertices b_moved = (b.V * A.transpose()).rowwise() + t;
  EXPECT_LT((a.V - b_moved).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_EQ(a.F, b.F);
}

// A planar patch stays planar and inside its rectangle (affine combinations with non-negative
// weights); on its straight boundary only the four corners move (Loop's boundary rule is the
// cubic B-spline's, which rounds an untagged corner and keeps a straight line straight).
TEST(LoopSubdivision, PlaneStaysPlaneBoundaryStaysStraight) {
  const Mesh s = loop_subdivide(grid(2.0, 1.0, 4, 3));
  EXPECT_LT(s.V.col(2).cwiseAbs().maxCoeff(), 1e-15);
  EXPECT_GE(s.V.col(0).minCoeff(), -1e-15);
  EXPECT_LE(s.V.col(0).maxCoeff(), 2.0 + 1e-15);
  EXPECT_GE(s.V.col(1).minCoeff(), -1e-15);
  EXPECT_LE(s.V.col(1).maxCoeff(), 1.0 + 1e-15);
  const auto loops = boundary_loops(s.F);
  ASSERT_EQ(loops.size(), 1u);
  int off_line = 0;
  for (int v : loops[0]) {
    const double x = s.V(v, 0), y = s.V(v, 1);
    if (std::min({x, 2 - x, y, 1 - y}) > 1e-12) ++off_line;
  }
  EXPECT_EQ(off_line, 4);
}

// Smoothing: the largest angle between the normals of adjacent faces (a crease of the control
// mesh) shrinks with every Loop step, while a midpoint split would keep it.
TEST(LoopSubdivision, ApproachesASmoothSurface) {
  auto max_dihedral = [](const Mesh& m) {
    const Normals N = face_normals(m.V, m.F);
    std::map<std::pair<int, int>, Eigen::Index> first;
    double worst = 0;
    for (Eigen::Index f = 0; f < m.F.rows(); ++f) {
      for (int c = 0; c < 3; ++c) {
        const auto e = std::minmax(m.F(f, c), m.F(f, (c + 1) % 3));
        const auto [it, inserted] = first.emplace(e, f);
        if (!inserted)
          worst =
              std::max(worst, std::acos(std::clamp(N.row(f).dot(N.row(it->second)), -1.0, 1.0)));
      }
    }
    return worst;
  };
  const Mesh m = icosphere(1.0, 0);
  const Mesh s1 = loop_subdivide(m);
  const Mesh s3 = loop_subdivide(loop_subdivide(s1));
  EXPECT_LT(max_dihedral(s1), max_dihedral(m) * 0.75);
  EXPECT_LT(max_dihedral(s3), max_dihedral(s1) * 0.5);
}

TEST(LoopSubdivision, ToEdgeLengthStopsWhenFineEnough) {
  const Mesh m = icosphere(1.0, 1);
  const double e0 = mean_edge_length(m.V, m.F);
  int levels = -1;
  const Mesh s = loop_subdivide_to(m, e0 / 3, 4, &levels);
  EXPECT_EQ(levels, 2);  // each step about halves the edges: e0/2 > e0/3 >= ~e0/4
  EXPECT_LE(mean_edge_length(s.V, s.F), e0 / 3);
  loop_subdivide_to(m, e0 * 2, 4, &levels);
  EXPECT_EQ(levels, 0);
  EXPECT_THROW(loop_subdivide_to(m, 0.0), InvalidInput);
}

TEST(LoopSubdivision, RejectsIndexOutOfRange) {
  Mesh m = icosphere(1.0, 0);
  m.F(3, 1) = static_cast<int>(m.V.rows());
  EXPECT_THROW(loop_subdivide(m), InvalidInput);
}

}  // namespace
}  // namespace bodyshape

namespace bodyshape {
namespace {

// Why the landmark descriptors are measured on subdivided meshes (LandmarkModelOptions::
// descriptor_max_edge): on a sphere of radius R the geodesic disk of radius a has the area
// 2πR²(1 − cos(a/R)). Fast marching with linear interpolation on a coarse mesh (edges of 6 cm)
// underestimates the 1–2 cm disks badly; after Loop steps to 6 mm edges they are within a few
// per cent (the remaining error: Loop's limit surface lies slightly inside the sphere).
TEST(LoopSubdivision, SmallGeodesicDisksMatchTheSmoothSurface) {
  const double R = 0.1;
  const Mesh coarse = icosphere(R, 1);
  const Mesh fine = loop_subdivide_to(coarse, 0.006);
  const Eigen::VectorXd radii = Eigen::Vector2d(0.01, 0.02);
  auto descriptor = [&](const Mesh& m) {
    FastMarching fm(m.V, m.F);
    return disk_area_descriptor(fm, 0, radii);  // vertex 0 keeps its index
  };
  const Eigen::VectorXd dc = descriptor(coarse), df = descriptor(fine);
  for (int i = 0; i < 2; ++i) {
    const double a = radii(i);
    const double exact = 2 * R * R * (1 - std::cos(a / R)) / (a * a);
    EXPECT_GT(std::abs(dc(i) - exact), 0.1) << "coarse mesh, a = " << a;
    EXPECT_LT(std::abs(df(i) - exact), 0.05) << "subdivided mesh, a = " << a;
  }
}

}  // namespace
}  // namespace bodyshape
