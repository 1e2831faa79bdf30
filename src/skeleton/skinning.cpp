#include "bodyshape/skeleton/skinning.h"

#include "bodyshape/core/error.h"

namespace bodyshape {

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
