// Private: the one implementation of the local frame of paper §4.2 shared by the encoding
// (laplace_coordinates.cpp) and by E_human and its gradient (reconstruction.cpp), so that the
// coordinates a mesh is encoded with are exactly those the reconstruction reproduces.
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <vector>

#include "bodyshape/shape_space/laplace_coordinates.h"

namespace bodyshape::detail {

/// Below this many elements an OpenMP loop costs more than it saves (thread start-up, and the
/// machines are shared), so it runs serially.
inline constexpr Eigen::Index kParallelMin = 4000;

/// Twice-area face normal c_f = (p1 − p0) × (p2 − p0) of every face, into `cross` (#F by 3).
inline void face_crosses(const Vertices& V, const Faces& F, Vertices& cross) {
  cross.resize(F.rows(), 3);
#pragma omp parallel for schedule(static) if (F.rows() > detail::kParallelMin)
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    const Eigen::Vector3d p0 = V.row(F(f, 0)).transpose();
    const Eigen::Vector3d e1 = V.row(F(f, 1)).transpose() - p0;
    const Eigen::Vector3d e2 = V.row(F(f, 2)).transpose() - p0;
    cross.row(f) = e1.cross(e2).transpose();
  }
}

/// Unnormalised area-weighted vertex normal N_j = Σ_{f∋j} c_f.
inline Eigen::Vector3d area_normal(const LaplaceTopology& topo, const Vertices& cross,
                                   Eigen::Index j) {
  Eigen::Vector3d N = Eigen::Vector3d::Zero();
  const auto& fs = topo.face_start();
  const auto& fi = topo.face_index();
  for (int a = fs[j]; a < fs[j + 1]; ++a) N += cross.row(fi[a]).transpose();
  return N;
}

/// The frame at one vertex plus the intermediate quantities its derivative needs.
struct Frame {
  Eigen::Vector3d f1, f2, f3;
  Eigen::Vector3d e;    ///< v_k − v_j (first edge)
  double normal_norm;   ///< ‖N_j‖ (0: degenerate, frame is zero)
  double tangent_norm;  ///< ‖e − (e·n)n‖ (0: degenerate, f2 arbitrary, not differentiated)
};

/// Frame at vertex j (paper §4.2): f1 = N_j/‖N_j‖, f2 = normalised tangent projection of the
/// first edge, f3 = f1 × f2.
inline Frame vertex_frame(const Vertices& V, const LaplaceTopology& topo, const Vertices& cross,
                          Eigen::Index j) {
  Frame fr;
  const Eigen::Vector3d N = area_normal(topo, cross, j);
  fr.normal_norm = N.norm();
  fr.e = V.row(topo.first_neighbor()[j]).transpose() - V.row(j).transpose();
  if (!(fr.normal_norm > 0)) {  // all incident faces degenerate: no frame
    fr.f1 = fr.f2 = fr.f3 = Eigen::Vector3d::Zero();
    fr.tangent_norm = 0;
    return fr;
  }
  fr.f1 = N / fr.normal_norm;
  const Eigen::Vector3d t = fr.e - fr.e.dot(fr.f1) * fr.f1;
  fr.tangent_norm = t.norm();
  // A first edge parallel to the normal has no tangent direction; fall back to a deterministic
  // unit tangent (the least-aligned axis crossed with n). Measure-zero case, not differentiated.
  if (fr.tangent_norm > 1e-14 * fr.e.norm() && fr.tangent_norm > 0) {
    fr.f2 = t / fr.tangent_norm;
  } else {
    Eigen::Index axis;
    fr.f1.cwiseAbs().minCoeff(&axis);
    fr.f2 = fr.f1.cross(Eigen::Vector3d::Unit(axis)).normalized();
    fr.tangent_norm = 0;
  }
  fr.f3 = fr.f1.cross(fr.f2);
  return fr;
}

/// Laplace offset Δ_j = v_j − mean of the one-ring.
inline Eigen::Vector3d laplace_offset(const Vertices& V, const LaplaceTopology& topo,
                                      Eigen::Index j) {
  const auto& rs = topo.ring_start();
  const auto& ri = topo.ring_index();
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  for (int a = rs[j]; a < rs[j + 1]; ++a) sum += V.row(ri[a]).transpose();
  return V.row(j).transpose() - sum / static_cast<double>(rs[j + 1] - rs[j]);
}

}  // namespace bodyshape::detail
