// Loop subdivision (Loop 1987): each triangle split into four, new and old vertices placed by the
// Loop masks, so that repeated steps approach a smooth (C²-almost-everywhere) limit surface.
//
// Used to measure geodesic disk areas on a coarse template as a scanner would see the smooth
// body (landmark node potentials, paper §4.1): fast marching with linear interpolation
// underestimates the area of disks smaller than a few edge lengths, and a piecewise-flat coarse
// mesh has cone points that a fused scan does not (docs/RESULTS.md, "Design decisions", "Step 1").
// Written by hand: it is 60 lines on the project's plain arrays, while the one Debian library
// offering it (OpenMesh) would need a conversion to its half-edge mesh and back.
#pragma once

#include "bodyshape/mesh/mesh.h"

namespace bodyshape {

/// One Loop step. Vertices 0..#V−1 keep their indices (their positions move by the vertex
/// mask); one new vertex per edge follows, faces are 4·#F. Boundary edges and vertices use the
/// boundary (cubic B-spline) masks; edges shared by more than two faces and vertices on them are
/// treated as boundary (creases), so non-manifold input is accepted. InvalidInput for indices
/// out of range.
Mesh loop_subdivide(const Mesh& mesh);

/// Loop steps until the mean edge length is at most `max_edge` metres (at most `max_levels`
/// steps; none if already fine enough). `levels`, if given, receives the number of steps.
Mesh loop_subdivide_to(const Mesh& mesh, double max_edge, int max_levels = 4,
                       int* levels = nullptr);

}  // namespace bodyshape
