#include "bodyshape/sscape/sscape.h"

#include <gtest/gtest.h>

#include <cstdio>
#include <random>

#include "bodyshape/core/error.h"
#include "bodyshape/synth/population.h"
#include "bodyshape/synth/subject.h"
#include "test_util.h"

namespace bodyshape {
namespace {

// --- the bounded least-squares solver, against enumeration of every active set ---

double qp_objective(const Eigen::MatrixXd& H, const Eigen::VectorXd& b, const Eigen::VectorXd& x) {
  return 0.5 * x.dot(H * x) - b.dot(x);
}

TEST(SscapeBoxQp, MatchesEnumerationOfAllActiveSets) {
  std::mt19937_64 rng(3);
  std::normal_distribution<double> n(0, 1);
  constexpr int kN = 5;
  for (int trial = 0; trial < 30; ++trial) {
    Eigen::MatrixXd A(8, kN);
    for (int i = 0; i < A.size(); ++i) A.data()[i] = n(rng);
    const Eigen::MatrixXd H = A.transpose() * A + 0.01 * Eigen::MatrixXd::Identity(kN, kN);
    Eigen::VectorXd b(kN), lo(kN), hi(kN);
    for (int i = 0; i < kN; ++i) {
      b(i) = 3 * n(rng);
      lo(i) = -std::abs(n(rng));
      hi(i) = std::abs(n(rng));
    }
    // Brute force: each variable at its lower bound, its upper bound or free (3^5 sets); the
    // feasible minimiser of each set, the best one overall.
    double best = std::numeric_limits<double>::infinity();
    Eigen::VectorXd best_x;
    for (int code = 0; code < 243; ++code) {
      std::vector<int> st(kN);
      for (int i = 0, c = code; i < kN; ++i, c /= 3) st[size_t(i)] = c % 3;
      Eigen::VectorXd x = Eigen::VectorXd::Zero(kN);
      std::vector<int> fr;
      for (int i = 0; i < kN; ++i) {
        if (st[size_t(i)] == 0) x(i) = lo(i);
        if (st[size_t(i)] == 1) x(i) = hi(i);
        if (st[size_t(i)] == 2) fr.push_back(i);
      }
      if (!fr.empty()) {
        const auto m = Eigen::Index(fr.size());
        Eigen::MatrixXd Hf(m, m);
        Eigen::VectorXd rf(m);
        const Eigen::VectorXd r = b - H * x;
        for (Eigen::Index a = 0; a < m; ++a) {
          rf(a) = r(fr[size_t(a)]);
          for (Eigen::Index c = 0; c < m; ++c) Hf(a, c) = H(fr[size_t(a)], fr[size_t(c)]);
        }
        const Eigen::VectorXd y = Hf.ldlt().solve(rf);
        for (Eigen::Index a = 0; a < m; ++a) x(fr[size_t(a)]) = y(a);
      }
      if ((x.array() < lo.array() - 1e-12).any() || (x.array() > hi.array() + 1e-12).any())
        continue;
      const double f = qp_objective(H, b, x);
      if (f < best) best = f, best_x = x;
    }
    Eigen::VectorXd x = Eigen::VectorXd::Zero(kN);
    solve_box_qp(H, b, lo, hi, x);
    EXPECT_TRUE((x.array() >= lo.array()).all() && (x.array() <= hi.array()).all());
    EXPECT_NEAR(qp_objective(H, b, x), best, 1e-10 * std::max(1.0, std::abs(best)));
    EXPECT_LT((x - best_x).cwiseAbs().maxCoeff(), 1e-7) << "trial " << trial;
  }
  // An interior minimiser is the unconstrained solution.
  const Eigen::MatrixXd H = Eigen::Vector3d(1, 2, 4).asDiagonal();
  Eigen::VectorXd x = Eigen::VectorXd::Zero(3);
  solve_box_qp(H, Eigen::Vector3d(0.5, 1, -2), Eigen::Vector3d::Constant(-3),
               Eigen::Vector3d::Constant(3), x);
  EXPECT_LT((x - Eigen::Vector3d(0.5, 0.5, -0.5)).norm(), 1e-14);
  EXPECT_THROW(solve_box_qp(H, Eigen::Vector3d::Zero(), Eigen::Vector3d::Constant(1),
                            Eigen::Vector3d::Constant(-1), x),
               InvalidInput);
}

// --- generated subjects at the 1605-vertex proxy resolution ---

struct ProxyData {
  BodyFactory factory{testing::makehuman_dir()};
  std::vector<Vertices> meshes;  ///< standard posture, training subjects first
  std::vector<Skeleton> joints;
  RiggedTemplate first;  ///< faces, weights, landmark vertices (topology data)
  JointRegressor regressor;
  SscapeModel model;
  static constexpr int kTrain = 14;
  static constexpr int kTotal = 16;
};

const ProxyData& proxy_data() {
  static const ProxyData* d = [] {
    auto* p = new ProxyData;
    const auto people = sample_population(ProxyData::kTotal, 61, p->factory.model());
    for (int s = 0; s < ProxyData::kTotal; ++s) {
      const Subject subject = make_subject(p->factory, people[size_t(s)]);
      const RiggedTemplate t = subject_template(p->factory, subject, "proxy:female1605");
      if (s == 0) p->first = t;
      p->meshes.push_back(t.V);
      p->joints.push_back(subject.skeleton);
    }
    const std::vector<Vertices> train(p->meshes.begin(), p->meshes.begin() + ProxyData::kTrain);
    const std::vector<Skeleton> train_joints(p->joints.begin(),
                                             p->joints.begin() + ProxyData::kTrain);
    p->regressor = train_joint_regressor(train, train_joints, p->first.V, p->first.skeleton);
    p->model =
        train_sscape(train, p->first.F, p->first.weights, p->first.landmark_vertex, p->regressor);
    return p;
  }();
  return *d;
}

Mesh as_mesh(const Vertices& V, const Faces& F) {
  Mesh m;
  m.V = V;
  m.F = F;
  return m;
}

LandmarkPositions landmarks_of(const SscapeModel& m, const Vertices& V) {
  LandmarkPositions L;
  for (int k = 0; k < kNumLandmarks; ++k) L.row(k) = V.row(m.rigged.landmark_vertex[size_t(k)]);
  return L;
}

// A training body in the model frame (aligned rigidly to the mean, as in training).
Vertices aligned_to_model(const SscapeModel& m, const Vertices& V) {
  const Eigen::Affine3d T = rigid_alignment(V, m.rigged.V);
  return (V * T.linear().transpose()).rowwise() + T.translation().transpose();
}

double mean_vertex_error(const Vertices& a, const Vertices& b) {
  return (a - b).rowwise().norm().mean();
}

// A body of the model posed by the model's 17-bone LBS, joints regressed from the body.
Vertices pose_body(const SscapeModel& m, const Vertices& body, const Posture& p) {
  return skin_vertices(body, m.rigged.weights, bone_transforms(m.joint_regressor.apply(body), p));
}

Posture test_posture(int variant) {
  Posture p;
  p.root_rotation = Eigen::Vector3d(0.05, 0.4 + 0.3 * variant, -0.03);
  p.translation = Eigen::Vector3d(0.2, 0.05, -0.4 * variant);
  p.rotation[bone::kUpperarmL] = Eigen::Vector3d(0, 0, -0.5 - 0.2 * variant);
  p.rotation[bone::kUpperarmR] = Eigen::Vector3d(0.2 * variant, 0, 0.6);
  p.rotation[bone::kForearmL] = Eigen::Vector3d(0, -0.4 * variant, 0);
  p.rotation[bone::kThighL] = Eigen::Vector3d(-0.4, 0, 0.05 * variant);
  p.rotation[bone::kShinL] = Eigen::Vector3d(0.5, 0, 0);
  p.rotation[bone::kThighR] = Eigen::Vector3d(0.1 * variant, 0, -0.1);
  p.rotation[bone::kUpperBack] = Eigen::Vector3d(0.1, 0.1 * variant, 0);
  return p;
}

TEST(Sscape, TrainingKeepsTheVarianceWithOrthonormalComponents) {
  const ProxyData& d = proxy_data();
  const SscapeModel& m = d.model;
  const int c = m.num_components();
  std::printf("S-SCAPE on %d proxy subjects: %d components, %.2f%% of %.3g m^2\n", m.num_samples, c,
              100 * m.variances.sum() / m.total_variance, m.total_variance);
  ASSERT_GT(c, 0);
  EXPECT_EQ(m.num_samples, ProxyData::kTrain);
  EXPECT_GE(m.variances.sum(), 0.97 * m.total_variance);
  // Fewest such components: without the last one the kept share is below 97 %.
  EXPECT_LT(m.variances.head(c - 1).sum(), 0.97 * m.total_variance);
  for (int i = 1; i < c; ++i) EXPECT_GE(m.variances(i - 1), m.variances(i));
  EXPECT_LT((m.components.transpose() * m.components - Eigen::MatrixXd::Identity(c, c))
                .cwiseAbs()
                .maxCoeff(),
            1e-10);
  // The variances are those of the aligned training bodies' coefficients, and the mean is
  // their mean (generator ground truth of the PCA). The training bodies are aligned to the mean
  // again here, independently of the trainer's loop.
  Eigen::MatrixXd C(c, ProxyData::kTrain);
  Vertices mean = Vertices::Zero(m.rigged.V.rows(), 3);
  for (int s = 0; s < ProxyData::kTrain; ++s) {
    const Vertices a = aligned_to_model(m, d.meshes[size_t(s)]);
    C.col(s) = m.project(a);
    mean += a / ProxyData::kTrain;
  }
  EXPECT_LT((mean - m.rigged.V).cwiseAbs().maxCoeff(), 1e-6);
  EXPECT_LT(C.rowwise().mean().cwiseAbs().maxCoeff(), 1e-6);
  const Eigen::VectorXd var = C.rowwise().squaredNorm() / (ProxyData::kTrain - 1);
  EXPECT_LT(((var - m.variances).array() / m.variances.array()).abs().maxCoeff(), 1e-4);
  // Invariance: moving the training bodies rigidly changes nothing but the frame.
  std::vector<Vertices> moved;
  for (int s = 0; s < ProxyData::kTrain; ++s) {
    const Eigen::Matrix3d R =
        Eigen::AngleAxisd(0.1 * s, Eigen::Vector3d(0.2, 1, 0.1).normalized()).toRotationMatrix();
    moved.push_back((d.meshes[size_t(s)] * R.transpose()).rowwise() +
                    Eigen::RowVector3d(0.1 * s, -0.5, 2));
  }
  const SscapeModel m2 =
      train_sscape(moved, d.first.F, d.first.weights, d.first.landmark_vertex, d.regressor);
  ASSERT_EQ(m2.num_components(), c);
  EXPECT_LT(((m2.variances - m.variances).array() / m.variances.array()).abs().maxCoeff(), 1e-6);
  // The skeleton follows the mean.
  EXPECT_LT((m.rigged.skeleton.joints - d.regressor.apply(m.rigged.V).joints).norm(), 1e-12);
  EXPECT_THROW(
      train_sscape({d.meshes[0]}, d.first.F, d.first.weights, d.first.landmark_vertex, d.regressor),
      InvalidInput);
  EXPECT_THROW(train_sscape({d.meshes[0], d.meshes[1].topRows(100)}, d.first.F, d.first.weights,
                            d.first.landmark_vertex, d.regressor),
               InvalidInput);
}

TEST(Sscape, PosedModelIsExactlyAffineInTheCoefficients) {
  // Joints regressed from μ + U c move the bones with c; the linearisation accounts for it and
  // must equal the posed body for any c (brute force: pose the shape directly).
  const SscapeModel& m = proxy_data().model;
  std::mt19937_64 rng(5);
  std::normal_distribution<double> n(0, 1);
  std::vector<int> all(size_t(m.rigged.V.rows()));
  for (size_t i = 0; i < all.size(); ++i) all[i] = int(i);
  for (int variant = 0; variant < 3; ++variant) {
    Posture p = test_posture(variant);
    p.scale = 0.9 + 0.1 * variant;
    const SscapeLinearization lin = linearize_posed(m, p, all);
    Eigen::VectorXd c(m.num_components());
    for (int i = 0; i < c.size(); ++i) c(i) = 2 * n(rng) * std::sqrt(m.variances(i));
    const Vertices want = pose_body(m, m.shape(c), p);
    const Eigen::VectorXd got = lin.offset + lin.jacobian * c;
    const Eigen::VectorXd w = Eigen::Map<const Eigen::VectorXd>(want.data(), want.size());
    EXPECT_LT((got - w).cwiseAbs().maxCoeff(), 1e-10) << "variant " << variant;
  }
}

TEST(Sscape, RecoversATrainingSubjectInTheStandardPosture) {
  const ProxyData& d = proxy_data();
  const SscapeModel& m = d.model;
  const Vertices& truth = d.meshes[3];
  const Mesh scan = as_mesh(truth, d.first.F);
  SscapeFitOptions o;
  int calls = 0;
  o.progress = [&](int, double) { ++calls; };
  const SscapeFitResult r = fit_sscape(m, {scan}, {landmarks_of(m, truth)}, o);
  std::printf("standard posture: %s\n", r.summary().c_str());
  ASSERT_EQ(r.posed.size(), 1u);
  EXPECT_EQ(calls, r.alternations);
  EXPECT_NE(r.status, SolverStatus::kFailed);
  // The projection onto the 97 % model is the best the model can do in the model frame.
  const Vertices aligned = aligned_to_model(m, truth);
  const double floor = mean_vertex_error(m.shape(m.project(aligned)), aligned);
  const double posed_err = mean_vertex_error(r.posed[0], truth);
  const Vertices body = aligned_to_model(m, r.body_standard);
  const double body_err = mean_vertex_error(body, aligned);
  std::printf("mean vertex error: posed %.2f mm, standard body %.2f mm (projection %.2f mm)\n",
              1000 * posed_err, 1000 * body_err, 1000 * floor);
  EXPECT_LT(posed_err, 0.005);  // within 5 mm
  EXPECT_LT(body_err, 0.005);
  // The posed output is body_standard posed by the returned posture and skeleton.
  RiggedTemplate t = m.rigged;
  t.V = r.body_standard;
  t.skeleton = r.skeleton;
  EXPECT_LT((pose_template(t, r.postures[0]) - r.posed[0]).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_LT((r.skeleton.joints - d.regressor.apply(r.body_standard).joints).norm(), 1e-12);
  EXPECT_THROW(fit_sscape(m, {scan}, {}, o), InvalidInput);
  EXPECT_THROW(fit_sscape(m, {}, {}, o), InvalidInput);
}

TEST(Sscape, CoefficientsStayWithinTheBound) {
  // A body far outside the training population: 5 and 4.5 standard deviations along the first
  // two components (no rigid motion or scale of the posture can undo that). With the ±3σ
  // bound every |c_i| ≤ 3 σ_i; with the bound lifted some coefficient exceeds it, so the bound
  // is what holds them.
  const ProxyData& d = proxy_data();
  const SscapeModel& m = d.model;
  const Vertices base = aligned_to_model(m, d.meshes[5]);
  Eigen::VectorXd far = Eigen::VectorXd::Zero(m.num_components());
  far(0) = 5 * std::sqrt(m.variances(0));
  far(1) = -4.5 * std::sqrt(m.variances(1));
  // The far shape plus the subject's detail the model does not span.
  const Vertices body = m.shape(far) + (base - m.shape(m.project(base)));
  const Mesh scan = as_mesh(body, d.first.F);
  SscapeFitOptions o;
  o.max_alternations = 6;
  const SscapeFitResult r = fit_sscape(m, {scan}, {landmarks_of(m, body)}, o);
  std::printf("exaggerated body, bound 3: %s\n", r.summary().c_str());
  const Eigen::ArrayXd z = r.coefficients.array() / m.variances.array().sqrt();
  EXPECT_LE(z.abs().maxCoeff(), 3.0 * (1 + 1e-9));
  EXPECT_GT(r.coefficients_at_bound, 0);
  o.bound = 1e6;
  const SscapeFitResult free = fit_sscape(m, {scan}, {landmarks_of(m, body)}, o);
  const Eigen::ArrayXd zf = free.coefficients.array() / m.variances.array().sqrt();
  std::printf("exaggerated body, unbounded: max |c_i|/sigma_i %.2f\n", zf.abs().maxCoeff());
  EXPECT_GT(zf.abs().maxCoeff(), 3.0);
}

TEST(Sscape, RecoversAPosedTrainingSubject) {
  const ProxyData& d = proxy_data();
  const SscapeModel& m = d.model;
  const Vertices body = aligned_to_model(m, d.meshes[7]);
  const Vertices scan_V = pose_body(m, body, test_posture(1));
  const SscapeFitResult r = fit_sscape(m, {as_mesh(scan_V, d.first.F)}, {landmarks_of(m, scan_V)});
  std::printf("posed: %s\n", r.summary().c_str());
  const double posed_err = mean_vertex_error(r.posed[0], scan_V);
  const double body_err = mean_vertex_error(aligned_to_model(m, r.body_standard), body);
  const double floor = mean_vertex_error(m.shape(m.project(body)), body);
  std::printf(
      "posed subject: mean vertex error posed %.2f mm, standard body %.2f mm "
      "(projection %.2f mm)\n",
      1000 * posed_err, 1000 * body_err, 1000 * floor);
  // Looser than in the standard posture: shape and posture trade off (measured: the thigh
  // twisted by ~1 rad against the generating posture, compensated by the shin, with 3
  // components and 17 bones), so the baseline recovers the posed surface better than the bones.
  EXPECT_LT(posed_err, 0.010);
  EXPECT_LT(body_err, 0.015);
  // The global posture is found (to ~8°: the root's rotation trades off against the back's).
  const Posture truth = test_posture(1);
  const Eigen::Matrix3d dR = axis_angle_to_matrix(r.postures[0].root_rotation) *
                             axis_angle_to_matrix(truth.root_rotation).transpose();
  EXPECT_LT(matrix_to_axis_angle(dR).norm(), 0.2);
  EXPECT_LT((r.postures[0].translation - truth.translation).norm(), 0.03);
}

TEST(Sscape, JointFitOfSeveralPosturesGivesOneShape) {
  const ProxyData& d = proxy_data();
  const SscapeModel& m = d.model;
  const Vertices body = aligned_to_model(m, d.meshes[9]);
  std::vector<Mesh> frames;
  std::vector<LandmarkPositions> lms;
  for (int v = 0; v < 3; ++v) {
    const Vertices V = pose_body(m, body, test_posture(v));
    frames.push_back(as_mesh(V, d.first.F));
    lms.push_back(landmarks_of(m, V));
  }
  const SscapeFitResult r = fit_sscape(m, frames, lms);
  std::printf("joint fit of 3 postures: %s\n", r.summary().c_str());
  ASSERT_EQ(r.postures.size(), 3u);
  ASSERT_EQ(r.posed.size(), 3u);
  EXPECT_EQ(r.coefficients.size(), m.num_components());
  RiggedTemplate t = m.rigged;
  t.V = r.body_standard;
  t.skeleton = r.skeleton;
  for (int v = 0; v < 3; ++v) {
    // Every frame is the one body posed: the shared shape explains all of them.
    EXPECT_LT((pose_template(t, r.postures[size_t(v)]) - r.posed[size_t(v)]).cwiseAbs().maxCoeff(),
              1e-12);
    const double err = mean_vertex_error(r.posed[size_t(v)], frames[size_t(v)].V);
    std::printf("  frame %d: mean vertex error %.2f mm\n", v, 1000 * err);
    EXPECT_LT(err, 0.005);
  }
  const double body_err = mean_vertex_error(aligned_to_model(m, r.body_standard), body);
  std::printf("  standard body %.2f mm\n", 1000 * body_err);
  EXPECT_LT(body_err, 0.015);  // see RecoversAPosedTrainingSubject
}

}  // namespace
}  // namespace bodyshape
