// Geodesic disk areas and the node-potential descriptor of the landmark Markov network
// (paper §4.1 "Node Potential", DESIGN §4): d(a) = area of the geodesic disk of radius a around
// a vertex / (π a²), at the 20 radii a_k = 1, 2, ..., 20 cm.
#pragma once

#include <Eigen/Core>
#include <span>

#include "bodyshape/geodesic/fast_marching.h"

namespace bodyshape {

/// The 20 radii of the paper's descriptor in metres: 0.01, 0.02, ..., 0.20 (paper §4.1).
Eigen::VectorXd descriptor_radii();

/// Areas (m², one per radius) of the sublevel sets {x : d(x) <= a} of the distance field of the
/// last march of `fm`, with d interpolated linearly inside each face and partial faces counted
/// exactly (each face is clipped by the level set, so the area is C¹ in a; DESIGN §4). Only the
/// faces around the reached vertices are visited. Radii in metres, each >= 0 and <= the last
/// march's truncation radius (InvalidInput otherwise: beyond it the field is incomplete).
Eigen::VectorXd geodesic_disk_areas(const FastMarching& fm,
                                    const Eigen::Ref<const Eigen::VectorXd>& radii);

/// The descriptor of `vertex`: marches from it truncated at max(radii) (this reuses and
/// overwrites the state of `fm`), then returns area(a) / (π a²) per radius (radii > 0, metres).
Eigen::VectorXd disk_area_descriptor(FastMarching& fm, int vertex,
                                     const Eigen::Ref<const Eigen::VectorXd>& radii);

/// Descriptors of many vertices (#vertices x #radii), computed in parallel with one copy of
/// `fm`'s buffers per thread (the precomputation is shared). Row i belongs to vertices[i].
Eigen::MatrixXd disk_area_descriptors(const FastMarching& fm, std::span<const int> vertices,
                                      const Eigen::Ref<const Eigen::VectorXd>& radii);

}  // namespace bodyshape
