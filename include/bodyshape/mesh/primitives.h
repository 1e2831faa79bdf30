// Analytic test shapes: meshes whose exact geometry is known (used by tests and benchmarks as
// oracles: distances on spheres, areas of planes, perimeters of cylinders).
#pragma once

#include "bodyshape/mesh/mesh.h"

namespace bodyshape {

/// Icosphere of the given radius centred at the origin: an icosahedron subdivided
/// `subdivisions` times, vertices projected to the sphere (10·4^s + 2 vertices). Outward faces.
Mesh icosphere(double radius, int subdivisions);

/// UV sphere with `rings` latitude bands and `segments` longitude segments (poles are single
/// vertices; the thin triangles near the poles are obtuse, a useful stress case).
Mesh uv_sphere(double radius, int rings, int segments);

/// Planar grid in the z = 0 plane over [0, size_x] × [0, size_y] with nx × ny cells, each split
/// into two triangles along alternating diagonals. Faces point +z.
Mesh grid(double size_x, double size_y, int nx, int ny);

/// Closed cylinder along +y from y = 0 to `height`, elliptic cross-section with semi-axes
/// `radius_x`, `radius_z`, `segments` around and `rings` along; capped with fans. Outward faces.
Mesh cylinder(double radius_x, double radius_z, double height, int segments, int rings);

/// Axis-aligned closed box [min, max], each face split into n × n quads (two triangles each).
Mesh box(const Eigen::Vector3d& min, const Eigen::Vector3d& max, int n = 1);

}  // namespace bodyshape
