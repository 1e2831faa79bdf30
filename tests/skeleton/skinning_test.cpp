#include "bodyshape/skeleton/skinning.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "bodyshape/core/error.h"

namespace bodyshape {
namespace {

Eigen::Affine3d rigid(const Eigen::Vector3d& axis, double angle, const Eigen::Vector3d& t,
                      double scale = 1) {
  Eigen::Affine3d a = Eigen::Affine3d::Identity();
  a.linear() = scale * Eigen::AngleAxisd(angle, axis.normalized()).toRotationMatrix();
  a.translation() = t;
  return a;
}

SkinWeights two_bone_weights(const std::vector<double>& w0) {
  SkinWeights W(static_cast<Eigen::Index>(w0.size()), 2);
  for (size_t j = 0; j < w0.size(); ++j) {
    if (w0[j] > 0) W.insert(Eigen::Index(j), 0) = w0[j];
    if (w0[j] < 1) W.insert(Eigen::Index(j), 1) = 1 - w0[j];
  }
  W.makeCompressed();
  return W;
}

// One rigid motion (with a uniform scale) for every bone: both skinnings are that motion.
TEST(DualQuaternionSkinning, EqualBonesGiveTheirCommonMotion) {
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-1, 1);
  Vertices V(20, 3);
  std::vector<double> w0(20);
  for (Eigen::Index j = 0; j < V.rows(); ++j) {
    V.row(j) << u(rng), u(rng), u(rng);
    w0[size_t(j)] = 0.5 * (u(rng) + 1);
  }
  const Eigen::Affine3d A = rigid({1, 2, 3}, 2.5, {0.3, -0.1, 0.7}, 1.2);
  const BoneTransforms bones = {A, A};
  const SkinWeights W = two_bone_weights(w0);
  const Vertices want = (V * A.linear().transpose()).rowwise() + A.translation().transpose();
  EXPECT_LT((dual_quaternion_skin_vertices(V, W, bones) - want).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_LT((skin_vertices(V, W, bones, Skinning::kDualQuaternion) - want).cwiseAbs().maxCoeff(),
            1e-12);
  EXPECT_LT((skin_vertices(V, W, bones, Skinning::kLinearBlend) - want).cwiseAbs().maxCoeff(),
            1e-12);
}

// A half-and-half blend of rotations by ±θ about one axis through the origin: dual quaternion
// skinning rotates the point by 0 (the mean rotation) and keeps its distance from the axis;
// linear blending shrinks it by cos θ (the "candy wrapper").
TEST(DualQuaternionSkinning, HalfwayBlendKeepsTheDistanceFromTheAxis) {
  const double theta = 1.2;
  Vertices V(1, 3);
  V << 0.4, 0, 1.0;  // 0.4 from the z axis
  const BoneTransforms bones = {rigid({0, 0, 1}, theta, Eigen::Vector3d::Zero()),
                                rigid({0, 0, 1}, -theta, Eigen::Vector3d::Zero())};
  const SkinWeights W = two_bone_weights({0.5});
  const Vertices dqs = dual_quaternion_skin_vertices(V, W, bones);
  const Vertices lbs = skin_vertices(V, W, bones);
  EXPECT_LT((dqs - V).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_NEAR(lbs(0, 0), 0.4 * std::cos(theta), 1e-12);
  EXPECT_NEAR(lbs(0, 2), 1.0, 1e-12);
  // q and −q are the same rotation: a bone given by its negated quaternion blends the same.
  const BoneTransforms far = {rigid({0, 0, 1}, theta, Eigen::Vector3d::Zero()),
                              rigid({0, 0, 1}, 2 * M_PI - theta, Eigen::Vector3d::Zero())};
  EXPECT_LT((dual_quaternion_skin_vertices(V, W, far) - V).cwiseAbs().maxCoeff(), 1e-9);
}

TEST(DualQuaternionSkinning, RejectsShearsAndMismatchedSizes) {
  Vertices V = Vertices::Zero(2, 3);
  const SkinWeights W = two_bone_weights({1, 0});
  Eigen::Affine3d shear = Eigen::Affine3d::Identity();
  shear.linear()(0, 1) = 0.3;
  EXPECT_THROW(dual_quaternion_skin_vertices(V, W, {shear, shear}), InvalidInput);
  EXPECT_THROW(dual_quaternion_skin_vertices(V, W, {shear}), InvalidInput);
  EXPECT_THROW(
      dual_quaternion_skin_vertices(Vertices::Zero(3, 3), W,
                                    {Eigen::Affine3d::Identity(), Eigen::Affine3d::Identity()}),
      InvalidInput);
}

}  // namespace
}  // namespace bodyshape
