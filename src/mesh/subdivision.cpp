#include "bodyshape/mesh/subdivision.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <vector>

#include "bodyshape/core/error.h"
#include "bodyshape/mesh/topology.h"

namespace bodyshape {

Mesh loop_subdivide(const Mesh& m) {
  const Eigen::Index n = m.V.rows();
  for (Eigen::Index f = 0; f < m.F.rows(); ++f) {
    for (int c = 0; c < 3; ++c) {
      if (m.F(f, c) < 0 || m.F(f, c) >= n)
        throw InvalidInput("loop_subdivide: face " + std::to_string(f) +
                           " has a vertex index out of range");
    }
  }
  // Edges as sorted (a, b) pairs with the opposite vertex of each incident face.
  struct HalfEdge {
    int a, b, opposite;
    Eigen::Index face;
    int corner;  // the edge is F(face, corner) – F(face, corner + 1)
  };
  std::vector<HalfEdge> he;
  he.reserve(static_cast<size_t>(3 * m.F.rows()));
  for (Eigen::Index f = 0; f < m.F.rows(); ++f) {
    for (int c = 0; c < 3; ++c) {
      const int a = m.F(f, c), b = m.F(f, (c + 1) % 3);
      he.push_back({std::min(a, b), std::max(a, b), m.F(f, (c + 2) % 3), f, c});
    }
  }
  std::sort(he.begin(), he.end(), [](const HalfEdge& x, const HalfEdge& y) {
    return x.a != y.a ? x.a < y.a : x.b < y.b;
  });
  Faces edge_of(m.F.rows(), 3);  // new vertex index of each face's edge c
  std::vector<std::vector<int>> ring(static_cast<size_t>(n));    // interior neighbours
  std::vector<std::vector<int>> crease(static_cast<size_t>(n));  // boundary/crease neighbours
  std::vector<Eigen::RowVector3d> added;
  for (size_t i = 0; i < he.size();) {
    size_t j = i;
    while (j < he.size() && he[j].a == he[i].a && he[j].b == he[i].b) ++j;
    const int a = he[i].a, b = he[i].b;
    const int id = static_cast<int>(n + static_cast<Eigen::Index>(added.size()));
    if (j - i == 2) {  // interior edge: 3/8 (a + b) + 1/8 (c + d)
      added.push_back(0.375 * (m.V.row(a) + m.V.row(b)) +
                      0.125 * (m.V.row(he[i].opposite) + m.V.row(he[i + 1].opposite)));
    } else {  // boundary or crease: the midpoint
      added.push_back(0.5 * (m.V.row(a) + m.V.row(b)));
      crease[static_cast<size_t>(a)].push_back(b);
      crease[static_cast<size_t>(b)].push_back(a);
    }
    ring[static_cast<size_t>(a)].push_back(b);
    ring[static_cast<size_t>(b)].push_back(a);
    for (size_t k = i; k < j; ++k) edge_of(he[k].face, he[k].corner) = id;
    i = j;
  }
  Mesh r;
  r.V.resize(n + static_cast<Eigen::Index>(added.size()), 3);
  for (Eigen::Index v = 0; v < n; ++v) {
    const auto& c = crease[static_cast<size_t>(v)];
    const auto& k = ring[static_cast<size_t>(v)];
    if (c.size() == 2) {  // smooth boundary: 3/4 v + 1/8 (neighbours on the boundary)
      r.V.row(v) = 0.75 * m.V.row(v) + 0.125 * (m.V.row(c[0]) + m.V.row(c[1]));
    } else if (!c.empty() || k.empty()) {  // corner, non-manifold or isolated vertex: fixed
      r.V.row(v) = m.V.row(v);
    } else {  // interior: Loop's β = (5/8 − (3/8 + cos(2π/k)/4)²) / k
      const double kk = static_cast<double>(k.size());
      const double c0 = 0.375 + 0.25 * std::cos(2 * std::numbers::pi / kk);
      const double beta = (0.625 - c0 * c0) / kk;
      Eigen::RowVector3d s = Eigen::RowVector3d::Zero();
      for (int u : k) s += m.V.row(u);
      r.V.row(v) = (1 - kk * beta) * m.V.row(v) + beta * s;
    }
  }
  for (size_t i = 0; i < added.size(); ++i) r.V.row(n + static_cast<Eigen::Index>(i)) = added[i];
  r.F.resize(4 * m.F.rows(), 3);
  for (Eigen::Index f = 0; f < m.F.rows(); ++f) {
    const int a = m.F(f, 0), b = m.F(f, 1), c = m.F(f, 2);
    const int ab = edge_of(f, 0), bc = edge_of(f, 1), ca = edge_of(f, 2);
    r.F.row(4 * f) << a, ab, ca;
    r.F.row(4 * f + 1) << ab, b, bc;
    r.F.row(4 * f + 2) << ca, bc, c;
    r.F.row(4 * f + 3) << ab, bc, ca;
  }
  return r;
}

Mesh loop_subdivide_to(const Mesh& mesh, double max_edge, int max_levels, int* levels) {
  if (!(max_edge > 0)) throw InvalidInput("loop_subdivide_to: max_edge must be > 0");
  Mesh m = mesh;
  int l = 0;
  while (l < max_levels && m.F.rows() > 0 && mean_edge_length(m.V, m.F) > max_edge) {
    m = loop_subdivide(m);
    ++l;
  }
  if (levels) *levels = l;
  return m;
}

}  // namespace bodyshape
