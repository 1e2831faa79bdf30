// The joint regressor (DESIGN §3): every joint of the 17-bone skeleton as a fixed affine
// combination of template vertices, learned by least squares on a database where the joints
// are known, so the joints of any body in the template topology follow its shape (needed by
// S-SCAPE, the restriction step and un-posing for measurements).
#pragma once

#include <Eigen/SparseCore>
#include <vector>

#include "bodyshape/skeleton/skeleton.h"

namespace bodyshape {

struct JointRegressorOptions {
  /// Each joint is regressed from the `support` template vertices nearest to it (in the
  /// template's rest pose): joints are local, and a small support keeps the problem well posed.
  int support = 48;
  /// Tikhonov regularisation of the weights, relative to the mean diagonal of AᵀA.
  double ridge = 1e-4;
};

struct JointRegressor {
  /// 18 × #V sparse weights; each row sums to 1 (translation-equivariant: moving the body moves
  /// the joints with it).
  Eigen::SparseMatrix<double, Eigen::RowMajor> weights;
  Skeleton apply(const Vertices& V) const;
};

/// Learns the regressor from meshes (all in one topology) with their 18 joints; the support of
/// each joint is chosen on `template_V` around `template_joints`.
JointRegressor train_joint_regressor(const std::vector<Vertices>& meshes,
                                     const std::vector<Skeleton>& joints,
                                     const Vertices& template_V, const Skeleton& template_joints,
                                     const JointRegressorOptions& options = {});

}  // namespace bodyshape
