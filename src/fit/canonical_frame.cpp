#include "bodyshape/fit/canonical_frame.h"

#include <Eigen/SVD>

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
  // Kabsch: R minimising Σ‖R (b_k − b̄) − (a_k − ā)‖², a the template's landmarks, b the given.
  Eigen::Matrix<double, 3, kNumLandmarks> A, B;
  for (int k = 0; k < kNumLandmarks; ++k) {
    A.col(k) = t.V.row(t.landmark_vertex[static_cast<size_t>(k)]).transpose();
    B.col(k) = given.row(k).transpose();
  }
  const Eigen::Vector3d ma = A.rowwise().mean(), mb = B.rowwise().mean();
  const Eigen::Matrix3d S = (A.colwise() - ma) * (B.colwise() - mb).transpose();
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(S, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d D = Eigen::Matrix3d::Identity();
  if ((svd.matrixU() * svd.matrixV().transpose()).determinant() < 0) D(2, 2) = -1;
  RigidMotion m;
  m.R = svd.matrixU() * D * svd.matrixV().transpose();
  m.t = ma - m.R * mb;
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
