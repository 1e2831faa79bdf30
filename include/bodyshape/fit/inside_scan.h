// Step 4's scan term (DESIGN §5, "Inside the scan"): clothes can only make a person look larger,
// so a frame's estimated body may not lie outside its scan. Restricted to the shape space, the
// body follows ω(z), which knows nothing of the scan, and pushes through it (on generated bodies
// 10–30 % of a frame body's vertices ended more than 5 mm outside the scan, bare or dressed). The
// body is therefore moved by a displacement d minimising
//
//   Σ_j ‖(L d)_j‖² + ω_scan Σ_j [ n_j · (v_j + d_j − q_j) ]₊²,
//
// with q_j and n_j the scan vertex nearest to v_j and its outer normal (re-found every round) and
// L the combinatorial Laplacian. ‖L d‖² is the smoothness of E_human for small d (its residuals
// are the same Laplace offsets) but quadratic, so each round is one sparse linear solve, where an
// L-BFGS descent on E_human itself failed its line searches next to nearly flipping local frames.
#pragma once

#include "bodyshape/fit/scan_index.h"
#include "bodyshape/mesh/mesh.h"
#include "bodyshape/shape_space/laplace_coordinates.h"

namespace bodyshape {

struct InsideScanOptions {
  /// ω_scan (unitless, ≥ 0; 0 = off, the paper): the weight of a vertex's squared distance
  /// outside the scan against the squared Laplace offsets of the displacement.
  double weight = 1;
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
/// vertices outside the scan (pairs within max_distance whose normals agree) are found and d is
/// solved for. Returns `start` when the weight is 0 or no vertex is outside. InvalidInput for
/// options out of range or a mesh that does not match the topology.
Vertices keep_inside_scan(const Vertices& start, const LaplaceTopology& topo, const ScanIndex& scan,
                          const InsideScanOptions& options);

}  // namespace bodyshape
