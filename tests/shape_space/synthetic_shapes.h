// Synthetic shape families shared by the shape-space tests: deformed icospheres ("subjects" =
// three ellipsoid radii plus a bump) in "postures" (a smooth bend about a joint plus a rigid
// motion). Deterministic.
#pragma once

#include <Eigen/Geometry>
#include <cmath>

#include "bodyshape/mesh/mesh.h"
#include "bodyshape/mesh/primitives.h"

namespace bodyshape::testing {

/// A rigid motion: rotation about a unit axis by `angle`, then translation.
inline Vertices rigid_motion(const Vertices& V, const Eigen::Vector3d& axis, double angle,
                             const Eigen::Vector3d& t) {
  const Eigen::Matrix3d R = Eigen::AngleAxisd(angle, axis.normalized()).toRotationMatrix();
  Vertices W = V * R.transpose();
  W.rowwise() += t.transpose();
  return W;
}

/// Elongated "limb": unit icosphere scaled to semi-axes (a, b, c) along x, y, z (c is the long
/// axis), with a smooth waist bump of relative size `bump` (a second shape parameter that is not
/// a scaling).
inline Vertices limb_shape(const Vertices& unit, double a, double b, double c, double bump) {
  Vertices V(unit.rows(), 3);
  for (Eigen::Index i = 0; i < unit.rows(); ++i) {
    const double z = unit(i, 2);
    const double r = 1.0 + bump * std::exp(-z * z / 0.08);
    V.row(i) << a * r * unit(i, 0), b * r * unit(i, 1), c * z;
  }
  return V;
}

/// A smooth "joint" bend: every point is rotated about the x axis through the origin by
/// angle·s(z) with s a smoothstep from 0 (z ≤ −width) to 1 (z ≥ width): the upper part turns
/// rigidly by `angle`, the lower part stays, like a linear-blend-skinned knee.
inline Vertices bend(const Vertices& V, double angle, double width) {
  Vertices W(V.rows(), 3);
  for (Eigen::Index i = 0; i < V.rows(); ++i) {
    const double u = std::clamp((V(i, 2) + width) / (2 * width), 0.0, 1.0);
    const double s = u * u * (3 - 2 * u);
    const double th = angle * s;
    const double y = V(i, 1), z = V(i, 2);
    W.row(i) << V(i, 0), std::cos(th) * y - std::sin(th) * z, std::sin(th) * y + std::cos(th) * z;
  }
  return W;
}

}  // namespace bodyshape::testing
