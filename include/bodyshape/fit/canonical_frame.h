// The frame a fit runs in (DESIGN §6, "Frame"). Steps 2–4 are not equivariant to a rigid motion
// of their input on their own: the root rotation is an axis-angle vector, so the solvers' steps
// (E_lnd, E_nn, the subject rig's posture fits) depend on where the body points; E_shape starts
// every vertex's axis at (1,1,1)/√3 in world axes. fit_scans therefore moves every scan and its
// landmarks by the rigid motion that takes the given landmarks onto the template's (least
// squares, rotation and translation, no scale), fits there, and moves the results back: moving
// the input moves that motion with it, so the fit sees the same data whatever the scan's
// orientation and place, and the results move with the input exactly.
#pragma once

#include <Eigen/Core>

#include "bodyshape/landmarks/landmarks.h"
#include "bodyshape/mesh/mesh.h"
#include "bodyshape/skeleton/rigged_template.h"

namespace bodyshape {

/// x ↦ R x + t with R a rotation.
struct RigidMotion {
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  Eigen::Vector3d t = Eigen::Vector3d::Zero();

  RigidMotion inverse() const;
  /// Every row of P moved (points; normals are rotated by `rotate`).
  Vertices apply(const Vertices& P) const;
  LandmarkPositions apply(const LandmarkPositions& P) const;
  Vertices rotate(const Normals& N) const;
  /// The mesh moved: vertices and, if it has them, normals.
  Mesh apply(const Mesh& m) const;
};

/// Coordinates rounded to the grid of kFrameGrid metres (exactly: the grid is a power of two).
/// The restriction's E_human is nearly discontinuous where a vertex normal is short (its local
/// frames flip, DESIGN §5), and amplifies rounding-level differences of its input to up to a
/// millimetre in the bodies and the girths. A scan moved by a motion and then by the motion to
/// the template's frame differs from the original moved there by rounding only; rounded to the
/// grid, both give the fit the same numbers bit for bit (except for a coordinate within rounding
/// of a grid boundary: about one in 10⁹ coordinates).
constexpr double kFrameGrid = 1.0 / (1 << 20);  // ≈ 0.95 µm, far below any scanner's noise
Vertices on_frame_grid(const Vertices& P);
LandmarkPositions on_frame_grid(const LandmarkPositions& P);
Mesh on_frame_grid(Mesh m);

/// The rigid motion taking the landmarks `given` onto the template's landmark vertices, best in
/// least squares (Kabsch–Umeyama without scale: the unit of the scan is not the frame's
/// business). InvalidInput for non-finite landmarks.
RigidMotion motion_to_template(const RiggedTemplate& t, const LandmarkPositions& given);

/// The posture that poses the template (skeleton `s`) as `p` does, followed by `m`: the root's
/// rotation and translation absorb the motion, the other bones' rotations are relative to their
/// parents and stay (skeleton.h).
Posture apply(const RigidMotion& m, const Skeleton& s, const Posture& p);

}  // namespace bodyshape
