// Un-posing with the template's own 17-bone skinning (DESIGN §10): a body in the template
// topology in any posture brought to the standard posture for measuring.
#pragma once

#include "bodyshape/measure/measurements.h"
#include "bodyshape/mesh/mesh.h"

namespace bodyshape {

struct RiggedTemplate;

/// The template's 17-bone posture is fitted to the body with the known vertex correspondence
/// (least squares over all vertices, fit/posture_fit.h), then every vertex is un-posed by
/// inverting its blended skinning matrix, v = (Σ_k w_k B_k)⁻¹ v'. InvalidInput for a vertex count
/// other than the template's or non-finite positions.
UnposeResult unpose(const Vertices& posed, const RiggedTemplate& t);

}  // namespace bodyshape
