// Shape fitting (paper §5.3, DESIGN §6 step 3): the template T, already posed to frame F_i by
// posture fitting, is deformed vertex by vertex towards the scan. Vertex v_j gets a translation
// t_j and a rotation (axis r_j, angle α_j) about itself,
//   A_j = A(v_j) A(r_j, α_j) A(t_j) A(−v_j),   so   A_j v_j = v_j + R(r_j, α_j) t_j,
// and E_shape (paper eq. E_shape) is minimised over all (t_j, r_j, α_j), nearest neighbours
// re-found each outer iteration (ICP style) and ω_smooth relaxed by the paper's schedule.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "bodyshape/core/status.h"
#include "bodyshape/fit/scan_index.h"
#include "bodyshape/mesh/mesh.h"

namespace bodyshape {

/// Parameters per template vertex in the flat parameter vector: t_j (3), r_j (3), α_j (1), in
/// this order; vertex j occupies entries [7j, 7j + 7).
inline constexpr int kShapeParamsPerVertex = 7;

struct ShapeFitOptions {
  /// ω_data and ω_clothing (paper §5.3: both 1). Units: the data term is in m², the clothing
  /// term ρ in m (it is linear in the paper), so in metres ρ's pull (gradient magnitude ω_clothing)
  /// outweighs the data term's (2 ω_data ‖A_j v_j − NN‖) for residuals below 0.5 m: a vertex
  /// outside the scan is drawn firmly onto the tangent plane of its nearest neighbour.
  double data_weight = 1;
  double clothing_weight = 1;
  /// ω_smooth^(0) = 5, relaxed ω ← 0.5 ω per stage; stop once ω < 0.1 (paper §5.3).
  double smooth_weight_start = 5;
  double smooth_weight_factor = 0.5;
  double smooth_weight_min = 0.1;
  /// Stop when |E^(t−1) − E^(t)| / E^(t−1) < this between successive ω_smooth stages (paper
  /// §5.3: 0.001). E^(t) is the energy at the end of stage t (with that stage's ω_smooth).
  double relative_tolerance = 1e-3;
  /// "Whenever the energy does not change much" (paper §5.3, not quantified): a stage (fixed
  /// ω_smooth) ends when one ICP step (new nearest neighbours, then a solve) changes the energy
  /// by less than this fraction. We reuse the paper's stop threshold.
  double stage_tolerance = 1e-3;
  /// ICP steps (nearest neighbours re-found) per stage at most, ≥ 1. Three: the stages rarely
  /// meet stage_tolerance before the cap, and ten cost 2.5× the time of step 3 with the same
  /// error of the result (docs/RESULTS.md, "Solvers and stopping"); the `paper` preset runs ten,
  /// nearer its "until the energy does not change much".
  int max_icp_iterations_per_stage = 3;
  /// L-BFGS iterations (the paper's quasi-Newton method) per ICP step at most. The
  /// correspondences change after each step anyway, so longer solves cost time without lowering
  /// the error of T_i to the truth (docs/RESULTS.md, "Design decisions").
  int max_solver_iterations = 20;
  /// Solve for the rotations (r_j, α_j) as well as the translations t_j (the paper). Off: the
  /// rotations stay at their start (α_j = 0) and each solve runs over t alone, at less than half
  /// the cost. A_j v_j = v_j + R t_j moves v_j by |t_j| whatever R, and the smoothness term
  /// weighs a change of rotation (radians) against one of translation (metres), so the paper's
  /// rotations barely leave their start: they moved no vertex by more than 25 µm on bodies,
  /// dressed scans and ellipsoids (docs/DESIGN.md §6, "Solvers"). The `paper` preset turns it on.
  bool rotations = false;
  /// Data and clothing terms only where the angle between the deformed template's outer vertex
  /// normal and the nearest neighbour's scan normal is at most this (radians; paper: 90°).
  double max_normal_angle = 1.5707963267948966;
  /// d = this × the mean edge length of the posed template (paper: twice); D_j = template
  /// vertices within d of v_j (Euclidean, on the posed template, j excluded).
  double neighbourhood_factor = 2;
  /// The paper's d is one global length (twice the mean edge length), and its text says the
  /// smoothness couples "close-by points (measured with respect to the local mesh resolution)":
  /// the same on the paper's near-uniform meshes. The MakeHuman body is far from uniform (its
  /// face and hands are dense): with the global d the median |D_j| is 90 (1.4 M pairs, stiff
  /// dense regions) and 360 torso vertices have no neighbour. With this set, the radius of a
  /// pair is min(d_j, d_k), d_j = neighbourhood_factor × the mean length of the edges at v_j
  /// (shape_neighbourhoods_local). Off = the paper's global d.
  bool local_neighbourhoods = true;
  /// Called after every stage with its index and final energy.
  std::function<void(int stage, double energy)> progress;
};

/// One ω_smooth stage of the schedule.
struct ShapeFitStage {
  double smooth_weight = 0;
  int icp_iterations = 0;
  int solver_iterations = 0;
  double start_energy = 0;  ///< with the stage's ω and its first correspondences, before solving
  double end_energy = 0;    ///< after the last solve of the stage
};

struct ShapeFitResult {
  Vertices V;                   ///< the deformed template T_i, #V by 3, metres
  Eigen::MatrixXd translation;  ///< #V by 3, t_j (metres)
  Eigen::MatrixXd axis;         ///< #V by 3, r_j normalised to unit length
  Eigen::VectorXd angle;        ///< #V, α_j (radians)
  SolverStatus status = SolverStatus::kConverged;
  std::string stop_reason;  ///< which stop rule ended the schedule
  std::vector<ShapeFitStage> stages;
  int iterations = 0;         ///< solver iterations over all stages
  int icp_iterations = 0;     ///< ICP steps over all stages
  double initial_energy = 0;  ///< first stage, first correspondences, initial parameters
  double final_energy = 0;
  double final_smooth_weight = 0;  ///< ω_smooth of the last stage run
  double mean_distance = 0;        ///< mean template→scan nearest-vertex distance at the end, m
  double p95_distance = 0;         ///< its 95th percentile, m
  double seconds = 0;
  std::string summary() const;
};

/// The neighbourhoods D_j of E_shape's smoothness term as a symmetric CSR graph: the neighbours
/// of j are index[offset[j] .. offset[j+1]), each with weight 1 − ‖v_j − v_k‖²/d².
struct ShapeNeighbourhoods {
  std::vector<int> offset;  ///< #V + 1
  std::vector<int> index;
  std::vector<double> weight;
  double radius = 0;  ///< d, metres
};

/// D_j for every vertex: the vertices within `radius` of v_j (j excluded).
ShapeNeighbourhoods shape_neighbourhoods(const Vertices& V, double radius);

/// D_j with the local radius of ShapeFitOptions::local_neighbourhoods: k ∈ D_j iff
/// ‖v_j − v_k‖ < min(d_j, d_k), d_j = factor × mean length of the edges at v_j; weight
/// 1 − ‖v_j − v_k‖²/min(d_j, d_k)². `radius` is set to the global factor × mean edge length.
ShapeNeighbourhoods shape_neighbourhoods_local(const Vertices& V, const Faces& F, double factor);

/// The fixed correspondences of one ICP step: NN(v_j), its outer scan normal, and whether the
/// data and clothing terms of vertex j are used (the normal-compatibility test).
struct ShapeCorrespondences {
  Vertices target;           ///< #V by 3
  Normals normal;            ///< #V by 3
  std::vector<char> active;  ///< #V
};

/// Nearest scan vertices of the deformed vertices `deformed` (faces F give its normals).
ShapeCorrespondences shape_correspondences(const Vertices& deformed, const Faces& F,
                                           const ScanIndex& scan, double max_normal_angle);

struct ShapeWeights {
  double data = 1, clothing = 1, smooth = 5;
};

struct ShapeEnergy {
  double data = 0, clothing = 0, smooth = 0;  ///< weighted terms
  double total() const { return data + clothing + smooth; }
};

/// The initial parameters of paper §5.3: t = 0, r = (1,1,1)/√3, α = 0 (size 7 #V).
Eigen::VectorXd initial_shape_parameters(Eigen::Index num_vertices);

/// A_j v_j = v_j + R(r_j, α_j) t_j for every vertex.
Vertices deformed_vertices(const Vertices& V, const Eigen::VectorXd& x);

/// E_shape (paper eq. E_shape) for parameters x (layout of kShapeParamsPerVertex) and fixed
/// correspondences; the gradient (size of x) if `gradient` is not null. Where ‖r_j‖ < 1e-12 the
/// axis is taken as (1,1,1)/√3 with zero derivative (r/‖r‖ is singular at 0; the energy does
/// not depend on ‖r‖, so fit_shape renormalises r after every solve and never comes near it).
ShapeEnergy shape_energy(const Vertices& V, const ShapeNeighbourhoods& D,
                         const ShapeCorrespondences& c, const ShapeWeights& w,
                         const Eigen::VectorXd& x, Eigen::VectorXd* gradient = nullptr);

/// One ICP step's solve (fixed correspondences c): L-BFGS (the paper's quasi-Newton method) from
/// x (updated in place to the best point found) over all parameters, or with `rotations` false
/// over the translations alone (every angle α_j in x must then be 0, where A_j v_j = v_j + t_j;
/// the rotations stay). At most
/// `max_iterations`; a solve also ends when an iteration lowers E_shape by less than the
/// fraction `tolerance`. Returns the iterations run.
int minimise_shape_energy(const Vertices& V, const ShapeNeighbourhoods& D,
                          const ShapeCorrespondences& c, const ShapeWeights& w, Eigen::VectorXd& x,
                          bool rotations, int max_iterations, double tolerance);

/// Fits the posed template (V, F) to the scan: the full schedule of paper §5.3. InvalidInput for
/// an empty or non-finite template or invalid options.
ShapeFitResult fit_shape(const Vertices& posed_template, const Faces& F, const ScanIndex& scan,
                         const ShapeFitOptions& options = {});

}  // namespace bodyshape
