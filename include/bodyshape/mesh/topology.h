// Combinatorial and geometric queries on a triangle mesh (free functions on plain data).
#pragma once

#include <Eigen/Core>
#include <vector>

#include "bodyshape/mesh/mesh.h"

namespace bodyshape {

/// #E by 2 unique undirected edges (smaller index first), sorted.
Eigen::Matrix<int, Eigen::Dynamic, 2, Eigen::RowMajor> edges(const Faces& F);

/// Per vertex, its one-ring neighbours (sorted ascending, unique). `num_vertices` includes
/// isolated vertices, which get an empty list.
std::vector<std::vector<int>> vertex_neighbors(const Faces& F, Eigen::Index num_vertices);

/// Per vertex, the faces incident to it (ascending).
std::vector<std::vector<int>> vertex_faces(const Faces& F, Eigen::Index num_vertices);

/// #F unit face normals (zero for degenerate faces).
Normals face_normals(const Vertices& V, const Faces& F);

/// #F face areas in m².
Eigen::VectorXd face_areas(const Vertices& V, const Faces& F);

/// #V unit vertex normals, area-weighted mean of incident face normals (zero if isolated).
Normals vertex_normals(const Vertices& V, const Faces& F);

/// Lengths of `edges(F)`, in the same order.
Eigen::VectorXd edge_lengths(const Vertices& V, const Faces& F);

/// Mean edge length in metres (0 for a mesh without faces).
double mean_edge_length(const Vertices& V, const Faces& F);

struct BoundingBox {
  Eigen::Vector3d min = Eigen::Vector3d::Zero();
  Eigen::Vector3d max = Eigen::Vector3d::Zero();
  Eigen::Vector3d extent() const { return max - min; }
  Eigen::Vector3d center() const { return 0.5 * (min + max); }
};
/// Axis-aligned bounding box of the vertices (InvalidInput if there are none).
BoundingBox bounding_box(const Vertices& V);

/// Connected components over faces: per vertex a component id 0..k-1 (isolated vertices get
/// their own id); components numbered by their smallest vertex index.
Eigen::VectorXi connected_components(const Faces& F, Eigen::Index num_vertices,
                                     int* count = nullptr);

/// Boundary loops: each an ordered cycle of vertex indices along edges used by one face only.
std::vector<std::vector<int>> boundary_loops(const Faces& F);

/// The sub-mesh made of the faces `keep_faces`, with vertices renumbered in ascending order of
/// their old index; `old_index` (if given) receives, per new vertex, its index in `mesh`.
Mesh submesh(const Mesh& mesh, const std::vector<int>& keep_faces,
             std::vector<int>* old_index = nullptr);

}  // namespace bodyshape
