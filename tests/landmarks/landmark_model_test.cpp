#include "bodyshape/landmarks/landmark_model.h"
#include "bodyshape/landmarks/landmark_prediction.h"
#include "bodyshape/mesh/subdivision.h"
#include "bodyshape/synth/scan_set.h"

#include <gtest/gtest.h>

#include <numbers>
#include <random>

#include "bodyshape/core/error.h"
#include "bodyshape/geodesic/disk_area.h"
#include "bodyshape/geodesic/fast_marching.h"
#include "bodyshape/synth/population.h"
#include "bodyshape/synth/subject.h"
#include "test_util.h"

namespace bodyshape {
namespace {

TEST(LandmarkModel, GaussianMatchesTheAnalyticDensity) {
  // Samples of a known 2-D normal: the fitted mean/covariance converge, and log_density equals
  // the closed form for the fitted parameters.
  std::mt19937_64 rng(1);
  std::normal_distribution<double> n(0, 1);
  Eigen::Matrix2d L;
  L << 2, 0, 0.5, 0.3;
  Eigen::MatrixXd X(20000, 2);
  for (int i = 0; i < X.rows(); ++i)
    X.row(i) = (L * Eigen::Vector2d(n(rng), n(rng)) + Eigen::Vector2d(1, -2)).transpose();
  const Gaussian g = fit_gaussian(X, 0.0);
  EXPECT_NEAR(g.mean(0), 1, 0.05);
  EXPECT_NEAR(g.mean(1), -2, 0.02);
  const Eigen::Matrix2d S = L * L.transpose();
  EXPECT_LT((g.covariance - S).cwiseAbs().maxCoeff(), 0.1);
  const Eigen::Vector2d x(0.3, -1.7);
  const Eigen::Vector2d d = x - g.mean;
  const double expected = -0.5 * d.dot(g.covariance.inverse() * d) -
                          0.5 * std::log(g.covariance.determinant()) -
                          std::log(2 * std::numbers::pi);
  EXPECT_NEAR(g.log_density(x), expected, 1e-10);
  EXPECT_THROW(fit_gaussian(Eigen::MatrixXd(0, 2)), InvalidInput);
}

TEST(LandmarkModel, ProcrustesRecoversRigidMotionsAndReflections) {
  LandmarkPositions a = LandmarkPositions::Random();
  Eigen::Affine3d T = Eigen::Affine3d::Identity();
  T.linear() = Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  T.translation() = Eigen::Vector3d(0.3, -1, 2);
  LandmarkPositions b;
  for (int k = 0; k < kNumLandmarks; ++k) b.row(k) = (T * a.row(k).transpose()).transpose();
  EXPECT_LT((align_landmarks(a, b, false).matrix() - T.matrix()).cwiseAbs().maxCoeff(), 1e-9);
  // A mirrored copy: only the reflection-allowing alignment maps it exactly.
  LandmarkPositions m = b;
  m.col(0) *= -1;
  const Eigen::Affine3d R = align_landmarks(a, m, true);
  EXPECT_LT(R.linear().determinant(), 0);
  LandmarkPositions back;
  for (int k = 0; k < kNumLandmarks; ++k) back.row(k) = (R * a.row(k).transpose()).transpose();
  EXPECT_LT((back - m).cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_GT(align_landmarks(a, m, false).linear().determinant(), 0);
}

TEST(LandmarkModel, TrueLandmarksRankHighOnHeldOutSubjects) {
  // Train on 6 subjects × 3 postures of the 1605-vertex proxy topology; on 2 held-out subjects
  // in 2 postures rank the true landmark vertex among the 200 vertices nearest to it by node
  // potential (paper §5.1's label set), and check that edge lengths in the aligned canonical
  // forms vary little across postures of one subject.
  const BodyFactory factory(testing::makehuman_dir());
  const auto people = sample_population(8, 11, factory.model());
  std::vector<Mesh> train;
  std::vector<std::vector<Mesh>> test(2);
  std::array<int, kNumLandmarks> lv{};
  for (int s = 0; s < 8; ++s) {
    const Subject subject = make_subject(factory, people[size_t(s)]);
    const RiggedTemplate t = subject_template(factory, subject, "proxy:female1605");
    lv = t.landmark_vertex;
    for (int p = 0; p < (s < 6 ? 3 : 2); ++p) {
      const SubjectPose sp =
          p == 0 ? standard_pose(factory) : library_pose(factory, subject, 4 * p + s % 3);
      const PosedSubject posed = pose_subject(factory, subject, sp.pose);
      Mesh m =
          posed_proxy(factory, factory.proxy(factory.proxy_path("female1605")), subject, posed);
      (s < 6 ? train : test[size_t(s - 6)]).push_back(m);
    }
  }
  LandmarkModelOptions o;
  o.canonical_landmarks = 150;
  o.descriptor_max_edge = 0.01;  // two Loop steps of the proxy (the default's three: 4x slower)
  const LandmarkModel model = train_landmark_model(train, lv, o);
  int top5 = 0, total = 0;
  std::vector<int> ranks;
  for (const auto& subject : test) {
    for (const Mesh& m : subject) {
      // Descriptors on the smooth surface, as training and prediction measure them.
      const FastMarching fm(loop_subdivide_to(m, o.descriptor_max_edge));
      for (int k = 0; k < kNumLandmarks; ++k) {
        const Eigen::RowVector3d p = m.V.row(lv[size_t(k)]);
        std::vector<std::pair<double, int>> near;
        for (int v = 0; v < m.V.rows(); ++v) near.push_back({(m.V.row(v) - p).squaredNorm(), v});
        std::partial_sort(near.begin(), near.begin() + 200, near.end());
        std::vector<int> cand;
        for (int i = 0; i < 200; ++i) cand.push_back(near[size_t(i)].second);
        const Eigen::MatrixXd D = disk_area_descriptors(fm, cand, model.radii);
        const double truth =
            model.node[size_t(k)].log_density(D.row(0).transpose());  // cand[0] is the true vertex
        int rank = 0;
        for (int i = 1; i < 200; ++i)
          rank += model.node[size_t(k)].log_density(D.row(i).transpose()) > truth;
        ranks.push_back(rank);
        top5 += rank < 5;
        ++total;
      }
    }
  }
  std::sort(ranks.begin(), ranks.end());
  std::printf(
      "node potential: true vertex in the top 5 of 200 for %d of %d landmarks; median rank %d\n",
      top5, total, ranks[ranks.size() / 2]);
  EXPECT_GT(top5, total / 2);  // "for most landmarks"
  // Edge lengths of the canonical forms: within-subject spread small against the lengths.
  double worst = 0;
  for (int e = 0; e < kNumLandmarks - 1; ++e) {
    worst = std::max(
        worst, std::sqrt(model.edge[size_t(e)].covariance(0, 0)) / model.edge[size_t(e)].mean(0));
  }
  std::printf("edge length relative spread over all training meshes: max %.3f\n", worst);
  EXPECT_LT(worst, 0.25);

  // Tracking (paper §5.1): a held-out subject squatting, 9 frames; landmarks of frame 1 given,
  // each later frame predicted from the previous prediction.
  const Subject subject = make_subject(factory, people[7]);
  const ProxyFit& proxy = factory.proxy(factory.proxy_path("female1605"));
  LandmarkPositions prev;
  double sum = 0;
  int n = 0;
  for (int i = 0; i < 9; ++i) {
    const Posture p =
        motion_posture(Motion::kSquat, i, 17, subject.skeleton);  // first half of a squat
    const PosedSubject posed = pose_subject(
        factory, subject, makehuman_pose_from_posture(factory.rig(), subject.skeleton, p));
    const Mesh m = posed_proxy(factory, proxy, subject, posed);
    LandmarkPositions truth;
    for (int k = 0; k < kNumLandmarks; ++k) truth.row(k) = m.V.row(lv[size_t(k)]);
    if (i > 0) {
      LandmarkPredictionOptions po;
      po.canonical_landmarks = 150;
      po.descriptor_max_edge = o.descriptor_max_edge;
      const LandmarkPredictionResult r = predict_landmarks(model, m, prev, po);
      const double err = (r.landmarks - truth).rowwise().norm().mean();
      sum += err;
      ++n;
      prev = r.landmarks;
    } else {
      prev = truth;
    }
  }
  std::printf("tracked landmarks: mean error %.1f mm over %d predicted frames\n", 1000 * sum / n,
              n);
  EXPECT_LT(sum / n, 0.03);
}

}  // namespace
}  // namespace bodyshape
