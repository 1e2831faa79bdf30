// Mesh decimation: fewer vertices for the same surface, e.g. a scan brought to the resolution of a
// real capture (docs/DESIGN.md §9). Quadric edge collapse (Garland & Heckbert 1997) by
// meshoptimizer, which Debian packages and which keeps the mesh's topology: no collapse joins two
// sheets, closes a hole or flips a face.
#pragma once

#include <Eigen/Core>

#include "bodyshape/mesh/mesh.h"

namespace bodyshape {

/// What `simplify` did.
struct SimplifyResult {
  Mesh mesh;  ///< the decimated mesh; its vertices are a subset of the input's, in input order
  /// Per output vertex, its index in the input mesh (so that per-vertex data can follow).
  Eigen::VectorXi source_vertex;
  /// Largest distance between the two surfaces that the collapses allowed, as meshoptimizer
  /// estimates it from its quadrics, metres.
  double error = 0;
};

/// The mesh with at most `target_vertices` vertices (referenced by a face), by quadric edge
/// collapse. The surviving vertices keep their positions, colours and normals (normals are
/// re-estimated from the new faces when the input had them); unreferenced input vertices are
/// dropped. A mesh already at or under the target is returned with its unreferenced vertices
/// dropped. When collapses that keep the topology run out first (e.g. a target below what the
/// holes' borders need), the result has more vertices than asked: the caller sees
/// `mesh.num_vertices()`. InvalidInput for a target below 4, non-finite vertices or faces that
/// index outside the vertices.
SimplifyResult simplify(const Mesh& mesh, Eigen::Index target_vertices);

}  // namespace bodyshape
