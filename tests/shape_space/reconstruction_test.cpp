// Tests of E_human (paper eq. 8) and of the reconstruction of a mesh from its Laplace
// coordinates (paper §5.4).
#include "bodyshape/shape_space/reconstruction.h"

#include <gtest/gtest.h>

#include <random>

#include "bodyshape/core/error.h"
#include "bodyshape/mesh/primitives.h"
#include "bodyshape/mesh/topology.h"
#include "shape_space/synthetic_shapes.h"

namespace bodyshape {
namespace {

double rigid_aligned_error(const Vertices& A, const Vertices& B) {
  return testing::rigid_aligned_distances(A, B).maxCoeff();
}

TEST(HumanEnergy, GradientMatchesFiniteDifferences) {
  // A non-symmetric mesh and target coordinates from a different shape, so every term of the
  // gradient (linear part, normal, first-neighbour tangent) is active.
  const Mesh sphere = icosphere(1.0, 2);
  const LaplaceTopology topo(sphere.F, sphere.V.rows());
  const Vertices V = testing::bend(testing::limb_shape(sphere.V, 0.3, 0.25, 0.6, 0.2), 0.5, 0.3);
  const Vertices omega =
      laplace_coordinates(testing::limb_shape(sphere.V, 0.35, 0.2, 0.5, -0.1), topo);
  Vertices G;
  const double e = human_energy(V, topo, omega, &G);
  EXPECT_GT(e, 0);
  std::mt19937_64 rng(7);
  std::uniform_int_distribution<Eigen::Index> pick(0, V.rows() - 1);
  const double h = 1e-6;
  double max_rel = 0;
  for (int s = 0; s < 60; ++s) {
    const Eigen::Index i = pick(rng);
    for (int c = 0; c < 3; ++c) {
      Vertices Vp = V, Vm = V;
      Vp(i, c) += h;
      Vm(i, c) -= h;
      const double fd = (human_energy(Vp, topo, omega) - human_energy(Vm, topo, omega)) / (2 * h);
      max_rel = std::max(max_rel, std::abs(fd - G(i, c)) / (G.cwiseAbs().maxCoeff()));
    }
  }
  EXPECT_LT(max_rel, 1e-6) << "largest FD discrepancy relative to max |gradient|";
  // Directional derivative along a random direction: checks all entries at once.
  Vertices D = Vertices::Random(V.rows(), 3);
  const double fd =
      (human_energy(V + h * D, topo, omega) - human_energy(V - h * D, topo, omega)) / (2 * h);
  const double an = (G.array() * D.array()).sum();
  EXPECT_NEAR(fd, an, 1e-6 * std::abs(an));
}

TEST(HumanEnergy, ZeroAtOwnCoordinatesAndRigidInvariant) {
  const Mesh sphere = icosphere(1.0, 2);
  const LaplaceTopology topo(sphere.F, sphere.V.rows());
  const Vertices V = testing::limb_shape(sphere.V, 0.3, 0.25, 0.6, 0.2);
  const Vertices omega = laplace_coordinates(V, topo);
  EXPECT_LT(human_energy(V, topo, omega), 1e-28);
  const Vertices W = testing::rigid_motion(V, {1, 2, 3}, 0.7, {0.5, -1, 2});
  EXPECT_LT(human_energy(W, topo, omega), 1e-26);
  Vertices G;
  human_energy(testing::bend(V, 0.4, 0.3), topo, omega, &G);
  // Translation invariance: the gradient sums to zero.
  EXPECT_LT(G.colwise().sum().norm(), 1e-12 * G.norm());
}

}  // namespace
}  // namespace bodyshape

namespace bodyshape {
namespace {

struct Start {
  const char* name;
  Vertices V;
};

/// Reconstruction from a mesh's own coordinates returns the mesh up to a rigid motion, from
/// starts of three kinds, with every method.
TEST(Reconstruction, OwnCoordinatesReturnTheMesh) {
  const Mesh templ = icosphere(1.0, 3);
  const LaplaceTopology topo(templ.F, templ.V.rows());
  const Vertices V = testing::limb_shape(templ.V, 0.12, 0.1, 0.5, 0.15);
  const Vertices omega = laplace_coordinates(V, topo);
  std::mt19937_64 rng(3);
  std::normal_distribution<double> N(0, 1);
  Vertices noisy = V;
  for (Eigen::Index i = 0; i < V.rows(); ++i)
    for (int c = 0; c < 3; ++c) noisy(i, c) += 0.003 * N(rng);  // 3 mm noise
  const std::vector<Start> starts{
      {"noisy", noisy},
      {"bent", testing::rigid_motion(testing::bend(V, 0.6, 0.15), {0, 1, 1}, 0.5, {1, 2, 3})},
      {"other shape", testing::limb_shape(templ.V, 0.14, 0.09, 0.45, 0.0)}};
  for (const Start& st : starts) {
    const ReconstructionResult r = reconstruct_from_coordinates(st.V, topo, omega);
    const double err = rigid_aligned_error(r.V, V);
    std::printf("start %-11s: max error %.2e mm, %s, %.3f s\n", st.name, 1e3 * err,
                r.message.c_str(), r.seconds);
    EXPECT_LT(err, 1e-5) << st.name;  // 0.01 mm
    EXPECT_LT(r.final_energy, 1e-9 * r.initial_energy);
    EXPECT_NE(r.status, ReconstructionStatus::MaxIterations);
    // The centroid of the start is kept (translation null space).
    EXPECT_LT((r.V.colwise().mean() - st.V.colwise().mean()).norm(), 1e-12);
  }
}

/// E_human is invariant to rigid motions, so the reconstruction keeps the start's placement: the
/// result lies where the target shape placed like the start lies, without any alignment.
/// Also measures (prints) how far a bent start drifts towards the posture encoded in ω, which
/// the paper's "started from T_i so the posture is kept" does not exclude: ω averaged over
/// symmetric bends encodes the straight posture, and E_human's minimiser is straight.
TEST(Reconstruction, KeepsThePlacementOfTheStart) {
  const Mesh templ = testing::limb_template(16, 24);
  const LaplaceTopology topo(templ.F, templ.V.rows());
  const Vertices A = testing::limb_shape(templ.V, 0.07, 0.06, 0.6, 0.15);
  const Vertices B = testing::limb_shape(templ.V, 0.06, 0.05, 0.65, -0.05);
  const Eigen::Vector3d axis(1, 2, 0.5), t(0.3, -0.2, 1.0);
  const double angle = 2.0;
  const Vertices start = testing::rigid_motion(A, axis, angle, t);
  const Vertices goal = testing::rigid_motion(B, axis, angle, t);
  const ReconstructionResult r =
      reconstruct_from_coordinates(start, topo, laplace_coordinates(B, topo));
  const double unaligned = (r.V - goal).rowwise().norm().mean();
  const double moved = (goal - B).rowwise().norm().mean();
  std::printf(
      "placement kept: mean distance %.3f mm to the target placed like the start (the "
      "rigid motion moves it by %.0f mm)\n",
      1e3 * unaligned, 1e3 * moved);
  EXPECT_LT(unaligned, 0.005 * moved);

  Vertices omega = Vertices::Zero(A.rows(), 3);
  const std::vector<double> angles{-0.6, -0.3, 0.0, 0.3, 0.6};
  for (double a : angles) omega += laplace_coordinates(testing::bend(B, a, 0.2), topo);
  omega /= static_cast<double>(angles.size());
  const Vertices bent = testing::bend(A, 0.6, 0.2);
  const ReconstructionResult q = reconstruct_from_coordinates(bent, topo, omega);
  std::printf(
      "posture drift: mean distance to B bent like the start %.2f mm, to B straight %.2f mm "
      "(%s)\n",
      1e3 * testing::rigid_aligned_distances(q.V, testing::bend(B, 0.6, 0.2)).mean(),
      1e3 * testing::rigid_aligned_distances(q.V, B).mean(), q.message.c_str());
}

// The posture anchor (ReconstructionOptions::anchor): from a bent start toward coordinates
// that do not fix the bend (the mean over several bends of the same limb), the anchored
// points — here the centroids of the two ends of the limb (z below −0.3 and above 0.3 in the
// template) — move less than with the paper's E_human alone (measured there: 30 mm, 300
// iterations). A zero weight is exactly the unanchored run.
TEST(Reconstruction, AnchorHoldsTheAnchoredPointsOfTheStart) {
  const Mesh templ = testing::limb_template(16, 24);
  const LaplaceTopology topo(templ.F, templ.V.rows());
  const Vertices A = testing::limb_shape(templ.V, 0.07, 0.06, 0.6, 0.15);
  Vertices omega = Vertices::Zero(A.rows(), 3);
  const std::vector<double> angles{-0.6, -0.3, 0.0, 0.3, 0.6};
  for (double a : angles) omega += laplace_coordinates(testing::bend(A, a, 0.2), topo);
  omega /= static_cast<double>(angles.size());
  const Vertices start = testing::bend(A, 0.6, 0.2);

  std::vector<Eigen::Triplet<double>> t;
  int low = 0, high = 0;
  for (Eigen::Index i = 0; i < templ.V.rows(); ++i) {
    if (templ.V(i, 2) < -0.3) ++low;
    if (templ.V(i, 2) > 0.3) ++high;
  }
  for (Eigen::Index i = 0; i < templ.V.rows(); ++i) {
    if (templ.V(i, 2) < -0.3) t.emplace_back(0, static_cast<int>(i), 1.0 / low);
    if (templ.V(i, 2) > 0.3) t.emplace_back(1, static_cast<int>(i), 1.0 / high);
  }
  ASSERT_GT(low, 0);
  ASSERT_GT(high, 0);
  Eigen::SparseMatrix<double, Eigen::RowMajor> ends(2, templ.V.rows());
  ends.setFromTriplets(t.begin(), t.end());
  const auto moved = [&](const Vertices& V) { return ((ends * V) - (ends * start)).norm(); };

  ReconstructionOptions o;
  o.max_iterations = 300;
  const ReconstructionResult free = reconstruct_from_coordinates(start, topo, omega, o);
  o.anchor = &ends;
  o.anchor_weight = 0;
  const ReconstructionResult zero = reconstruct_from_coordinates(start, topo, omega, o);
  // A penalty method: the anchored points' violation falls as the weight grows, E_human's share
  // of the minimum rises (the price of holding them), and a weight that dominates holds them.
  o.anchor_weight = 1e3;
  const ReconstructionResult mid = reconstruct_from_coordinates(start, topo, omega, o);
  o.anchor_weight = 1e5;
  const ReconstructionResult held = reconstruct_from_coordinates(start, topo, omega, o);
  std::printf("anchored points moved %.2f mm (weight 1e3), %.2f mm (1e5); E_human alone: %.2f mm\n",
              1e3 * moved(mid.V), 1e3 * moved(held.V), 1e3 * moved(free.V));
  EXPECT_EQ(zero.V, free.V);
  EXPECT_LT(moved(mid.V), moved(free.V));
  EXPECT_LT(moved(held.V), moved(mid.V));
  EXPECT_LT(moved(held.V), 0.05 * moved(free.V));
  EXPECT_GT(held.final_energy, free.final_energy);
  EXPECT_LT(held.final_energy, held.initial_energy);
  // Bad input: an anchor of another size, a negative weight.
  Eigen::SparseMatrix<double, Eigen::RowMajor> wrong(2, templ.V.rows() - 1);
  o.anchor = &wrong;
  EXPECT_THROW(reconstruct_from_coordinates(start, topo, omega, o), InvalidInput);
  o.anchor = &ends;
  o.anchor_weight = -1;
  EXPECT_THROW(reconstruct_from_coordinates(start, topo, omega, o), InvalidInput);
}

TEST(Reconstruction, ScalesToTheTargetAboutTheCentroid) {
  const Mesh templ = testing::limb_template(12, 16);
  const LaplaceTopology topo(templ.F, templ.V.rows());
  const Vertices V = testing::limb_shape(templ.V, 0.07, 0.06, 0.6, 0.15);
  const Vertices omega = laplace_coordinates(V, topo);
  ReconstructionOptions o;
  o.target_scale = 1.2 * testing::proxy_scale(V, templ.F);
  int calls = 0;
  o.average_geodesic_distance = [&](const Vertices& W, const Faces& F) {
    ++calls;
    return testing::proxy_scale(W, F);
  };
  const Vertices start = testing::bend(V, 0.3, 0.2);
  const ReconstructionResult r = reconstruct_from_coordinates(start, topo, omega, o);
  EXPECT_EQ(calls, 1);
  EXPECT_NEAR(testing::proxy_scale(r.V, templ.F), o.target_scale, 1e-9);
  EXPECT_NEAR(r.scale_factor, 1.2, 0.01);
  EXPECT_LT((r.V.colwise().mean() - start.colwise().mean()).norm(), 1e-12);
  Vertices W = V;
  EXPECT_NEAR(scale_about_centroid(W, 2.0, 3.0), 1.5, 1e-15);
  const Eigen::RowVector3d c = V.colwise().mean();
  const Vertices expected = ((V.rowwise() - c) * 1.5).rowwise() + c;
  EXPECT_LT((W - expected).cwiseAbs().maxCoeff(), 1e-15);
  EXPECT_THROW(scale_about_centroid(W, 0.0, 1.0), InvalidInput);
}

TEST(Reconstruction, StatusAndBadInput) {
  const Mesh templ = testing::limb_template(12, 16);
  const LaplaceTopology topo(templ.F, templ.V.rows());
  const Vertices V = testing::limb_shape(templ.V, 0.07, 0.06, 0.6, 0.15);
  const Vertices omega = laplace_coordinates(V, topo);
  ReconstructionOptions o;
  o.max_iterations = 3;
  const ReconstructionResult r =
      reconstruct_from_coordinates(testing::bend(V, 0.5, 0.2), topo, omega, o);
  EXPECT_EQ(r.status, ReconstructionStatus::MaxIterations);
  EXPECT_EQ(r.iterations, 3);
  EXPECT_LT(r.final_energy, r.initial_energy);
  EXPECT_STREQ(to_string(r.status), "max iterations");
  // No iteration allowed: the start comes back unchanged (an edge case of the iteration loop).
  ReconstructionOptions none;
  none.max_iterations = 0;
  const Vertices bent = testing::bend(V, 0.5, 0.2);
  const ReconstructionResult r0 = reconstruct_from_coordinates(bent, topo, omega, none);
  EXPECT_EQ(r0.iterations, 0);
  EXPECT_EQ(r0.status, ReconstructionStatus::MaxIterations);
  EXPECT_LT((r0.V - bent).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_THROW(reconstruct_from_coordinates(V.topRows(10), topo, omega), InvalidInput);
  EXPECT_THROW(reconstruct_from_coordinates(V, topo, omega.topRows(10)), InvalidInput);
  ReconstructionOptions no_callback;
  no_callback.target_scale = 1.0;
  EXPECT_THROW(reconstruct_from_coordinates(V, topo, omega, no_callback), InvalidInput);
  ReconstructionOptions bad;
  bad.history = 0;
  EXPECT_THROW(reconstruct_from_coordinates(V, topo, omega, bad), InvalidInput);
  // Already at the minimum: nothing to do, converged.
  const ReconstructionResult same = reconstruct_from_coordinates(V, topo, omega);
  EXPECT_EQ(same.status, ReconstructionStatus::Converged);
  EXPECT_LT(testing::rigid_aligned_distances(same.V, V).maxCoeff(), 1e-12);
}

}  // namespace
}  // namespace bodyshape
