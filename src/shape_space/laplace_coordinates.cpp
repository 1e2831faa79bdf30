// Localised Laplace coordinates (paper §4.2).
#include "bodyshape/shape_space/laplace_coordinates.h"

#include <string>

#include "bodyshape/core/error.h"
#include "bodyshape/mesh/topology.h"
#include "shape_space/frame_math.h"

namespace bodyshape {

namespace {

void to_compressed(const std::vector<std::vector<int>>& lists, std::vector<int>& start,
                   std::vector<int>& index) {
  start.assign(lists.size() + 1, 0);
  for (std::size_t i = 0; i < lists.size(); ++i)
    start[i + 1] = start[i] + static_cast<int>(lists[i].size());
  index.clear();
  index.reserve(static_cast<std::size_t>(start.back()));
  for (const auto& l : lists) index.insert(index.end(), l.begin(), l.end());
}

}  // namespace

void LaplaceTopology::build(const Faces& F, Eigen::Index num_vertices) {
  if (num_vertices <= 0) throw InvalidInput("LaplaceTopology: the mesh has no vertices");
  if (F.rows() > 0 && (F.minCoeff() < 0 || F.maxCoeff() >= num_vertices))
    throw InvalidInput("LaplaceTopology: a face index is outside 0.." +
                       std::to_string(num_vertices - 1));
  F_ = F;
  const auto rings = vertex_neighbors(F, num_vertices);
  for (Eigen::Index j = 0; j < num_vertices; ++j)
    if (rings[j].empty())
      throw InvalidInput("LaplaceTopology: vertex " + std::to_string(j) +
                         " has no neighbour (isolated vertex; the Laplacian is undefined)");
  to_compressed(rings, ring_start_, ring_index_);
  to_compressed(vertex_faces(F, num_vertices), face_start_, face_index_);
}

LaplaceTopology::LaplaceTopology(const Faces& F, Eigen::Index num_vertices) {
  build(F, num_vertices);
  // First neighbour: the smallest-index one-ring neighbour (the rings are sorted ascending).
  first_neighbor_.resize(num_vertices);
  for (Eigen::Index j = 0; j < num_vertices; ++j) first_neighbor_[j] = ring_index_[ring_start_[j]];
  std::vector<std::vector<int>> rev(num_vertices);
  for (Eigen::Index j = 0; j < num_vertices; ++j)
    rev[first_neighbor_[j]].push_back(static_cast<int>(j));
  to_compressed(rev, first_of_start_, first_of_index_);
}

LaplaceTopology::LaplaceTopology(const Faces& F, const Vertices& template_V) {
  build(F, template_V.rows());
  first_neighbor_.resize(template_V.rows());
  for (Eigen::Index j = 0; j < template_V.rows(); ++j) {
    int best = ring_index_[ring_start_[j]];
    double best_len = -1;
    for (int a = ring_start_[j]; a < ring_start_[j + 1]; ++a) {
      const double len = (template_V.row(ring_index_[a]) - template_V.row(j)).squaredNorm();
      if (len > best_len) {  // strict: ties keep the smaller index (rings are ascending)
        best_len = len;
        best = ring_index_[a];
      }
    }
    first_neighbor_[j] = best;
  }
  std::vector<std::vector<int>> rev(template_V.rows());
  for (Eigen::Index j = 0; j < template_V.rows(); ++j)
    rev[first_neighbor_[j]].push_back(static_cast<int>(j));
  to_compressed(rev, first_of_start_, first_of_index_);
}

LaplaceTopology::LaplaceTopology(const Faces& F, Eigen::Index num_vertices,
                                 std::vector<int> first_neighbor) {
  build(F, num_vertices);
  if (static_cast<Eigen::Index>(first_neighbor.size()) != num_vertices)
    throw InvalidInput("LaplaceTopology: first_neighbor has " +
                       std::to_string(first_neighbor.size()) + " entries, expected " +
                       std::to_string(num_vertices));
  for (Eigen::Index j = 0; j < num_vertices; ++j) {
    bool found = false;
    for (int a = ring_start_[j]; a < ring_start_[j + 1]; ++a)
      found = found || ring_index_[a] == first_neighbor[j];
    if (!found)
      throw InvalidInput("LaplaceTopology: first_neighbor[" + std::to_string(j) +
                         "] = " + std::to_string(first_neighbor[j]) +
                         " is not a neighbour of vertex " + std::to_string(j));
  }
  first_neighbor_ = std::move(first_neighbor);
  std::vector<std::vector<int>> rev(num_vertices);
  for (Eigen::Index j = 0; j < num_vertices; ++j)
    rev[first_neighbor_[j]].push_back(static_cast<int>(j));
  to_compressed(rev, first_of_start_, first_of_index_);
}

namespace {

void check_vertices(const Vertices& V, const LaplaceTopology& topo, const char* what) {
  if (V.rows() != topo.num_vertices())
    throw InvalidInput(std::string(what) + ": the mesh has " + std::to_string(V.rows()) +
                       " vertices, the topology " + std::to_string(topo.num_vertices()));
}

}  // namespace

LocalFrames local_frames(const Vertices& V, const LaplaceTopology& topo) {
  check_vertices(V, topo, "local_frames");
  Vertices cross;
  detail::face_crosses(V, topo.faces(), cross);
  LocalFrames fr;
  const Eigen::Index n = V.rows();
  fr.f1.resize(n, 3);
  fr.f2.resize(n, 3);
  fr.f3.resize(n, 3);
#pragma omp parallel for schedule(static) if (n > detail::kParallelMin)
  for (Eigen::Index j = 0; j < n; ++j) {
    const detail::Frame f = detail::vertex_frame(V, topo, cross, j);
    fr.f1.row(j) = f.f1.transpose();
    fr.f2.row(j) = f.f2.transpose();
    fr.f3.row(j) = f.f3.transpose();
  }
  return fr;
}

Vertices laplace_offsets(const Vertices& V, const LaplaceTopology& topo) {
  check_vertices(V, topo, "laplace_offsets");
  Vertices D(V.rows(), 3);
#pragma omp parallel for schedule(static) if (V.rows() > detail::kParallelMin)
  for (Eigen::Index j = 0; j < V.rows(); ++j)
    D.row(j) = detail::laplace_offset(V, topo, j).transpose();
  return D;
}

Eigen::SparseMatrix<double> combinatorial_laplacian(const LaplaceTopology& topo) {
  const Eigen::Index n = topo.num_vertices();
  std::vector<Eigen::Triplet<double>> t;
  t.reserve(topo.ring_index().size() + static_cast<std::size_t>(n));
  for (Eigen::Index j = 0; j < n; ++j) {
    const double w = 1.0 / topo.degree(j);
    t.emplace_back(static_cast<int>(j), static_cast<int>(j), 1.0);
    for (int a = topo.ring_start()[j]; a < topo.ring_start()[j + 1]; ++a)
      t.emplace_back(static_cast<int>(j), topo.ring_index()[a], -w);
  }
  Eigen::SparseMatrix<double> L(n, n);
  L.setFromTriplets(t.begin(), t.end());
  return L;
}

Vertices laplace_coordinates(const Vertices& V, const LaplaceTopology& topo) {
  check_vertices(V, topo, "laplace_coordinates");
  Vertices cross;
  detail::face_crosses(V, topo.faces(), cross);
  Vertices omega(V.rows(), 3);
#pragma omp parallel for schedule(static) if (V.rows() > detail::kParallelMin)
  for (Eigen::Index j = 0; j < V.rows(); ++j) {
    const detail::Frame f = detail::vertex_frame(V, topo, cross, j);
    const Eigen::Vector3d d = detail::laplace_offset(V, topo, j);
    omega.row(j) << d.dot(f.f1), d.dot(f.f2), d.dot(f.f3);
  }
  return omega;
}

Vertices offsets_from_coordinates(const Vertices& omega, const LocalFrames& frames) {
  if (omega.rows() != frames.f1.rows())
    throw InvalidInput("offsets_from_coordinates: omega has " + std::to_string(omega.rows()) +
                       " rows, the frames " + std::to_string(frames.f1.rows()));
  Vertices D(omega.rows(), 3);
  for (Eigen::Index j = 0; j < omega.rows(); ++j)
    D.row(j) = omega(j, 0) * frames.f1.row(j) + omega(j, 1) * frames.f2.row(j) +
               omega(j, 2) * frames.f3.row(j);
  return D;
}

Eigen::VectorXd feature_vector(const Vertices& omega, double scale) {
  Eigen::VectorXd x(3 * omega.rows() + 1);
  // Vertices is row-major, so its storage is already [ω_0^1, ω_0^2, ω_0^3, ω_1^1, ...].
  x.head(3 * omega.rows()) = Eigen::Map<const Eigen::VectorXd>(omega.data(), 3 * omega.rows());
  x(3 * omega.rows()) = scale;
  return x;
}

void split_feature_vector(const Eigen::VectorXd& feature, Vertices& omega, double& scale) {
  if (feature.size() < 1 || (feature.size() - 1) % 3 != 0)
    throw InvalidInput("split_feature_vector: length " + std::to_string(feature.size()) +
                       " is not 3·#V + 1");
  const Eigen::Index n = (feature.size() - 1) / 3;
  omega.resize(n, 3);
  Eigen::Map<Eigen::VectorXd>(omega.data(), 3 * n) = feature.head(3 * n);
  scale = feature(3 * n);
}

}  // namespace bodyshape
