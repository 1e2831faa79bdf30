// Fixtures shared by the fitting tests: the MakeHuman base body rigged with the collapsed
// 17-bone skeleton (DESIGN §3), built from the assets at run time.
#pragma once

#include "bodyshape/skeleton/rigged_template.h"

namespace bodyshape::testing {

/// The hm08 body (13380 vertices, body faces) with collapsed weights, the skeleton of the
/// base shape and the hm08 landmarks. Loaded once per test binary.
const RiggedTemplate& makehuman_base_template();

/// A moderate random posture (bone rotations up to `max_angle` radians per axis, root rotation,
/// scale and translation), seeded.
Posture random_test_posture(unsigned seed, double max_angle);

}  // namespace bodyshape::testing
