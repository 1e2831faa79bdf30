// Un-posing with the template's 17-bone skinning: a body in the template topology in any
// posture brought to the standard posture for measuring (DESIGN §10), and the subject's own rig
// that step 4 un-skins the fitted frames with (DESIGN §5).
#pragma once

#include <vector>

#include "bodyshape/measure/measurements.h"
#include "bodyshape/mesh/mesh.h"
#include "bodyshape/skeleton/rigged_template.h"

namespace bodyshape {

/// The template's 17-bone posture is fitted to the body with the known vertex correspondence
/// (least squares over all vertices, fit/posture_fit.h), then every vertex is un-posed by
/// inverting its blended skinning matrix, v = (Σ_k w_k B_k)⁻¹ v'. InvalidInput for a vertex count
/// other than the template's or non-finite positions.
UnposeResult unpose(const Vertices& posed, const RiggedTemplate& t);

struct JointRegressor;

/// The template's skinning on one subject's own skeleton (DESIGN §5).
struct SubjectRig {
  /// The template's weights; the subject's rest skeleton; `V` the bodies un-skinned on it and
  /// averaged (the standard-posture body at the subject's size).
  RiggedTemplate rig;
  std::vector<Posture> postures;  ///< one per body, on `rig.skeleton` (scale ≈ 1)
};

/// `posed` (template topology) un-skinned to the standard posture on `rig` by `posture`, the
/// posture's scale put back about the rest hips: the root's rotation and translation are
/// removed, the body keeps its size (DESIGN §5, "Un-skinning on the subject's skeleton").
Vertices unskin_at_size(const RiggedTemplate& rig, const Posture& posture, const Vertices& posed);

/// Postures fitted on the template's proportions bend the joints to make up for them (a tall
/// subject's hips, knees and feet); un-skinning by them stretches or shortens the body by
/// centimetres, in the standard posture too. Here the joints of every posed body (template
/// topology) are regressed, each bone's length is the median over the bodies, and the rest
/// skeleton is built from the template's bone directions (the standard posture) and those
/// lengths. Each body's posture is fitted to its own joints on that skeleton, from `postures`
/// (the template fits, whose twists about the bones the joints do not see), and the rest body is
/// the bodies un-skinned by them, averaged with `weights` (empty: equal). A body whose fitted
/// bones turn more than 1 rad from the template fit's (the regressor, trained on standard-posture
/// bodies, misplaced its joints: a strongly bent body) is left out of the rest body and its
/// posture fitted to its vertices on the rig of the others. No body trusted: the template and
/// `postures` as given. InvalidInput for mismatched counts or bodies.
SubjectRig fit_subject_rig(const RiggedTemplate& t, const JointRegressor& regressor,
                           const std::vector<Vertices>& posed, const std::vector<Posture>& postures,
                           const std::vector<double>& weights);

}  // namespace bodyshape
