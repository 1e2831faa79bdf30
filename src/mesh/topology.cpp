#include "bodyshape/mesh/topology.h"

#include <algorithm>
#include <map>
#include <numeric>
#include <string>
#include <unordered_map>

#include "bodyshape/core/error.h"

namespace bodyshape {

namespace {

void check_faces(const Faces& F, Eigen::Index num_vertices, const char* who) {
  if (F.size() == 0) return;
  const int lo = F.minCoeff();
  const int hi = F.maxCoeff();
  if (lo < 0 || hi >= num_vertices) {
    throw InvalidInput(std::string(who) + ": face index " + std::to_string(lo < 0 ? lo : hi) +
                       " out of range for " + std::to_string(num_vertices) + " vertices");
  }
}

// Unnormalised face normal: cross product, its norm is twice the triangle's area.
Eigen::Vector3d face_cross(const Vertices& V, const Faces& F, Eigen::Index f) {
  const Eigen::Vector3d a = V.row(F(f, 0)), b = V.row(F(f, 1)), c = V.row(F(f, 2));
  return (b - a).cross(c - a);
}

}  // namespace

Eigen::Matrix<int, Eigen::Dynamic, 2, Eigen::RowMajor> edges(const Faces& F) {
  std::vector<std::pair<int, int>> e;
  e.reserve(static_cast<size_t>(F.rows()) * 3);
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    for (int k = 0; k < 3; ++k) {
      const int a = F(f, k), b = F(f, (k + 1) % 3);
      e.emplace_back(std::min(a, b), std::max(a, b));
    }
  }
  std::sort(e.begin(), e.end());
  e.erase(std::unique(e.begin(), e.end()), e.end());
  Eigen::Matrix<int, Eigen::Dynamic, 2, Eigen::RowMajor> E(static_cast<Eigen::Index>(e.size()), 2);
  for (size_t i = 0; i < e.size(); ++i) {
    E(static_cast<Eigen::Index>(i), 0) = e[i].first;
    E(static_cast<Eigen::Index>(i), 1) = e[i].second;
  }
  return E;
}

std::vector<std::vector<int>> vertex_neighbors(const Faces& F, Eigen::Index num_vertices) {
  check_faces(F, num_vertices, "vertex_neighbors");
  std::vector<std::vector<int>> nb(static_cast<size_t>(num_vertices));
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    for (int k = 0; k < 3; ++k) {
      const int a = F(f, k), b = F(f, (k + 1) % 3);
      if (a == b) continue;
      nb[static_cast<size_t>(a)].push_back(b);
      nb[static_cast<size_t>(b)].push_back(a);
    }
  }
  for (auto& n : nb) {
    std::sort(n.begin(), n.end());
    n.erase(std::unique(n.begin(), n.end()), n.end());
  }
  return nb;
}

std::vector<std::vector<int>> vertex_faces(const Faces& F, Eigen::Index num_vertices) {
  check_faces(F, num_vertices, "vertex_faces");
  std::vector<std::vector<int>> vf(static_cast<size_t>(num_vertices));
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    for (int k = 0; k < 3; ++k) {
      auto& list = vf[static_cast<size_t>(F(f, k))];
      if (list.empty() || list.back() != static_cast<int>(f)) list.push_back(static_cast<int>(f));
    }
  }
  return vf;
}

Normals face_normals(const Vertices& V, const Faces& F) {
  check_faces(F, V.rows(), "face_normals");
  Normals N(F.rows(), 3);
#pragma omp parallel for schedule(static) if (F.rows() > 20000)
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    const Eigen::Vector3d c = face_cross(V, F, f);
    const double n = c.norm();
    N.row(f) = n > 0 ? Eigen::Vector3d(c / n) : Eigen::Vector3d::Zero();
  }
  return N;
}

Eigen::VectorXd face_areas(const Vertices& V, const Faces& F) {
  check_faces(F, V.rows(), "face_areas");
  Eigen::VectorXd A(F.rows());
  for (Eigen::Index f = 0; f < F.rows(); ++f) A(f) = 0.5 * face_cross(V, F, f).norm();
  return A;
}

Normals vertex_normals(const Vertices& V, const Faces& F) {
  check_faces(F, V.rows(), "vertex_normals");
  // Area weighting: the unnormalised cross product already carries twice the face area.
  Normals N = Normals::Zero(V.rows(), 3);
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    const Eigen::RowVector3d c = face_cross(V, F, f).transpose();
    for (int k = 0; k < 3; ++k) N.row(F(f, k)) += c;
  }
  for (Eigen::Index i = 0; i < N.rows(); ++i) {
    const double n = N.row(i).norm();
    if (n > 0) N.row(i) /= n;
  }
  return N;
}

Eigen::VectorXd edge_lengths(const Vertices& V, const Faces& F) {
  check_faces(F, V.rows(), "edge_lengths");
  const auto E = edges(F);
  Eigen::VectorXd L(E.rows());
  for (Eigen::Index e = 0; e < E.rows(); ++e) L(e) = (V.row(E(e, 0)) - V.row(E(e, 1))).norm();
  return L;
}

double mean_edge_length(const Vertices& V, const Faces& F) {
  if (F.rows() == 0) return 0.0;
  return edge_lengths(V, F).mean();
}

BoundingBox bounding_box(const Vertices& V) {
  if (V.rows() == 0) throw InvalidInput("bounding_box: the mesh has no vertices");
  BoundingBox b;
  b.min = V.colwise().minCoeff().transpose();
  b.max = V.colwise().maxCoeff().transpose();
  return b;
}

Eigen::VectorXi connected_components(const Faces& F, Eigen::Index num_vertices, int* count) {
  check_faces(F, num_vertices, "connected_components");
  // Union-find with path halving; components are then numbered by their smallest vertex.
  std::vector<int> parent(static_cast<size_t>(num_vertices));
  std::iota(parent.begin(), parent.end(), 0);
  auto find = [&](int x) {
    while (parent[static_cast<size_t>(x)] != x) {
      parent[static_cast<size_t>(x)] = parent[static_cast<size_t>(parent[static_cast<size_t>(x)])];
      x = parent[static_cast<size_t>(x)];
    }
    return x;
  };
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    for (int k = 1; k < 3; ++k) {
      const int a = find(F(f, 0)), b = find(F(f, k));
      if (a != b) parent[static_cast<size_t>(std::max(a, b))] = std::min(a, b);
    }
  }
  Eigen::VectorXi label(num_vertices);
  std::vector<int> id(static_cast<size_t>(num_vertices), -1);
  int next = 0;
  for (Eigen::Index v = 0; v < num_vertices; ++v) {
    const int r = find(static_cast<int>(v));
    if (id[static_cast<size_t>(r)] < 0) id[static_cast<size_t>(r)] = next++;
    label(v) = id[static_cast<size_t>(r)];
  }
  if (count) *count = next;
  return label;
}

std::vector<std::vector<int>> boundary_loops(const Faces& F) {
  // A boundary edge is a directed half-edge a→b whose twin b→a does not exist (for a consistently
  // oriented manifold this is an edge used by one face). Following a→b→... closes each loop.
  std::map<std::pair<int, int>, int> count;
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    for (int k = 0; k < 3; ++k) {
      const int a = F(f, k), b = F(f, (k + 1) % 3);
      ++count[{std::min(a, b), std::max(a, b)}];
    }
  }
  std::unordered_multimap<int, int> next;  // boundary half-edges, oriented as in their face
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    for (int k = 0; k < 3; ++k) {
      const int a = F(f, k), b = F(f, (k + 1) % 3);
      if (count[{std::min(a, b), std::max(a, b)}] == 1) next.emplace(a, b);
    }
  }
  std::vector<std::vector<int>> loops;
  while (!next.empty()) {
    // Start at the smallest vertex for a deterministic result.
    int start = next.begin()->first;
    for (const auto& [a, b] : next) start = std::min(start, a);
    std::vector<int> loop;
    int cur = start;
    while (true) {
      auto it = next.find(cur);
      if (it == next.end()) break;  // open chain at a non-manifold vertex: stop here
      loop.push_back(cur);
      cur = it->second;
      next.erase(it);
      if (cur == start) break;
    }
    loops.push_back(std::move(loop));
  }
  return loops;
}

Mesh submesh(const Mesh& mesh, const std::vector<int>& keep_faces, std::vector<int>* old_index) {
  check_faces(mesh.F, mesh.V.rows(), "submesh");
  std::vector<int> new_index(static_cast<size_t>(mesh.V.rows()), -1);
  for (int f : keep_faces) {
    if (f < 0 || f >= mesh.F.rows()) {
      throw InvalidInput("submesh: face " + std::to_string(f) + " out of range for " +
                         std::to_string(mesh.F.rows()) + " faces");
    }
    for (int k = 0; k < 3; ++k) new_index[static_cast<size_t>(mesh.F(f, k))] = 0;
  }
  std::vector<int> olds;
  for (size_t v = 0; v < new_index.size(); ++v) {
    if (new_index[v] == 0) {
      new_index[v] = static_cast<int>(olds.size());
      olds.push_back(static_cast<int>(v));
    }
  }
  Mesh out;
  const auto nv = static_cast<Eigen::Index>(olds.size());
  out.V.resize(nv, 3);
  if (mesh.has_normals()) out.N.resize(nv, 3);
  if (mesh.has_colors()) out.C.resize(nv, 3);
  for (Eigen::Index i = 0; i < nv; ++i) {
    out.V.row(i) = mesh.V.row(olds[static_cast<size_t>(i)]);
    if (mesh.has_normals()) out.N.row(i) = mesh.N.row(olds[static_cast<size_t>(i)]);
    if (mesh.has_colors()) out.C.row(i) = mesh.C.row(olds[static_cast<size_t>(i)]);
  }
  out.F.resize(static_cast<Eigen::Index>(keep_faces.size()), 3);
  for (size_t i = 0; i < keep_faces.size(); ++i) {
    for (int k = 0; k < 3; ++k) {
      out.F(static_cast<Eigen::Index>(i), k) =
          new_index[static_cast<size_t>(mesh.F(keep_faces[i], k))];
    }
  }
  if (old_index) *old_index = std::move(olds);
  return out;
}

}  // namespace bodyshape
