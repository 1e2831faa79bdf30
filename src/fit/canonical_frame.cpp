#include "bodyshape/fit/canonical_frame.h"

#include <Eigen/Geometry>

#include "bodyshape/core/error.h"

namespace bodyshape {

RigidMotion RigidMotion::inverse() const {
  RigidMotion m;
  m.R = R.transpose();
  m.t = -(m.R * t);
  return m;
}

Vertices RigidMotion::apply(const Vertices& P) const {
  return (P * R.transpose()).rowwise() + t.transpose();
}

LandmarkPositions RigidMotion::apply(const LandmarkPositions& P) const {
  return (P * R.transpose()).rowwise() + t.transpose();
}

Vertices RigidMotion::rotate(const Normals& N) const {
  return N * R.transpose();
}

Mesh RigidMotion::apply(const Mesh& m) const {
  Mesh out = m;
  out.V = apply(m.V);
  if (m.has_normals()) out.N = rotate(m.N);
  return out;
}

Vertices on_frame_grid(const Vertices& P) {
  return (P / kFrameGrid).array().round().matrix() * kFrameGrid;
}

LandmarkPositions on_frame_grid(const LandmarkPositions& P) {
  return (P / kFrameGrid).array().round().matrix() * kFrameGrid;
}

Mesh on_frame_grid(Mesh m) {
  m.V = on_frame_grid(m.V);
  if (m.has_normals()) m.N = on_frame_grid(m.N);
  return m;
}

RigidMotion motion_to_template(const RiggedTemplate& t, const LandmarkPositions& given) {
  if (!given.allFinite()) throw InvalidInput("landmarks: non-finite positions");
  // R, t minimising Σ‖R b_k + t − a_k‖², a the template's landmarks, b the given (Umeyama).
  Eigen::Matrix<double, 3, kNumLandmarks> A, B;
  for (int k = 0; k < kNumLandmarks; ++k) {
    A.col(k) = t.V.row(t.landmark_vertex[static_cast<size_t>(k)]).transpose();
    B.col(k) = given.row(k).transpose();
  }
  const Eigen::Matrix4d T = Eigen::umeyama(B, A, false);
  RigidMotion m;
  m.R = T.topLeftCorner<3, 3>();
  m.t = T.topRightCorner<3, 1>();
  return m;
}

Posture apply(const RigidMotion& m, const Skeleton& s, const Posture& p) {
  // B_root = T(hips + τ) s R₀ T(−hips) (skeleton.h); M ∘ B_root has rotation R_M R₀ and
  // τ' = R_M (hips + τ) + t_M − hips. Every other bone composes onto its parent's transform.
  const Eigen::Vector3d hips = s.joints.row(joint::kHips).transpose();
  Posture out = p;
  out.root_rotation = matrix_to_axis_angle(m.R * axis_angle_to_matrix(p.root_rotation));
  out.translation = m.R * (hips + p.translation) + m.t - hips;
  return out;
}

}  // namespace bodyshape
