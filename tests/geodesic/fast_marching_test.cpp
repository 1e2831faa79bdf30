// Fast marching against analytic distances (plane, sphere), Dijkstra, and itself (truncation,
// buffer reuse, multiple sources).
#include "bodyshape/geodesic/fast_marching.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <functional>
#include <queue>

#include "bodyshape/core/error.h"
#include "geodesic/test_meshes.h"

namespace bodyshape {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// Plain Dijkstra on the edge graph: the baseline fast marching must beat.
Eigen::VectorXd dijkstra(const Mesh& m, int source) {
  const FastMarching fm(m);  // only for its one-rings
  Eigen::VectorXd d = Eigen::VectorXd::Constant(m.V.rows(), kInf);
  using Item = std::pair<double, int>;
  std::priority_queue<Item, std::vector<Item>, std::greater<>> q;
  d[source] = 0;
  q.emplace(0.0, source);
  while (!q.empty()) {
    const auto [dv, v] = q.top();
    q.pop();
    if (dv > d[v]) continue;
    for (int u : fm.neighbors(v)) {
      const double du = dv + (m.V.row(u) - m.V.row(v)).norm();
      if (du < d[u]) {
        d[u] = du;
        q.emplace(du, u);
      }
    }
  }
  return d;
}

struct ErrorStats {
  double max_rel = 0, mean_rel = 0;
  int count = 0;
};

// Relative errors |d - exact| / exact over the vertices with exact >= min_exact.
ErrorStats relative_errors(const Eigen::VectorXd& d, const Eigen::VectorXd& exact,
                           double min_exact) {
  ErrorStats s;
  for (Eigen::Index i = 0; i < d.size(); ++i) {
    if (exact[i] < min_exact) continue;
    const double e = std::abs(d[i] - exact[i]) / exact[i];
    s.max_rel = std::max(s.max_rel, e);
    s.mean_rel += e;
    ++s.count;
  }
  if (s.count > 0) s.mean_rel /= s.count;
  return s;
}

Eigen::VectorXd euclidean_from(const Mesh& m, int source) {
  return (m.V.rowwise() - m.V.row(source)).rowwise().norm();
}

Eigen::VectorXd great_circle_from(const Mesh& m, int source, double radius) {
  Eigen::VectorXd d(m.V.rows());
  const Eigen::Vector3d s = m.V.row(source).normalized();
  for (Eigen::Index i = 0; i < m.V.rows(); ++i) {
    const Eigen::Vector3d p = m.V.row(i).normalized();
    d[i] = radius * std::atan2(s.cross(p).norm(), s.dot(p));
  }
  return d;
}

int nearest_vertex(const Mesh& m, const Eigen::Vector3d& p) {
  Eigen::Index arg = 0;
  (m.V.rowwise() - p.transpose()).rowwise().squaredNorm().minCoeff(&arg);
  return static_cast<int>(arg);
}

// Checks both front models of fast marching and Dijkstra on one mesh against `exact`.
void compare(const char* name, const Mesh& m, int source, const Eigen::VectorXd& exact,
             double min_exact, double tolerance) {
  FastMarching fm(m);
  fm.march(source);
  const Eigen::VectorXd d = fm.distance_vector();
  ASSERT_TRUE(d.allFinite()) << name;
  FastMarchingOptions planar;
  planar.front = FrontModel::kPlanar;
  fm.march(std::vector<int>{source}, {}, planar);
  const Eigen::VectorXd dp = fm.distance_vector();
  const ErrorStats fmm = relative_errors(d, exact, min_exact);
  const ErrorStats ks = relative_errors(dp, exact, min_exact);
  const ErrorStats dij = relative_errors(dijkstra(m, source), exact, min_exact);
  std::printf(
      "[%s] %ld vertices, %ld obtuse corners (%ld unfolded, max %d steps), %d vertices at >= "
      "%.2f: relative error max / mean: point-source front %.4f%% / %.4f%%, planar front (KS98) "
      "%.3f%% / %.3f%%, Dijkstra %.2f%% / %.2f%%\n",
      name, static_cast<long>(m.V.rows()), static_cast<long>(fm.stats().obtuse_corners),
      static_cast<long>(fm.stats().unfolded_corners), fm.stats().max_unfold_steps, fmm.count,
      min_exact, 100 * fmm.max_rel, 100 * fmm.mean_rel, 100 * ks.max_rel, 100 * ks.mean_rel,
      100 * dij.max_rel, 100 * dij.mean_rel);
  EXPECT_GT(fmm.count, 100) << name;
  EXPECT_LT(fmm.max_rel, tolerance) << name;
  EXPECT_LT(fmm.max_rel, dij.max_rel) << name;
  EXPECT_LT(fmm.mean_rel, 0.5 * dij.mean_rel) << name;
  // Plain Kimmel–Sethian is first order but still far better than the edge graph.
  EXPECT_LT(ks.max_rel, dij.max_rel) << name;
  EXPECT_LT(ks.mean_rel, 0.5 * dij.mean_rel) << name;
}

TEST(FastMarching, PlaneGridMatchesEuclidean) {
  const Mesh m = testmesh::square(161, 2.0);
  // Source off the centre and off the axes, so no direction is aligned with the grid.
  const int src = nearest_vertex(m, {-0.37, 0.21, 0});
  compare("plane grid", m, src, euclidean_from(m, src), 0.2, 0.01);
}

TEST(FastMarching, PerturbedPlaneWithObtuseTrianglesMatchesEuclidean) {
  const Mesh m = testmesh::square(161, 2.0, 0.3, 7);
  const int src = nearest_vertex(m, {0.29, -0.13, 0});
  FastMarching fm(m);
  EXPECT_GT(fm.stats().obtuse_corners, m.F.rows() / 5);  // really has many obtuse triangles
  compare("perturbed plane", m, src, euclidean_from(m, src), 0.2, 0.01);
}

TEST(FastMarching, ShearedPlaneAllTrianglesObtuse) {
  // Every triangle has a 148° corner: the case that breaks fast marching without unfolding.
  const double h = 0.0125, s = 1.6;
  const Mesh m = testmesh::grid(241, 121, {-1.0, -0.75}, {h, 0}, {s * h, h});
  FastMarching fm(m);
  EXPECT_EQ(fm.stats().obtuse_corners, m.F.rows());
  EXPECT_GT(fm.stats().unfolded_corners, fm.stats().obtuse_corners * 9 / 10);
  const int src = nearest_vertex(m, {0.55, 0.02, 0});
  compare("sheared plane", m, src, euclidean_from(m, src), 0.2, 0.01);
}

TEST(FastMarching, IcosphereMatchesGreatCircle) {
  const Mesh m = testmesh::icosphere(5);  // 10242 vertices
  const int src = nearest_vertex(m, Eigen::Vector3d(0.3, -0.5, 0.8).normalized());
  compare("icosphere", m, src, great_circle_from(m, src, 1.0), 0.2, 0.01);
}

TEST(FastMarching, StaggeredUvSphereWithObtuseTrianglesMatchesGreatCircle) {
  const Mesh m = testmesh::staggered_uv_sphere(160, 80);
  FastMarching fm(m);
  EXPECT_GT(fm.stats().obtuse_corners, m.F.rows() / 2);
  const int src = nearest_vertex(m, Eigen::Vector3d(0.6, 0.2, 0.3).normalized());
  compare("staggered UV sphere", m, src, great_circle_from(m, src, 1.0), 0.2, 0.01);
}

TEST(FastMarching, TruncatedEqualsFullInsideRadius) {
  for (const Mesh& m : {testmesh::icosphere(4, 0.5), testmesh::square(81, 1.0, 0.3, 3)}) {
    FastMarching fm(m);
    fm.march(17);
    const Eigen::VectorXd full = fm.distance_vector();
    for (double r : {0.0, 0.05, 0.2, 0.41}) {
      fm.march(17, r);
      int inside = 0, ring = 0;
      for (Eigen::Index v = 0; v < m.V.rows(); ++v) {
        if (full[v] <= r) {
          ++inside;
          ASSERT_EQ(fm.distance(static_cast<int>(v)), full[v]) << "r=" << r << " v=" << v;
          for (int u : fm.neighbors(static_cast<int>(v))) {
            ++ring;
            ASSERT_EQ(fm.distance(u), full[u]) << "one-ring of the disk, r=" << r;
          }
        }
        const double d = fm.distance(static_cast<int>(v));
        // Anything reached is exact; the march stopped soon after the radius.
        if (std::isfinite(d)) ASSERT_EQ(d, full[v]);
      }
      EXPECT_GT(inside, 0);
      EXPECT_GT(ring, 0);
      EXPECT_LT(static_cast<Eigen::Index>(fm.reached().size()), m.V.rows());
      // reached() is in non-decreasing distance order.
      for (size_t i = 1; i < fm.reached().size(); ++i)
        ASSERT_LE(fm.distance(fm.reached()[i - 1]), fm.distance(fm.reached()[i]));
    }
  }
}

TEST(FastMarching, ReusedBuffersGiveTheSameResultAsAFreshSolver) {
  const Mesh m = testmesh::icosphere(3);
  FastMarching fresh(m), reused(m);
  reused.march(5, 0.3);
  reused.march(100);
  FastMarching copy = reused;  // copies share the precomputation
  reused.march(std::vector<int>{3, 9}, std::vector<double>{0.1, 0.0});
  fresh.march(42);
  reused.march(42);
  copy.march(42);
  for (int v = 0; v < fresh.num_vertices(); ++v) {
    ASSERT_EQ(fresh.distance(v), reused.distance(v));
    ASSERT_EQ(fresh.distance(v), copy.distance(v));
  }
}

TEST(FastMarching, MultipleSourcesWithInitialDistances) {
  const Mesh m = testmesh::square(121, 2.0);
  const int a = nearest_vertex(m, {-0.5, -0.3, 0}), b = nearest_vertex(m, {0.45, 0.4, 0});
  const std::vector<int> src = {a, b};
  const std::vector<double> init = {0.25, 0.0};
  FastMarching fm(m);
  fm.march(src, init);
  // Exact: min over sources of (initial + Euclidean distance).
  const Eigen::VectorXd exact =
      (euclidean_from(m, a).array() + init[0]).min(euclidean_from(m, b).array() + init[1]);
  const ErrorStats e = relative_errors(fm.distance_vector(), exact, 0.4);
  std::printf("[two sources] max %.4f%% mean %.4f%%\n", 100 * e.max_rel, 100 * e.mean_rel);
  EXPECT_LT(e.max_rel, 0.01);
  EXPECT_EQ(fm.distance(a), 0.25);
  EXPECT_EQ(fm.distance(b), 0.0);
}

TEST(FastMarching, DisconnectedPartsStayUnreached) {
  Mesh a = testmesh::icosphere(1), b = testmesh::icosphere(1);
  Mesh m;
  m.V.resize(a.V.rows() * 2, 3);
  m.V << a.V, (b.V.rowwise() + Eigen::RowVector3d(5, 0, 0));
  m.F.resize(a.F.rows() * 2, 3);
  m.F << a.F, (b.F.array() + static_cast<int>(a.V.rows())).matrix();
  const Eigen::VectorXd d = geodesic_distances(m, 0);
  EXPECT_TRUE(d.head(a.V.rows()).allFinite());
  EXPECT_TRUE((d.tail(b.V.rows()).array() == kInf).all());
}

TEST(FastMarching, RejectsBadInput) {
  Mesh m = testmesh::icosphere(1);
  FastMarching fm(m);
  EXPECT_THROW(fm.march(-1), InvalidInput);
  EXPECT_THROW(fm.march(static_cast<int>(m.V.rows())), InvalidInput);
  EXPECT_THROW(fm.march(std::vector<int>{0, 1}, std::vector<double>{0.0}), InvalidInput);
  EXPECT_THROW(fm.march(std::vector<int>{0}, std::vector<double>{std::nan("")}), InvalidInput);
  EXPECT_THROW(fm.march(0, -1.0), InvalidInput);
  Mesh bad = m;
  bad.F(3, 1) = 999;
  try {
    FastMarching x(bad);
    FAIL() << "no exception";
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("face 3"), std::string::npos) << e.what();
  }
  bad = m;
  bad.V(2, 0) = std::nan("");
  EXPECT_THROW(FastMarching{bad}, InvalidInput);
}

}  // namespace
}  // namespace bodyshape
