// Linear blend skinning weights and the deformation they define.
#pragma once

#include <Eigen/Geometry>
#include <Eigen/SparseCore>
#include <vector>

#include "bodyshape/core/enum_names.h"
#include "bodyshape/mesh/mesh.h"

namespace bodyshape {

/// #V by #bones skinning weights, row-major so one row is one vertex's influences.
/// Rows sum to 1, entries are in [0,1].
using SkinWeights = Eigen::SparseMatrix<double, Eigen::RowMajor>;

/// Global bone transforms, one per bone (rest pose = identity for every bone).
using BoneTransforms = std::vector<Eigen::Affine3d, Eigen::aligned_allocator<Eigen::Affine3d>>;

/// Per vertex, the bone of its largest weight (the first on ties); −1 for a row without weights.
std::vector<int> dominant_bones(const SkinWeights& weights);

/// Linear blend skinning: v'_j = (Σ_k w_jk B_k) v_j (paper §5.2, the blend in E_lnd and E_nn).
Vertices skin_vertices(const Vertices& rest, const SkinWeights& weights,
                       const BoneTransforms& bones);

/// Dual quaternion skinning (Kavan et al. 2008): the bones' rigid motions blended as unit dual
/// quaternions, so that a blend of rotations stays a rotation (no loss of volume at a bent
/// joint, as linear blending has). A uniform scale common to a vertex's bones (the root's) is
/// blended linearly and applied first. The generator's second posing model: the fit's and
/// S-SCAPE's posture model is linear blend skinning, so test bodies posed by it favour the
/// models built on it (docs/EVAL.md). InvalidInput for mismatched sizes or a bone transform that is
/// not a rotation times a positive uniform scale.
Vertices dual_quaternion_skin_vertices(const Vertices& rest, const SkinWeights& weights,
                                       const BoneTransforms& bones);

/// How a body is posed from its bones: linear blend skinning (skin_vertices) or dual quaternion
/// skinning (dual_quaternion_skin_vertices).
enum class Skinning { kLinearBlend, kDualQuaternion };
inline constexpr EnumNames<Skinning, 2> kSkinningNames = {
    {{Skinning::kLinearBlend, "lbs"}, {Skinning::kDualQuaternion, "dqs"}}};

/// skin_vertices or dual_quaternion_skin_vertices.
Vertices skin_vertices(const Vertices& rest, const SkinWeights& weights,
                       const BoneTransforms& bones, Skinning skinning);

/// The inverse of skin_vertices for each vertex: v_j = (Σ_k w_jk B_k)⁻¹ v'_j — the rest
/// position that the same weights and bones take to `posed`. InvalidInput if a blended matrix
/// is singular (weights blending opposite rotations).
Vertices unskin_vertices(const Vertices& posed, const SkinWeights& weights,
                         const BoneTransforms& bones);

}  // namespace bodyshape
