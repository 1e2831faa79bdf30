// The triangle mesh: plain data, Eigen arrays (house style: libigl's V/F, PMP's free functions).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>

namespace bodyshape {

/// #V by 3 vertex positions in metres (row-major so a row is one contiguous point).
using Vertices = Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>;
/// #F by 3 vertex indices of counter-clockwise (outward-facing) triangles.
using Faces = Eigen::Matrix<int, Eigen::Dynamic, 3, Eigen::RowMajor>;
/// #V by 3 unit vectors.
using Normals = Vertices;
/// #V by 3 RGB colours, 0..255.
using Colors = Eigen::Matrix<std::uint8_t, Eigen::Dynamic, 3, Eigen::RowMajor>;

/// A triangle mesh. `N` and `C` are optional: empty (0 rows) or one row per vertex.
/// Vertex order is meaningful (registered meshes share it) and no function reorders it.
struct Mesh {
  Vertices V;
  Faces F;
  Normals N;  ///< optional per-vertex normals
  Colors C;   ///< optional per-vertex colours

  Eigen::Index num_vertices() const { return V.rows(); }
  Eigen::Index num_faces() const { return F.rows(); }
  bool has_normals() const { return N.rows() == V.rows() && N.rows() > 0; }
  bool has_colors() const { return C.rows() == V.rows() && C.rows() > 0; }
};

}  // namespace bodyshape
