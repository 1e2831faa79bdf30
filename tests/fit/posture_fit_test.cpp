#include "bodyshape/fit/posture_fit.h"

#include <gtest/gtest.h>

#include <numeric>

#include "bodyshape/core/error.h"
#include "fit_fixtures.h"

namespace bodyshape {
namespace {

double max_vertex_error(const Vertices& a, const Vertices& b) {
  return (a - b).rowwise().norm().maxCoeff();
}

TEST(PostureFit, RecoversAPostureFromKnownCorrespondences) {
  const RiggedTemplate& t = testing::makehuman_base_template();
  const Posture truth = testing::random_test_posture(3, 0.25);
  const Vertices target = pose_template(t, truth);
  // Every 7th vertex: enough to determine all 55 parameters, and fast for the L-BFGS variant.
  std::vector<int> all;
  for (int v = 0; v < t.V.rows(); v += 7) all.push_back(v);
  Vertices sub(static_cast<Eigen::Index>(all.size()), 3);
  for (size_t i = 0; i < all.size(); ++i) sub.row(Eigen::Index(i)) = target.row(all[i]);
  for (SolverKind solver : {SolverKind::kLevenbergMarquardt, SolverKind::kLbfgs}) {
    PostureFitOptions o;
    o.solver = solver;
    o.max_iterations = solver == SolverKind::kLbfgs ? 2000 : 100;
    const auto r = fit_posture_to_points(t, all, sub, identity_posture(), o);
    EXPECT_LT(r.final_energy, r.initial_energy) << to_string(solver);
    const double err = max_vertex_error(pose_template(t, r.posture), target);
    EXPECT_LT(err, solver == SolverKind::kLevenbergMarquardt ? 1e-6 : 2e-3)
        << to_string(solver) << ": " << r.summary();
  }
}

TEST(PostureFit, LandmarksThenScanFitAPosedBody) {
  const RiggedTemplate& t = testing::makehuman_base_template();
  const Posture truth = testing::random_test_posture(11, 0.2);
  Mesh scan;
  scan.V = pose_template(t, truth);
  scan.F = t.F;
  const LandmarkPositions lm = landmark_positions(scan.V, hm08_landmarks());
  // Frame 1: closed-form similarity, then E_lnd, then E_nn (paper §5.2, DESIGN §6).
  const Posture init = initial_posture_from_landmarks(t, lm);
  const auto r_lnd = fit_posture_to_landmarks(t, lm, init);
  EXPECT_LE(r_lnd.final_energy, r_lnd.initial_energy);
  const LandmarkPositions got =
      landmark_positions(pose_template(t, r_lnd.posture), hm08_landmarks());
  EXPECT_LT((got - lm).rowwise().norm().maxCoeff(), 0.01) << r_lnd.summary();
  const ScanIndex index(scan);
  const auto r_nn = fit_posture_to_scan(t, index, r_lnd.posture);
  EXPECT_LE(r_nn.final_energy, r_nn.initial_energy + 1e-12) << r_nn.summary();
  EXPECT_LT(r_nn.mean_distance, 0.002) << r_nn.summary();
  // Point-to-point ICP on a same-resolution surface slides slowly; it must still improve on the
  // landmark-only posture and end within a few millimetres.
  const double err_lnd = (pose_template(t, r_lnd.posture) - scan.V).rowwise().norm().mean();
  const double err_nn = (pose_template(t, r_nn.posture) - scan.V).rowwise().norm().mean();
  EXPECT_LT(err_nn, err_lnd) << r_nn.summary();
  EXPECT_LT(err_nn, 0.008) << r_nn.summary();
}

TEST(PostureFit, InitialSimilarityIsExactForASimilarityTransform) {
  const RiggedTemplate& t = testing::makehuman_base_template();
  Posture p = identity_posture();
  p.root_rotation = Eigen::Vector3d(0.1, 1.2, -0.3);
  p.scale = 1.07;
  p.translation = Eigen::Vector3d(0.3, -0.1, 2.0);
  const Vertices posed = pose_template(t, p);
  const Posture q = initial_posture_from_landmarks(t, landmark_positions(posed, hm08_landmarks()));
  EXPECT_LT(max_vertex_error(pose_template(t, q), posed), 1e-9);
}

TEST(PostureFit, BadInputIsRejected) {
  const RiggedTemplate& t = testing::makehuman_base_template();
  Vertices targets(2, 3);
  targets.setZero();
  EXPECT_THROW(fit_posture_to_points(t, {0}, targets, identity_posture()), InvalidInput);
  EXPECT_THROW(fit_posture_to_points(t, {0, int(t.V.rows())}, targets, identity_posture()),
               InvalidInput);
  targets(0, 0) = std::nan("");
  EXPECT_THROW(fit_posture_to_points(t, {0, 1}, targets, identity_posture()), InvalidInput);
  Mesh empty;
  EXPECT_THROW(ScanIndex{empty}, InvalidInput);
}

}  // namespace
}  // namespace bodyshape
