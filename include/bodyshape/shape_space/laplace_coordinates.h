// Localised Laplace coordinates (paper §4.2, after Wuhrer, Shu & Xi 2012): the posture-invariant
// per-vertex shape descriptor the shape space is built on.
//
// For vertex v_j with one-ring N1(j) the combinatorial Laplace offset is
//   Δ_j = v_j − (1/deg j) Σ_{k∈N1(j)} v_k                                        (paper §4.2, eq.
//   1)
// and it is expressed in the local orthonormal frame
//   f1 = n_j                          (unit area-weighted vertex normal, see below)
//   f2 = normalise(e − (e·n_j) n_j),  e = v_k − v_j with k the fixed "first neighbour" of j
//   f3 = f1 × f2
// as ω_j = (Δ_j·f1, Δ_j·f2, Δ_j·f3), so Δ_j = Σ_c ω_j^c f_c(v_j)                  (paper §4.2, eq.
// 2) which is invariant to rigid motions of the one-ring of v_j.
//
// The vertex normal is n_j = N_j/‖N_j‖ with N_j = Σ_{f∋j} (p1 − p0) × (p2 − p0): the mean of the
// incident face normals weighted by face area (the cross product carries twice the area). This is
// the definition of `vertex_normals` (mesh/topology.h); the encoding here and the energy E_human
// (reconstruction.h) share one implementation of it, because E_human differentiates it.
#pragma once

#include <Eigen/Core>
#include <Eigen/SparseCore>
#include <vector>

#include "bodyshape/mesh/mesh.h"

namespace bodyshape {

/// Precomputed connectivity of a template topology shared by every mesh of a database: the
/// one-ring of every vertex (compressed rows), the fixed first neighbour of every vertex
/// (paper §4.2: "an arbitrary but fixed neighbor ... the same first neighbor for all of the
/// parameterized meshes") and the reverse maps the analytic gradient of E_human needs.
/// Immutable after construction; cheap to share by const reference.
class LaplaceTopology {
 public:
  LaplaceTopology() = default;

  /// From the template's faces (#F by 3) and vertex count. The first neighbour of vertex j is its
  /// smallest-index one-ring neighbour: deterministic, depends only on the connectivity, so every
  /// mesh in the topology gets the same choice. Throws InvalidInput if a face index is out of
  /// range or a vertex has no neighbour (the Laplacian is undefined there).
  LaplaceTopology(const Faces& F, Eigen::Index num_vertices);

  /// As above, but the first neighbour of j is the neighbour with the longest edge in the template
  /// mesh `template_V` (#V by 3; ties: smallest index). Preferred for real templates: f2 turns
  /// by about ‖Δ_j‖/‖v_k − v_j‖ per unit of tangential displacement, so on a short first edge
  /// (1 mm at the fingers of the MakeHuman body, where ‖Δ‖ reaches 3 mm) the frame is unstable
  /// and the fixed-frame iteration diverges; the longest edge is never shorter than ‖Δ_j‖.
  LaplaceTopology(const Faces& F, const Vertices& template_V);

  /// As above with a stored first-neighbour choice (#V entries, e.g. read from a model file);
  /// throws InvalidInput if first_neighbor[j] is not a one-ring neighbour of j.
  LaplaceTopology(const Faces& F, Eigen::Index num_vertices, std::vector<int> first_neighbor);

  Eigen::Index num_vertices() const { return static_cast<Eigen::Index>(first_neighbor_.size()); }
  const Faces& faces() const { return F_; }

  /// One-ring of j (ascending): ring_index()[ring_start()[j] .. ring_start()[j+1]).
  const std::vector<int>& ring_start() const { return ring_start_; }
  const std::vector<int>& ring_index() const { return ring_index_; }
  int degree(Eigen::Index j) const { return ring_start_[j + 1] - ring_start_[j]; }

  /// #V first-neighbour indices k(j).
  const std::vector<int>& first_neighbor() const { return first_neighbor_; }

  /// Reverse of first_neighbor: the vertices j with k(j) = i, in compressed rows.
  const std::vector<int>& first_of_start() const { return first_of_start_; }
  const std::vector<int>& first_of_index() const { return first_of_index_; }

  /// Incident faces of every vertex, in compressed rows (ascending face index).
  const std::vector<int>& face_start() const { return face_start_; }
  const std::vector<int>& face_index() const { return face_index_; }

 private:
  void build(const Faces& F, Eigen::Index num_vertices);

  Faces F_;
  std::vector<int> ring_start_, ring_index_;
  std::vector<int> first_neighbor_;
  std::vector<int> first_of_start_, first_of_index_;
  std::vector<int> face_start_, face_index_;
};

/// The local orthonormal frames of paper §4.2, each #V by 3 (rows are unit vectors). A vertex
/// whose normal vanishes (all incident faces degenerate) gets zero rows; a vertex whose first
/// edge is parallel to its normal gets an arbitrary (deterministic) tangent f2.
struct LocalFrames {
  Normals f1;  ///< unit area-weighted vertex normal
  Normals f2;  ///< unit tangent towards the first neighbour
  Normals f3;  ///< f1 × f2
};

/// Local frames of the mesh V (#V by 3, metres) in the topology `topo`.
LocalFrames local_frames(const Vertices& V, const LaplaceTopology& topo);

/// #V by 3 combinatorial Laplace offsets Δ_j (metres), paper §4.2 eq. 1.
Vertices laplace_offsets(const Vertices& V, const LaplaceTopology& topo);

/// #V by #V combinatorial Laplacian L (row j: 1 at j, −1/deg j at each one-ring neighbour), so
/// laplace_offsets(V) = L V.
Eigen::SparseMatrix<double> combinatorial_laplacian(const LaplaceTopology& topo);

/// #V by 3 localised Laplace coordinates ω (metres): row j = (Δ_j·f1, Δ_j·f2, Δ_j·f3).
Vertices laplace_coordinates(const Vertices& V, const LaplaceTopology& topo);

/// Σ_c ω_j^c f_c(v_j) for every vertex (#V by 3): the Laplace offsets the coordinates ω prescribe
/// in the frames of V (the right-hand side of paper eq. 7).
Vertices offsets_from_coordinates(const Vertices& omega, const LocalFrames& frames);

/// The raw (unweighted) feature vector of paper §4.2, length 3#V + 1: [ω_0^1, ω_0^2, ω_0^3,
/// ω_1^1, ..., s] with s the scale (average geodesic distance, metres). The PCA weights the last
/// entry (ShapeSpace::scale_weight).
Eigen::VectorXd feature_vector(const Vertices& omega, double scale);

/// Splits a raw feature vector (length 3#V + 1) into ω (#V by 3) and s.
void split_feature_vector(const Eigen::VectorXd& feature, Vertices& omega, double& scale);

}  // namespace bodyshape
