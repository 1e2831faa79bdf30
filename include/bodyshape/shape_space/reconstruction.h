// Reconstruction of a mesh from localised Laplace coordinates: minimisation of E_human
// (paper §5.4, eq. 8), started from a given mesh T_i so that its posture is kept, then the
// scaling to the scale s of the shape space point (DESIGN §5).
//
//   E_human(v) = Σ_j ‖ v_j − (1/deg j) Σ_{k∈N1(j)} v_k − (ω_j^1 f1(v_j) + ω_j^2 f2(v_j)
//                                                          + ω_j^3 f3(v_j)) ‖²        (eq. 8)
//
// with the frames f (laplace_coordinates.h) functions of v: f1 through the area-weighted normal
// (the faces around v_j), f2 and f3 also through the first neighbour v_k. The gradient below is
// exact, including these dependencies.
//
// Null space: E_human is invariant to translations (Laplacian rows sum to zero, frames are
// translation invariant) and to rotations (frames rotate with the mesh). Both are harmless for the
// quasi-Newton method: every gradient sums to zero over the vertices, so no step moves the
// centroid, and the rotation is the one of the start mesh (that is how the posture is kept).
// The result is nevertheless re-centred on the start's centroid exactly.
#pragma once

#include <Eigen/Core>
#include <Eigen/SparseCore>
#include <functional>
#include <string>
#include <vector>

#include "bodyshape/mesh/mesh.h"
#include "bodyshape/shape_space/laplace_coordinates.h"

namespace bodyshape {

/// E_human (paper eq. 8) of the mesh V (#V by 3, metres) for target coordinates ω (#V by 3,
/// metres), in m². If `gradient` is given it receives ∂E/∂V (#V by 3).
double human_energy(const Vertices& V, const LaplaceTopology& topo, const Vertices& omega,
                    Vertices* gradient = nullptr);

enum class ReconstructionStatus {
  Converged,         ///< gradient or energy-change tolerance reached
  MaxIterations,     ///< the iteration limit was reached first
  LineSearchFailed,  ///< the L-BFGS line search could not decrease E_human any further
};

const char* to_string(ReconstructionStatus status);

struct ReconstructionOptions {
  /// L-BFGS (paper §5.4: quasi-Newton from T_i): maximum iterations.
  int max_iterations = 2000;
  /// L-BFGS: number of correction pairs kept (LBFGS++ `m`).
  int history = 10;
  /// L-BFGS stops when ‖∇E‖ ≤ gradient_tolerance · ‖∇E(T_i)‖.
  double gradient_tolerance = 1e-9;
  /// L-BFGS also stops when E decreased by less than energy_tolerance · E(T_i) over the last
  /// 10 iterations (0 disables the test). This is the test that ends a minimisation whose
  /// minimum is not zero (ω from a point of the shape space rather than from a mesh).
  double energy_tolerance = 1e-12;

  /// Posture anchor (not in the paper): L-BFGS minimises E_human(V) + λ Σ_k ‖(A V)_k − (A V₀)_k‖²
  /// with V₀ the start, A the rows of `anchor` (not owned; null = the paper's E_human alone)
  /// and λ = anchor_weight. Both terms are in m² and, for rows that average over regions of
  /// the surface, roughly independent of the resolution (E_human sums #V squared residuals of
  /// size ∝ edge length).
  const Eigen::SparseMatrix<double, Eigen::RowMajor>* anchor = nullptr;
  double anchor_weight = 0;

  /// Target scale s (metres, the average geodesic distance of the shape space point); ≤ 0 skips
  /// the final scaling. With s > 0, `average_geodesic_distance` must be set: after minimisation
  /// the mesh is scaled about its centroid by s / average_geodesic_distance(V, F) (DESIGN §5).
  double target_scale = 0;
  std::function<double(const Vertices&, const Faces&)> average_geodesic_distance;
};

struct ReconstructionResult {
  Vertices V;  ///< #V by 3 reconstructed vertices (metres)
  ReconstructionStatus status = ReconstructionStatus::Converged;
  int iterations = 0;         ///< L-BFGS iterations (a run ending in a failed line search
                              ///< counts one; see `evaluations`)
  int evaluations = 0;        ///< evaluations of E_human and its gradient by L-BFGS
  double initial_energy = 0;  ///< E_human at the start mesh, m²
  double final_energy = 0;    ///< E_human at the result before scaling, m²
  double scale_factor = 1;    ///< factor applied about the centroid (1 if not scaled)
  double seconds = 0;         ///< wall time
  std::string message;        ///< one line: method, status, energies
};

/// Deforms `start` (#V by 3, the mesh T_i in the topology `topo`) so that its localised Laplace
/// coordinates become `omega` (#V by 3), by minimising E_human (paper eq. 8); then scales it to
/// `options.target_scale` if set. Throws InvalidInput for mismatched sizes or bad options;
/// non-convergence is a status.
ReconstructionResult reconstruct_from_coordinates(const Vertices& start,
                                                  const LaplaceTopology& topo,
                                                  const Vertices& omega,
                                                  const ReconstructionOptions& options = {});

/// Scales V about its centroid by target_scale / current_scale (DESIGN §5: "scale about the
/// centroid so the average geodesic distance matches s"); returns the factor.
double scale_about_centroid(Vertices& V, double current_scale, double target_scale);

}  // namespace bodyshape

namespace bodyshape {

struct ShapeSpace;

/// Options of the restriction step (paper §5.4) over all frames jointly.
struct RestrictionOptions {
  /// Squared Mahalanobis bound of paper §5.4 (see bound_to_ellipsoid), ≥ 0. 0 (default): three
  /// standard deviations in the space's c dimensions, mahalanobis_bound(3, c) (DESIGN §5); the
  /// paper's text, 9, is that for c = 1.
  double bound = 0;
  /// The bound for a space of `components` components.
  double bound_for(Eigen::Index components) const;
  /// Per-frame confidence weights of paper §5.4 (empty: plain mean of the projections).
  std::vector<double> confidence;
  /// Options of each E_human minimisation; target_scale and average_geodesic_distance are set by
  /// restrict_to_shape_space.
  ReconstructionOptions reconstruction;
  /// Per frame (empty: none, the paper): Δ_i, the change of the Laplace coordinates that frame
  /// i's posture alone makes (#V by 3, metres; posture_offsets()). The localised coordinates are
  /// only nearly posture invariant (DESIGN §5, "Posture offsets"): with Δ, frame i is projected
  /// from ω(T_i) − Δ_i and deformed to ω(z) + Δ_i.
  std::vector<Vertices> posture_offsets;
};

struct RestrictionResult {
  std::vector<Eigen::VectorXd> projections;  ///< z_i of every frame T_i
  std::vector<double> frame_scales;          ///< s_i of every frame T_i (their projections')
  Eigen::VectorXd mean;                      ///< (weighted) mean of the projections
  Eigen::VectorXd z;                         ///< the representative after the bound
  bool bounded = false;                      ///< whether the bound moved the mean
  double scale = 0;                          ///< s reconstructed from z (metres)
  std::vector<ReconstructionResult> frames;  ///< every T_i deformed to ω(z) (+ Δ_i), scaled to s
};

/// Δ of RestrictionOptions::posture_offsets for a body in the posture of `posed`: the Laplace
/// coordinates of `posed` (a template in that posture, e.g. posed by linear blend skinning) minus
/// those of `rest` (the same template in the standard posture) times `scale` (the posture's size
/// relative to `rest`). Both #V by 3 in `topo`.
Vertices posture_offsets(const Vertices& posed, const Vertices& rest, double scale,
                         const LaplaceTopology& topo);

/// The restriction step of paper §5.4: project every frame T_i (#V by 3 each, topology `topo`)
/// with its scale average_geodesic_distance(T_i), take the (confidence-weighted) mean, bound it
/// to the ellipsoid, reconstruct ω and s, deform every T_i to ω by minimising E_human from T_i,
/// and scale each about its centroid so that its average geodesic distance is s.
RestrictionResult restrict_to_shape_space(
    const ShapeSpace& space, const LaplaceTopology& topo, const std::vector<Vertices>& frames,
    const std::function<double(const Vertices&, const Faces&)>& average_geodesic_distance,
    const RestrictionOptions& options = {});

}  // namespace bodyshape
