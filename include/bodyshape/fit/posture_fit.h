// Posture fitting (paper §5.2): the 17-bone parameters b_k of the rigged template T are fitted
// to a frame F_i, first to the landmarks (E_lnd, eq. 1), then to all scan vertices by nearest
// neighbours (E_nn, eq. 2), each time starting from the previous frame's parameters.
#pragma once

#include <vector>

#include "bodyshape/core/status.h"
#include "bodyshape/fit/scan_index.h"
#include "bodyshape/landmarks/landmarks.h"
#include "bodyshape/skeleton/posture_sampling.h"
#include "bodyshape/skeleton/rigged_template.h"

namespace bodyshape {

/// Degrees by which the joint-limit term (PostureFitOptions::joint_limit_prior) widens every
/// range of default_joint_limits: those are the generator's sampling ranges, narrower than what
/// people reach (a forearm turns by about ±80°, not ±45°), and the term must not pull a real
/// posture off its scan.
inline constexpr double kJointLimitMarginDeg = 30;

/// default_joint_limits() with every range widened by kJointLimitMarginDeg: the limits of the
/// joint-limit term and of the `posture_beyond_limits` quality flag.
const std::array<JointLimit, kNumBones>& fit_joint_limits();

struct PostureFitOptions {
  /// E_nn's default: LM on the accumulated normal equations (bench/posture_fit_bench.cpp);
  /// kLbfgs, the paper's quasi-Newton method, minimises the same energy.
  SolverKind solver = SolverKind::kNormalEquationsLm;
  int max_iterations = 100;          ///< per least-squares solve
  double function_tolerance = 1e-9;  ///< relative decrease of the energy that counts as converged
  /// E_nn: nearest neighbours are re-found this many times at most (ICP outer iterations).
  /// The paper leaves the stopping rule open. On posed scans the mean distance keeps falling
  /// slowly long after it changes by less than 0.1 % per step (the template rotates a limb into
  /// place over many steps), hence the tight rule (docs/RESULTS.md, "Design decisions").
  int icp_iterations = 60;
  /// E_nn: stop when the mean template-to-scan distance changes by less than this fraction.
  double icp_tolerance = 1e-5;
  /// E_nn: ... or by less than this many metres (an exact fit drives the mean to 0, where a
  /// relative test never triggers).
  double icp_absolute_tolerance = 1e-6;
  /// E_nn: pairs whose normals differ by more than this angle (radians) are dropped (DESIGN §6:
  /// 90°).
  double max_normal_angle = 1.5707963267948966;
  /// E_nn: Gauss–Newton/LM iterations per ICP step (the correspondences change anyway).
  int inner_iterations = 5;
  /// E_nn: a pair whose template vertex lies a distance d inside the scan (behind its scan
  /// vertex along the scan normal) weighs 1/(1 + (d/clothing_distance)²). Clothes only ever lie
  /// outside the body, so a template vertex far inside a loose garment says little about the
  /// posture, and its full pull inflates the root scale (DESIGN §6). Metres, in [0, 1];
  /// 0 = every pair weighs 1 (paper eq. 2).
  double clothing_distance = 0;
  /// E_nn: the 14 landmark vertices are also pulled to the frame's landmarks, together
  /// weighing this fraction of the nearest-neighbour pairs' total weight.
  /// E_nn's pairs fix a limb only across the surface; the landmarks also fix it along it, where
  /// the template's proportions differ from the person's (DESIGN §6). In [0, 10]; 0 = paper
  /// eq. 2. Used only when fit_posture_to_scan is given the landmarks; the Fitter gives it the
  /// given ones only: a predicted set is centred on the previous frames' fit, and pulling the
  /// fit to it feeds its error back (the squat's fitted landmarks drifted from 7 to 23 mm).
  double landmark_weight = 0;
  /// E_lnd: + μ Σ_b ‖r_b − r_b^(init)‖² over the 16 bone rotations (not the root), with μ this
  /// (m² per rad²). 14 landmarks leave bones' twists, and the feet, whose one landmark (the
  /// lateral malleolus) sits 4 cm from the ankle joint, nearly free: without the prior E_lnd spun
  /// them by radians to absorb the other landmarks' misfit, a start E_nn did not recover from
  /// (DESIGN §6). In [0, 1]; 0 = paper eq. 1.
  double rotation_prior = 1e-3;
  /// E_lnd and E_nn: + σ² W Σ_b ‖r_b‖² over the two hip bones (hips joint to thigh joint, inside
  /// the pelvis, which is rigid in a person), with σ this and W the total weight of the pairs
  /// (E_lnd: the 14 landmarks): a radian of a hip bone costs as much as every pair moved by σ.
  /// Left free, the hip bones move the thigh joints to stand in for the template's proportions
  /// (opposing hip and thigh rotations of a radian on a person standing in the standard
  /// posture), which skinning turns into a twisted pelvis and the standard-posture body into a
  /// distorted, most often taller one (DESIGN §6). Metres, in [0, 1]; 0 = paper eqs. 1–2.
  double hip_bone_prior = 0.03;
  /// E_lnd and E_nn: + σ² W Σ_b ‖e_b‖² over the 16 bones, e_b the radians by which bone b's
  /// flexion, twist and abduction lie outside its anatomical limits (default_joint_limits,
  /// skeleton/posture_sampling.h, widened by kJointLimitMarginDeg; 0 inside them), σ this and W
  /// as for hip_bone_prior. Free, E_nn ended in twisted postures (shins twisted by 160° under
  /// feet twisted back, forearms bent backwards under upper arms turned round) that fit the
  /// surface about as well (DESIGN §6). Metres, in [0, 1]; 0 = paper eqs. 1–2.
  double joint_limit_prior = 0.03;
};

struct PostureFitResult {
  Posture posture;
  SolverStatus status = SolverStatus::kConverged;
  int iterations = 0;         ///< solver iterations (summed over ICP steps)
  int icp_iterations = 0;     ///< E_nn only
  double initial_energy = 0;  ///< m²
  double final_energy = 0;    ///< m²
  double mean_distance = 0;   ///< E_nn: mean distance of the kept pairs at the end, metres
  int pairs = 0;              ///< E_nn: pairs kept by the normal test at the end
  double seconds = 0;
  /// E_nn: of `seconds`, the time spent finding correspondences (posing the template, its
  /// normals, nearest-neighbour queries, the normal test); the rest is the solver.
  double correspondence_seconds = 0;
  std::string summary() const;
};

/// Closed-form initialisation of frame 1 (DESIGN §6): the similarity (rotation, uniform scale,
/// translation; Umeyama 1991) taking the template's landmarks to the given ones, as a root
/// transform with every bone rotation zero.
Posture initial_posture_from_landmarks(const RiggedTemplate& t, const LandmarkPositions& target);

/// E_lnd (paper eq. 1): Σ_j ‖Σ_k w_jk B_k l_j^(T) − l_j^(F)‖² over the 14 landmarks, plus
/// options.rotation_prior's pull of the bone rotations to those of `init`.
PostureFitResult fit_posture_to_landmarks(const RiggedTemplate& t, const LandmarkPositions& target,
                                          const Posture& init,
                                          const PostureFitOptions& options = {});

/// Σ_j c_j ‖Σ_k w_jk B_k v_j − u_j‖² for given template vertices j, targets u_j and weights c_j
/// (all 1 when `weights` is empty). E_lnd and each ICP step of E_nn are this problem; it also
/// un-poses a body of known correspondence (measurements).
PostureFitResult fit_posture_to_points(const RiggedTemplate& t, const std::vector<int>& vertices,
                                       const Vertices& targets, const Posture& init,
                                       const PostureFitOptions& options = {},
                                       const std::vector<double>& weights = {});

/// The normal equations of fit_posture_to_points' energy E = Σ_j c_j ‖Σ_k w_jk B_k v_j − u_j‖²
/// at `posture`, accumulated vertex by vertex without forming the 3n × 55 Jacobian J of the
/// residuals r (SolverKind::kNormalEquationsLm solves these; exposed for checks and diagnostics).
struct PostureNormalEquations {
  double energy = 0;  ///< E = ‖r‖², m²
  PostureVector jtr;  ///< Jᵀr (the gradient of E is 2 Jᵀr)
  Eigen::Matrix<double, kNumPostureParams, kNumPostureParams> jtj;  ///< JᵀJ (Gauss–Newton)
};
PostureNormalEquations posture_normal_equations(const RiggedTemplate& t,
                                                const std::vector<int>& vertices,
                                                const Vertices& targets, const Posture& posture,
                                                const std::vector<double>& weights = {});

/// E_nn (paper eq. 2), ICP style: every template vertex to its nearest scan vertex, pairs with
/// incompatible normals dropped, nearest neighbours re-found each outer iteration; with
/// `landmarks` and options.landmark_weight > 0, plus the landmark pairs of E_lnd.
PostureFitResult fit_posture_to_scan(const RiggedTemplate& t, const ScanIndex& scan,
                                     const Posture& init, const PostureFitOptions& options = {},
                                     const LandmarkPositions* landmarks = nullptr);

}  // namespace bodyshape
