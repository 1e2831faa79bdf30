#include "bodyshape/skeleton/skinning.h"

#include <cmath>
#include <string>

#include "bodyshape/core/error.h"

namespace bodyshape {

std::vector<int> dominant_bones(const SkinWeights& weights) {
  std::vector<int> dominant(static_cast<size_t>(weights.rows()), -1);
  for (Eigen::Index v = 0; v < weights.rows(); ++v) {
    double best = -1;
    for (SkinWeights::InnerIterator it(weights, v); it; ++it) {
      if (it.value() > best) {
        best = it.value();
        dominant[static_cast<size_t>(v)] = static_cast<int>(it.col());
      }
    }
  }
  return dominant;
}

Vertices skin_vertices(const Vertices& rest, const SkinWeights& weights,
                       const BoneTransforms& bones) {
  if (weights.rows() != rest.rows()) {
    throw InvalidInput("skin_vertices: " + std::to_string(weights.rows()) + " weight rows for " +
                       std::to_string(rest.rows()) + " vertices");
  }
  if (weights.cols() != static_cast<Eigen::Index>(bones.size())) {
    throw InvalidInput("skin_vertices: " + std::to_string(weights.cols()) + " weight columns for " +
                       std::to_string(bones.size()) + " bones");
  }
  Vertices out(rest.rows(), 3);
  // Parallel only for large meshes: one MakeHuman body (19158 vertices) skins in ~0.4 ms on one
  // core, less than an OpenMP fork/join costs on a loaded 2-core machine (benchmark:
  // bench/skeleton_bench.cpp); callers such as the database generator parallelise over bodies
  // instead.
#pragma omp parallel for schedule(static) if (rest.rows() > 200000)
  for (Eigen::Index j = 0; j < rest.rows(); ++j) {
    // Blend the matrices, then apply once: v' = (Σ_k w_jk B_k) v (paper §5.2).
    Eigen::Matrix<double, 3, 4> blend = Eigen::Matrix<double, 3, 4>::Zero();
    for (SkinWeights::InnerIterator it(weights, j); it; ++it) {
      blend += it.value() * bones[static_cast<size_t>(it.col())].matrix().topRows<3>();
    }
    const Eigen::Vector3d v = rest.row(j).transpose();
    out.row(j) = (blend.leftCols<3>() * v + blend.col(3)).transpose();
  }
  return out;
}

Vertices dual_quaternion_skin_vertices(const Vertices& rest, const SkinWeights& weights,
                                       const BoneTransforms& bones) {
  if (weights.rows() != rest.rows() || weights.cols() != static_cast<Eigen::Index>(bones.size()))
    throw InvalidInput("dual_quaternion_skin_vertices: weights are " +
                       std::to_string(weights.rows()) + " x " + std::to_string(weights.cols()) +
                       " for " + std::to_string(rest.rows()) + " vertices and " +
                       std::to_string(bones.size()) + " bones");
  // Each bone as scale s_k, real part q_k (its rotation) and dual part ½ (0, t_k) q_k.
  struct Dual {
    Eigen::Quaterniond real, dual;
    double scale;
  };
  std::vector<Dual> dq(bones.size());
  for (size_t k = 0; k < bones.size(); ++k) {
    const Eigen::Matrix3d L = bones[k].linear();
    const double det = L.determinant();
    const double s = det > 0 ? std::cbrt(det) : 0;
    if (!(s > 0) || !((L / s).transpose() * (L / s)).isApprox(Eigen::Matrix3d::Identity(), 1e-6))
      throw InvalidInput("dual_quaternion_skin_vertices: bone " + std::to_string(k) +
                         " is not a rotation times a positive uniform scale");
    const Eigen::Quaterniond q(L / s);
    const Eigen::Vector3d t = bones[k].translation();
    const Eigen::Quaterniond tq(0, t.x(), t.y(), t.z());
    Eigen::Quaterniond d = tq * q;
    d.coeffs() *= 0.5;
    dq[k] = {q, d, s};
  }
  Vertices out(rest.rows(), 3);
  for (Eigen::Index j = 0; j < rest.rows(); ++j) {
    // Blend in the hemisphere of the vertex's first bone (q and −q are the same rotation).
    Eigen::Vector4d b0 = Eigen::Vector4d::Zero(), be = Eigen::Vector4d::Zero();
    double scale = 0;
    const Eigen::Quaterniond* pivot = nullptr;
    for (SkinWeights::InnerIterator it(weights, j); it; ++it) {
      const Dual& d = dq[static_cast<size_t>(it.col())];
      if (!pivot) pivot = &d.real;
      const double w = it.value() * (pivot->coeffs().dot(d.real.coeffs()) < 0 ? -1 : 1);
      b0 += w * d.real.coeffs();
      be += w * d.dual.coeffs();
      scale += it.value() * d.scale;
    }
    const double n = b0.norm();
    if (!(n > 0))
      throw InvalidInput("dual_quaternion_skin_vertices: vertex " + std::to_string(j) +
                         " has no weight or blends opposite rotations");
    const Eigen::Quaterniond c0(Eigen::Vector4d(b0 / n)), ce(Eigen::Vector4d(be / n));
    // t = 2 ce c0*, the translation of the blended rigid motion.
    const Eigen::Vector3d t = 2 * (ce * c0.conjugate()).vec();
    out.row(j) = (c0 * (scale * rest.row(j).transpose()) + t).transpose();
  }
  return out;
}

Vertices skin_vertices(const Vertices& rest, const SkinWeights& weights,
                       const BoneTransforms& bones, Skinning skinning) {
  return skinning == Skinning::kDualQuaternion ? dual_quaternion_skin_vertices(rest, weights, bones)
                                               : skin_vertices(rest, weights, bones);
}

Vertices unskin_vertices(const Vertices& posed, const SkinWeights& weights,
                         const BoneTransforms& bones) {
  if (weights.rows() != posed.rows() || weights.cols() != static_cast<Eigen::Index>(bones.size()))
    throw InvalidInput("unskin_vertices: weights are " + std::to_string(weights.rows()) + " x " +
                       std::to_string(weights.cols()) + " for " + std::to_string(posed.rows()) +
                       " vertices and " + std::to_string(bones.size()) + " bones");
  Vertices out(posed.rows(), 3);
  for (Eigen::Index j = 0; j < posed.rows(); ++j) {
    Eigen::Matrix<double, 3, 4> blend = Eigen::Matrix<double, 3, 4>::Zero();
    for (SkinWeights::InnerIterator it(weights, j); it; ++it)
      blend += it.value() * bones[static_cast<size_t>(it.col())].matrix().topRows<3>();
    const Eigen::Matrix3d A = blend.leftCols<3>();
    if (std::abs(A.determinant()) < 1e-9)
      throw InvalidInput("unskin_vertices: the blended transform of vertex " + std::to_string(j) +
                         " is singular");
    out.row(j) = (A.inverse() * (posed.row(j).transpose() - blend.col(3))).transpose();
  }
  return out;
}

}  // namespace bodyshape
