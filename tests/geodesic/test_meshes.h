// Analytic test meshes of the geodesic tests: planes (regular, perturbed, all-obtuse), spheres
// (icosphere, staggered UV sphere with obtuse triangles), a strip and its isometric rolling.
#pragma once

#include <Eigen/Geometry>
#include <cmath>
#include <map>
#include <numbers>
#include <random>
#include <utility>
#include <vector>

#include "bodyshape/mesh/mesh.h"

namespace bodyshape::testmesh {

inline Mesh from_lists(const std::vector<Eigen::Vector3d>& P,
                       const std::vector<Eigen::Vector3i>& T) {
  Mesh m;
  m.V.resize(static_cast<Eigen::Index>(P.size()), 3);
  for (size_t i = 0; i < P.size(); ++i) m.V.row(static_cast<Eigen::Index>(i)) = P[i].transpose();
  m.F.resize(static_cast<Eigen::Index>(T.size()), 3);
  for (size_t i = 0; i < T.size(); ++i) m.F.row(static_cast<Eigen::Index>(i)) = T[i].transpose();
  return m;
}

/// nx x ny grid in the z = 0 plane, vertex (i, j) at p0 + i*ex + j*ey (index j*nx + i), each
/// cell split along the (i,j)-(i+1,j+1) diagonal. `jitter` moves every interior vertex by a
/// uniform in-plane offset of up to jitter * cell size per axis (fixed seed).
inline Mesh grid(int nx, int ny, Eigen::Vector2d p0, Eigen::Vector2d ex, Eigen::Vector2d ey,
                 double jitter = 0.0, std::uint64_t seed = 1) {
  std::vector<Eigen::Vector3d> P;
  std::vector<Eigen::Vector3i> T;
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-jitter, jitter);
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i) {
      Eigen::Vector2d p = p0 + i * ex + j * ey;
      if (jitter > 0 && i > 0 && j > 0 && i < nx - 1 && j < ny - 1) p += u(rng) * ex + u(rng) * ey;
      P.emplace_back(p.x(), p.y(), 0.0);
    }
  for (int j = 0; j + 1 < ny; ++j)
    for (int i = 0; i + 1 < nx; ++i) {
      const int a = j * nx + i, b = a + 1, c = a + nx + 1, d = a + nx;
      T.emplace_back(a, b, c);
      T.emplace_back(a, c, d);
    }
  return from_lists(P, T);
}

/// Square grid of side `size` centred at the origin with n x n vertices.
inline Mesh square(int n, double size, double jitter = 0.0, std::uint64_t seed = 1) {
  const double h = size / (n - 1);
  return grid(n, n, {-0.5 * size, -0.5 * size}, {h, 0}, {0, h}, jitter, seed);
}

/// Unit icosphere: icosahedron subdivided `levels` times, vertices projected on the sphere.
inline Mesh icosphere(int levels, double radius = 1.0) {
  const double t = (1.0 + std::sqrt(5.0)) / 2.0;
  std::vector<Eigen::Vector3d> P = {{-1, t, 0}, {1, t, 0}, {-1, -t, 0}, {1, -t, 0},
                                    {0, -1, t}, {0, 1, t}, {0, -1, -t}, {0, 1, -t},
                                    {t, 0, -1}, {t, 0, 1}, {-t, 0, -1}, {-t, 0, 1}};
  for (auto& p : P) p.normalize();
  std::vector<Eigen::Vector3i> T = {{0, 11, 5}, {0, 5, 1},  {0, 1, 7},   {0, 7, 10}, {0, 10, 11},
                                    {1, 5, 9},  {5, 11, 4}, {11, 10, 2}, {10, 7, 6}, {7, 1, 8},
                                    {3, 9, 4},  {3, 4, 2},  {3, 2, 6},   {3, 6, 8},  {3, 8, 9},
                                    {4, 9, 5},  {2, 4, 11}, {6, 2, 10},  {8, 6, 7},  {9, 8, 1}};
  for (int l = 0; l < levels; ++l) {
    std::map<std::pair<int, int>, int> mid;
    auto midpoint = [&](int a, int b) {
      const auto key = std::minmax(a, b);
      auto it = mid.find(key);
      if (it != mid.end()) return it->second;
      P.push_back((P[static_cast<size_t>(a)] + P[static_cast<size_t>(b)]).normalized());
      const int id = static_cast<int>(P.size()) - 1;
      mid.emplace(key, id);
      return id;
    };
    std::vector<Eigen::Vector3i> T2;
    for (const auto& f : T) {
      const int a = midpoint(f[0], f[1]), b = midpoint(f[1], f[2]), c = midpoint(f[2], f[0]);
      T2.emplace_back(f[0], a, c);
      T2.emplace_back(f[1], b, a);
      T2.emplace_back(f[2], c, b);
      T2.emplace_back(a, b, c);
    }
    T = std::move(T2);
  }
  for (auto& p : P) p *= radius;
  return from_lists(P, T);
}

/// Unit UV sphere with `rings` latitude rings between two pole vertices and `segments`
/// vertices per ring, alternate rings rotated by half a segment. With segments small against
/// rings the triangles between rings are flat isosceles ones with an obtuse apex (about 127°
/// for rings = 2 * segments).
inline Mesh staggered_uv_sphere(int rings, int segments) {
  std::vector<Eigen::Vector3d> P;
  std::vector<Eigen::Vector3i> T;
  P.emplace_back(0, 0, 1);
  for (int r = 1; r <= rings; ++r) {
    const double th = std::numbers::pi * r / (rings + 1);
    for (int s = 0; s < segments; ++s) {
      const double ph = 2 * std::numbers::pi * (s + 0.5 * (r % 2)) / segments;
      P.emplace_back(std::sin(th) * std::cos(ph), std::sin(th) * std::sin(ph), std::cos(th));
    }
  }
  P.emplace_back(0, 0, -1);
  const int south = static_cast<int>(P.size()) - 1;
  auto id = [&](int r, int s) {
    return 1 + (r - 1) * segments + ((s % segments) + segments) % segments;
  };
  for (int s = 0; s < segments; ++s) T.emplace_back(0, id(1, s), id(1, s + 1));
  for (int r = 1; r < rings; ++r) {
    // Ring r is rotated by half a segment when r is odd; each edge of one ring and the vertex
    // of the other ring between its ends make a triangle.
    const int odd = r % 2;
    for (int s = 0; s < segments; ++s) {
      T.emplace_back(id(r, s), id(r + 1, s + odd), id(r, s + 1));
      T.emplace_back(id(r + 1, s), id(r + 1, s + 1), id(r, s + 1 - odd));
    }
  }
  for (int s = 0; s < segments; ++s) T.emplace_back(south, id(rings, s + 1), id(rings, s));
  return from_lists(P, T);
}

/// A flat strip [0, length] x [0, width] meshed nx x ny, and optionally rolled isometrically
/// into a cylinder of radius `roll_radius` around the y axis (u -> angle u / roll_radius).
inline Mesh strip(int nx, int ny, double length, double width, double roll_radius = 0.0) {
  Mesh m = grid(nx, ny, {0, 0}, {length / (nx - 1), 0}, {0, width / (ny - 1)});
  if (roll_radius > 0) {
    for (Eigen::Index i = 0; i < m.V.rows(); ++i) {
      const double u = m.V(i, 0), v = m.V(i, 1), a = u / roll_radius;
      m.V.row(i) << roll_radius * std::sin(a), v, roll_radius * (1 - std::cos(a));
    }
  }
  return m;
}

}  // namespace bodyshape::testmesh
