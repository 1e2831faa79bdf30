// Un-posing with the MakeHuman rig (hm08 body topology, DESIGN §10): bodies posed the way all
// synthetic data is posed are brought to the standard posture for measuring
// (`bodyshape measure --unpose`).
//
// Why not the 17-bone skinning for MakeHuman-posed bodies: the synthetic bodies are posed with
// the full 163-bone MakeHuman skeleton (spine05…spine01 bend smoothly, clavicle, breast, pelvis
// and upperleg bones deform the torso), which the collapsed 17-bone skinning cannot represent;
// un-posing through it leaves the chest girth up to 65 mm off over 5 CC0 poses. With the rig's own
// weights the skinning is exactly the generator's, so un-posing is exact once the 163 bone
// transforms are known. They are not determined by the posed body alone: for every choice of
// bone transforms, inverting the skinning gives *some* rest body (which is why re-rigging and
// repeating has its first estimate as fixed point). What removes the ambiguity is a prior on the
// rest shape: the rest body must be a body in the standard posture. So the bone transforms and
// the rest shape are fitted together: the rest shape in a PCA space of generated standard-
// posture bodies, the transforms free rigid motions per bone (the generator's chained
// transforms are a special case), minimising the skinning residual over all vertices with known
// correspondence (Gauss-Newton / Levenberg-Marquardt). The body's own rest geometry (including
// what the shape space cannot represent) is then the inverse of the blended skinning matrices of
// the fitted transforms, v = (Σ_k w_k B_k)⁻¹ v'. Joint positions are never needed: with free
// per-bone rigid motions, the joints only parametrise B_k.
//
// Rejected alternative: the posture from joints regressed on the posed body gives each bone's
// swing but not its twist, and regressed joints are ~5 mm off (joint regressor held-out error),
// which moves whole body parts in the un-posed body.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "bodyshape/measure/measurements.h"
#include "bodyshape/mesh/mesh.h"
#include "bodyshape/skeleton/skinning.h"

namespace bodyshape {

class BodyFactory;

struct MakeHumanUnposeOptions {
  /// Generated standard-posture bodies (sample_population with `seed`) spanning the shape space.
  int training_subjects = 80;
  std::uint64_t seed = 0x5eed'3a5e;
  /// Principal components kept (at most training_subjects − 1).
  int components = 60;
  /// Expected size of the skinning residual, metres: weighs the shape prior (Mahalanobis
  /// distance of the PCA coefficients) against the residual, E = Σ‖r‖² + noise² Σ (c_j/σ_j)².
  double noise = 0.002;
  /// Weight of the joint constraint B_k h_k = B_parent h_k (bones stay connected at their rest
  /// joints h_k, which follow the rest shape), in vertices: each joint counts like this many
  /// vertices of the skinning residual.
  double joint_weight = 1000;
  /// The skinning residual is fitted on every `stride`-th vertex (the un-posing itself uses all).
  int stride = 3;
  /// Move every bone below wrist, foot and head with that bone (fewer unknowns, less accurate;
  /// see unpose_makehuman.cpp).
  bool merge_extremities = false;
  int max_iterations = 40;
  /// Stop when an iteration lowers the energy by less than this fraction.
  double tolerance = 1e-6;
};

/// What un-posing with the MakeHuman rig needs, precomputed once: the rig's weights on the body
/// vertices (bones without weight on the body dropped), and the shape space.
struct MakeHumanUnposeModel {
  SkinWeights weights;      ///< 13380 × #bones used (rows sum to 1)
  std::vector<int> bones;   ///< per column, the MakeHuman bone index
  std::vector<int> parent;  ///< per column, the column of its nearest used ancestor or −1
  /// per column, the column of its rig parent if that is used (the joint constraint), else −1
  std::vector<int> joint_parent;
  /// per vertex, whether the fit uses it (not moved by a bone merged into wrist, foot or head)
  std::vector<char> fitted;
  Eigen::MatrixXd head_mean;   ///< #bones × 3 rest head (joint) positions of the mean body
  Eigen::MatrixXd head_basis;  ///< 3·#bones × K: heads of the components (same combination)
  Vertices mean;               ///< 13380 × 3 mean standard-posture body
  Eigen::MatrixXd basis;  ///< 3·13380 × K orthonormal components (row 3i + d = vertex i, axis d)
  Eigen::VectorXd sd;     ///< K standard deviations of the coefficients, metres
  MakeHumanUnposeOptions options;
};

MakeHumanUnposeModel make_makehuman_unpose_model(const BodyFactory& factory,
                                                 const MakeHumanUnposeOptions& options = {});

/// Un-poses a body in the hm08 body topology (13380 vertices) posed with the MakeHuman rig (or
/// anything close to it). InvalidInput for a wrong vertex count or non-finite positions.
UnposeResult unpose(const Vertices& posed, const MakeHumanUnposeModel& model);

}  // namespace bodyshape
