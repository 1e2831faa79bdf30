#include "bodyshape/mesh/primitives.h"

#include <array>
#include <cmath>
#include <map>
#include <numbers>
#include <vector>

#include "bodyshape/core/error.h"

namespace bodyshape {

namespace {

Mesh from_lists(const std::vector<Eigen::Vector3d>& v, const std::vector<std::array<int, 3>>& f) {
  Mesh m;
  m.V.resize(static_cast<Eigen::Index>(v.size()), 3);
  for (size_t i = 0; i < v.size(); ++i) m.V.row(static_cast<Eigen::Index>(i)) = v[i].transpose();
  m.F.resize(static_cast<Eigen::Index>(f.size()), 3);
  for (size_t i = 0; i < f.size(); ++i) {
    for (int k = 0; k < 3; ++k) m.F(static_cast<Eigen::Index>(i), k) = f[i][static_cast<size_t>(k)];
  }
  return m;
}

}  // namespace

Mesh icosphere(double radius, int subdivisions) {
  if (radius <= 0 || subdivisions < 0 || subdivisions > 9) {
    throw InvalidInput("icosphere: need radius > 0 and 0 <= subdivisions <= 9");
  }
  const double t = (1.0 + std::sqrt(5.0)) / 2.0;
  std::vector<Eigen::Vector3d> v = {{-1, t, 0}, {1, t, 0}, {-1, -t, 0}, {1, -t, 0},
                                    {0, -1, t}, {0, 1, t}, {0, -1, -t}, {0, 1, -t},
                                    {t, 0, -1}, {t, 0, 1}, {-t, 0, -1}, {-t, 0, 1}};
  for (auto& p : v) p.normalize();
  std::vector<std::array<int, 3>> f = {{0, 11, 5}, {0, 5, 1},  {0, 1, 7},   {0, 7, 10}, {0, 10, 11},
                                       {1, 5, 9},  {5, 11, 4}, {11, 10, 2}, {10, 7, 6}, {7, 1, 8},
                                       {3, 9, 4},  {3, 4, 2},  {3, 2, 6},   {3, 6, 8},  {3, 8, 9},
                                       {4, 9, 5},  {2, 4, 11}, {6, 2, 10},  {8, 6, 7},  {9, 8, 1}};
  for (int s = 0; s < subdivisions; ++s) {
    std::map<std::pair<int, int>, int> mid;
    auto midpoint = [&](int a, int b) {
      const auto key = std::make_pair(std::min(a, b), std::max(a, b));
      auto it = mid.find(key);
      if (it != mid.end()) return it->second;
      v.push_back((v[static_cast<size_t>(a)] + v[static_cast<size_t>(b)]).normalized());
      const int id = static_cast<int>(v.size()) - 1;
      mid.emplace(key, id);
      return id;
    };
    std::vector<std::array<int, 3>> g;
    g.reserve(f.size() * 4);
    for (const auto& tri : f) {
      const int a = midpoint(tri[0], tri[1]), b = midpoint(tri[1], tri[2]),
                c = midpoint(tri[2], tri[0]);
      g.push_back({tri[0], a, c});
      g.push_back({tri[1], b, a});
      g.push_back({tri[2], c, b});
      g.push_back({a, b, c});
    }
    f.swap(g);
  }
  for (auto& p : v) p *= radius;
  return from_lists(v, f);
}

Mesh uv_sphere(double radius, int rings, int segments) {
  if (radius <= 0 || rings < 2 || segments < 3) {
    throw InvalidInput("uv_sphere: need radius > 0, rings >= 2, segments >= 3");
  }
  std::vector<Eigen::Vector3d> v;
  std::vector<std::array<int, 3>> f;
  v.emplace_back(0, radius, 0);  // north pole
  for (int r = 1; r < rings; ++r) {
    const double theta = std::numbers::pi * r / rings;
    for (int s = 0; s < segments; ++s) {
      const double phi = 2 * std::numbers::pi * s / segments;
      v.emplace_back(radius * std::sin(theta) * std::cos(phi), radius * std::cos(theta),
                     -radius * std::sin(theta) * std::sin(phi));
    }
  }
  v.emplace_back(0, -radius, 0);  // south pole
  const int south = static_cast<int>(v.size()) - 1;
  auto ring = [&](int r, int s) { return 1 + (r - 1) * segments + (s % segments); };
  for (int s = 0; s < segments; ++s) f.push_back({0, ring(1, s), ring(1, s + 1)});
  for (int r = 1; r < rings - 1; ++r) {
    for (int s = 0; s < segments; ++s) {
      f.push_back({ring(r, s), ring(r + 1, s), ring(r + 1, s + 1)});
      f.push_back({ring(r, s), ring(r + 1, s + 1), ring(r, s + 1)});
    }
  }
  for (int s = 0; s < segments; ++s)
    f.push_back({south, ring(rings - 1, s + 1), ring(rings - 1, s)});
  return from_lists(v, f);
}

Mesh grid(double size_x, double size_y, int nx, int ny) {
  if (size_x <= 0 || size_y <= 0 || nx < 1 || ny < 1) {
    throw InvalidInput("grid: need positive sizes and at least one cell per axis");
  }
  std::vector<Eigen::Vector3d> v;
  std::vector<std::array<int, 3>> f;
  for (int j = 0; j <= ny; ++j) {
    for (int i = 0; i <= nx; ++i) v.emplace_back(size_x * i / nx, size_y * j / ny, 0.0);
  }
  auto id = [&](int i, int j) { return j * (nx + 1) + i; };
  for (int j = 0; j < ny; ++j) {
    for (int i = 0; i < nx; ++i) {
      const int a = id(i, j), b = id(i + 1, j), c = id(i + 1, j + 1), d = id(i, j + 1);
      if ((i + j) % 2 == 0) {
        f.push_back({a, b, c});
        f.push_back({a, c, d});
      } else {
        f.push_back({a, b, d});
        f.push_back({b, c, d});
      }
    }
  }
  return from_lists(v, f);
}

Mesh cylinder(double radius_x, double radius_z, double height, int segments, int rings) {
  if (radius_x <= 0 || radius_z <= 0 || height <= 0 || segments < 3 || rings < 1) {
    throw InvalidInput("cylinder: need positive radii and height, segments >= 3, rings >= 1");
  }
  std::vector<Eigen::Vector3d> v;
  std::vector<std::array<int, 3>> f;
  for (int r = 0; r <= rings; ++r) {
    for (int s = 0; s < segments; ++s) {
      const double phi = 2 * std::numbers::pi * s / segments;
      v.emplace_back(radius_x * std::cos(phi), height * r / rings, -radius_z * std::sin(phi));
    }
  }
  auto id = [&](int r, int s) { return r * segments + (s % segments); };
  for (int r = 0; r < rings; ++r) {
    for (int s = 0; s < segments; ++s) {
      f.push_back({id(r, s), id(r, s + 1), id(r + 1, s + 1)});
      f.push_back({id(r, s), id(r + 1, s + 1), id(r + 1, s)});
    }
  }
  v.emplace_back(0, 0, 0);
  const int bottom = static_cast<int>(v.size()) - 1;
  v.emplace_back(0, height, 0);
  const int top = static_cast<int>(v.size()) - 1;
  for (int s = 0; s < segments; ++s) {
    f.push_back({bottom, id(0, s + 1), id(0, s)});
    f.push_back({top, id(rings, s), id(rings, s + 1)});
  }
  return from_lists(v, f);
}

Mesh box(const Eigen::Vector3d& min, const Eigen::Vector3d& max, int n) {
  if (!((max - min).array() > 0).all() || n < 1) {
    throw InvalidInput("box: need max > min on every axis and n >= 1");
  }
  std::vector<Eigen::Vector3d> v;
  std::vector<std::array<int, 3>> f;
  std::map<std::array<long, 3>, int> index;  // shared corner/edge vertices between box faces
  auto vertex = [&](const Eigen::Vector3d& p, const std::array<long, 3>& key) {
    auto it = index.find(key);
    if (it != index.end()) return it->second;
    v.push_back(p);
    index.emplace(key, static_cast<int>(v.size()) - 1);
    return static_cast<int>(v.size()) - 1;
  };
  // Each face: fixed axis a at side (0 = min, 1 = max); u, v axes chosen so (u × v) points out.
  for (int a = 0; a < 3; ++a) {
    for (int side = 0; side < 2; ++side) {
      int u = (a + 1) % 3, w = (a + 2) % 3;
      if (side == 0) std::swap(u, w);
      std::vector<int> ids((n + 1) * (n + 1));
      for (int j = 0; j <= n; ++j) {
        for (int i = 0; i <= n; ++i) {
          std::array<long, 3> key{};
          key[static_cast<size_t>(a)] = side * n;
          key[static_cast<size_t>(u)] = i;
          key[static_cast<size_t>(w)] = j;
          Eigen::Vector3d p;
          for (int c = 0; c < 3; ++c)
            p[c] = min[c] + (max[c] - min[c]) * double(key[static_cast<size_t>(c)]) / n;
          ids[static_cast<size_t>(j * (n + 1) + i)] = vertex(p, key);
        }
      }
      for (int j = 0; j < n; ++j) {
        for (int i = 0; i < n; ++i) {
          const int p00 = ids[static_cast<size_t>(j * (n + 1) + i)],
                    p10 = ids[static_cast<size_t>(j * (n + 1) + i + 1)];
          const int p01 = ids[static_cast<size_t>((j + 1) * (n + 1) + i)],
                    p11 = ids[static_cast<size_t>((j + 1) * (n + 1) + i + 1)];
          f.push_back({p00, p10, p11});
          f.push_back({p00, p11, p01});
        }
      }
    }
  }
  return from_lists(v, f);
}

}  // namespace bodyshape
