// Synthetic shape families shared by the shape-space tests: deformed icospheres ("subjects" =
// three ellipsoid radii plus a bump) in "postures" (a smooth bend about a joint plus a rigid
// motion). Deterministic.
#pragma once

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

#include "bodyshape/mesh/mesh.h"
#include "bodyshape/mesh/primitives.h"
#include "bodyshape/mesh/topology.h"

namespace bodyshape::testing {

/// Per-vertex distances between A and B after the best rigid alignment of A onto B (Umeyama without
/// scale).
inline Eigen::VectorXd rigid_aligned_distances(const Vertices& A, const Vertices& B) {
  const Eigen::Matrix4d T = Eigen::umeyama(A.transpose(), B.transpose(), false);  // b ≈ R a + t
  return ((A * T.topLeftCorner<3, 3>().transpose()).rowwise() +
          T.topRightCorner<3, 1>().transpose() - B)
      .rowwise()
      .norm();
}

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

/// Template of a "limb" with near-isotropic triangles: the closed unit cylinder (radius 1) turned
/// to lie along z in [−0.5, 0.5] (a proper rotation, so faces stay outward), `segments` around
/// and `rings` along (isotropic when rings ≈ segments · length / (2π · radius) after shaping).
inline Mesh limb_template(int segments, int rings) {
  Mesh m = cylinder(1.0, 1.0, 1.0, segments, rings);
  Vertices V(m.V.rows(), 3);
  V.col(0) = m.V.col(0);
  V.col(1) = -m.V.col(2);
  V.col(2) = m.V.col(1).array() - 0.5;
  m.V = V;
  return m;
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

/// Stand-in for the scale s of paper §4.2 in these tests: √(surface area). Like the average
/// geodesic distance it is linear in the size and (nearly) unchanged by bending, and it needs no
/// geodesic module. The shape-space code takes s as an input either way.
inline double proxy_scale(const Vertices& V, const Faces& F) {
  return std::sqrt(face_areas(V, F).sum());
}

/// Random subject parameters of the limb family: semi-axes a, b (5–8, 4–7 cm), length c
/// (70–90 cm) and waist bump (−0.2..0.3).
struct LimbSubject {
  double a, b, c, bump;
};
inline LimbSubject random_subject(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> U(0, 1);
  LimbSubject s;
  s.a = 0.05 + 0.03 * U(rng);
  s.b = 0.04 + 0.03 * U(rng);
  s.c = 0.7 + 0.2 * U(rng);
  s.bump = -0.2 + 0.5 * U(rng);
  return s;
}

/// The posture p of `postures` (bend angle evenly in [−max_angle, max_angle] over a joint of
/// half-width `width` metres), followed by a random rigid motion.
inline Vertices posed_subject(const Vertices& unit, const LimbSubject& s, int p, int postures,
                              double max_angle, double width, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> U(0, 1);
  const double angle = postures > 1 ? max_angle * (2.0 * p / (postures - 1) - 1) : 0.0;
  const Vertices A = limb_shape(unit, s.a, s.b, s.c, s.bump);
  const Eigen::Vector3d axis(U(rng) + 0.1, U(rng), U(rng));
  const Eigen::Vector3d t(U(rng), U(rng), U(rng));
  return rigid_motion(bend(A, angle, width), axis, 3 * U(rng), t);
}

/// A database: `subjects` random subjects × `postures` postures, subject-major.
struct LimbDatabase {
  Mesh templ;
  std::vector<LimbSubject> subject;
  std::vector<Vertices> meshes;
  std::vector<double> scales;
  int postures = 0;
};
inline LimbDatabase limb_database(int subjects, int postures, double max_angle, double width,
                                  std::uint64_t seed, int segments = 24, int rings = 50) {
  LimbDatabase db;
  db.templ = limb_template(segments, rings);
  db.postures = postures;
  std::mt19937_64 rng(seed);
  for (int i = 0; i < subjects; ++i) {
    db.subject.push_back(random_subject(rng));
    for (int p = 0; p < postures; ++p) {
      db.meshes.push_back(
          posed_subject(db.templ.V, db.subject.back(), p, postures, max_angle, width, rng));
      db.scales.push_back(proxy_scale(db.meshes.back(), db.templ.F));
    }
  }
  return db;
}

}  // namespace bodyshape::testing
