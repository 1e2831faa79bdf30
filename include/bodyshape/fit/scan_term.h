// Step 4's scan term (DESIGN §5, "The scan term"). Restricted to the shape space, a frame's
// body follows ω(z), which knows nothing of the scan: on generated bodies 10–30 % of its
// vertices ended more than 5 mm outside the scan, bare or dressed, and bare bodies lay 4–5 mm
// from their scans on average. The body is therefore moved by a displacement d minimising
//
//   Σ_j ‖(L d)_j‖² + ω_scan Σ_j h(n_j · (v_j + d_j − q_j))²,
//
// with q_j and n_j the scan vertex nearest to v_j and its outer normal (re-found every round), L
// the combinatorial Laplacian, and h the signed distance outside the scan: clipped at 0 under
// clothes (clothes only make a person look larger, so the body may lie inside the scan but not
// outside it), whole on a minimally dressed scan (the scan is the body's surface: the body hugs
// it from both sides). ‖L d‖² is the smoothness of E_human for small d (its residuals are the
// same Laplace offsets) but quadratic, so each round is one sparse linear solve, where an
// L-BFGS descent on E_human itself failed its line searches next to nearly flipping local frames.
#pragma once

#include "bodyshape/fit/scan_index.h"
#include "bodyshape/mesh/mesh.h"
#include "bodyshape/shape_space/laplace_coordinates.h"

namespace bodyshape {

struct ScanTermOptions {
  /// ω_scan (unitless, 0–10⁶; 0 = off, the paper): the weight of a vertex's squared distance
  /// to the scan against the squared Laplace offsets of the displacement.
  double weight = 1;
  /// false: only the distance outside the scan counts (clothes); true: both sides (minimal
  /// clothing).
  bool two_sided = false;
  /// Pairs farther apart than this (metres, > 0) are not used: the vertex faces a hole of the
  /// scan (soles, armpits, crotch) or a garment's edge, not the surface over it.
  double max_distance = 0.02;
  /// Rounds of (nearest neighbours, linear solve), ≥ 1.
  int rounds = 3;
};

/// The share of the vertices of V more than `distance` metres outside `scan` along its outer
/// normals (vertices within `max_distance` of the scan only count as outside).
double share_outside(const Vertices& V, const ScanIndex& scan, double distance,
                     double max_distance);

/// `start` (#V by 3, topology `topo`) moved by the displacement above: `rounds` times the
/// vertices' pairs (within max_distance, normals agreeing; one-sided: outside the scan only) are
/// found and d is solved for. Returns `start` when the weight is 0 or no pair is found.
/// InvalidInput for options out of range or a mesh that does not match the topology.
Vertices apply_scan_term(const Vertices& start, const LaplaceTopology& topo, const ScanIndex& scan,
                         const ScanTermOptions& options);

}  // namespace bodyshape
