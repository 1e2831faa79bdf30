#include "bodyshape/landmarks/landmark_model.h"
#include "bodyshape/landmarks/landmark_prediction.h"
#include "bodyshape/mesh/simplify.h"
#include "bodyshape/mesh/subdivision.h"
#include "bodyshape/synth/scan_set.h"

#include <gtest/gtest.h>

#include <numbers>
#include <random>

#include "bodyshape/core/error.h"
#include "bodyshape/geodesic/canonical_form.h"
#include "bodyshape/geodesic/disk_area.h"
#include "bodyshape/geodesic/fast_marching.h"
#include "bodyshape/mesh/primitives.h"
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

// A hand-made landmark model on a sphere for the inference checks: node Gaussians around the
// descriptors of random vertices, edge Gaussians around the aligned canonical-form features of
// the previous landmarks' vertices, broad enough that the potentials compete.
struct SphereCase {
  Mesh mesh = icosphere(0.3, 3);
  LandmarkModel model;
  LandmarkPositions previous;
  std::array<int, kNumLandmarks> previous_vertex{};
};

SphereCase sphere_case(const LandmarkPredictionOptions& po) {
  SphereCase c;
  std::mt19937_64 rng(5);
  // A bumpy sphere: the icosphere's symmetries would make descriptors tie exactly.
  std::uniform_real_distribution<double> bump(0.97, 1.03);
  for (Eigen::Index v = 0; v < c.mesh.V.rows(); ++v) c.mesh.V.row(v) *= bump(rng);
  std::uniform_int_distribution<int> vertex(0, int(c.mesh.V.rows()) - 1);
  std::normal_distribution<double> noise(0, 1);
  c.model.radii = Eigen::Vector3d(0.03, 0.06, 0.09);
  for (int k = 0; k < kNumLandmarks; ++k) {
    c.previous_vertex[size_t(k)] = vertex(rng);
    c.previous.row(k) = c.mesh.V.row(c.previous_vertex[size_t(k)]);
  }
  const FastMarching fm(c.mesh.V, c.mesh.F);
  CanonicalFormOptions co;
  co.num_landmarks = po.canonical_landmarks;
  co.seed = po.seed;
  const CanonicalFormResult cf = canonical_form(fm, co);
  for (int k = 0; k < kNumLandmarks; ++k)
    c.model.reference.row(k) = cf.V.row(c.previous_vertex[size_t(k)]);
  const auto gaussian = [](const Eigen::VectorXd& mean, double sd) {
    Gaussian g;
    g.mean = mean;
    g.covariance = Eigen::MatrixXd::Identity(mean.size(), mean.size()) * sd * sd;
    g.precision = g.covariance.inverse();
    g.log_det = std::log(g.covariance.determinant());
    return g;
  };
  for (int k = 0; k < kNumLandmarks; ++k) {
    const std::vector<int> v = {vertex(rng)};
    c.model.node[size_t(k)] =
        gaussian(disk_area_descriptors(fm, v, c.model.radii).row(0).transpose(), 0.01);
  }
  for (int e = 0; e < kNumLandmarks - 1; ++e) {
    Eigen::Vector4d f = edge_feature(c.model.reference, e);
    f(0) *= 1 + 0.2 * noise(rng);
    c.model.edge[size_t(e)] = gaussian(f, 0.05);
  }
  return c;
}

// Prediction options with the given potential weights, label count and no subdivision.
LandmarkPredictionOptions prediction_options(double node, double edge, double sigma, int labels) {
  LandmarkPredictionOptions po;
  po.node_weight = node;
  po.edge_weight = edge;
  po.motion_sigma = sigma;
  po.labels = labels;
  po.descriptor_max_edge = 0;
  return po;
}

// The `labels` vertices nearest to p, nearest first (the label set of §5.1, brute force).
std::vector<int> nearest_vertices(const Mesh& m, const Eigen::RowVector3d& p, int labels) {
  std::vector<std::pair<double, int>> d;
  for (int v = 0; v < m.V.rows(); ++v) d.push_back({(m.V.row(v) - p).squaredNorm(), v});
  std::sort(d.begin(), d.end());
  std::vector<int> out;
  for (int i = 0; i < labels; ++i) out.push_back(d[size_t(i)].second);
  return out;
}

TEST(LandmarkPrediction, MaxProductIsTheExactJointMaximum) {
  // Paper §5.1: exact max-product on the tree. With 3 labels per landmark the 3^14 joint
  // labellings are enumerated; the prediction must be the best one, with its log potential.
  LandmarkPredictionOptions po = prediction_options(1, 1, 0.02, 3);  // all three terms
  po.canonical_landmarks = 30;
  const SphereCase c = sphere_case(po);
  const LandmarkPredictionResult r = predict_landmarks(c.model, c.mesh, c.previous, po);

  const FastMarching fm(c.mesh.V, c.mesh.F);
  CanonicalFormOptions co;
  co.num_landmarks = po.canonical_landmarks;
  co.seed = po.seed;
  const CanonicalFormResult cf = canonical_form(fm, co);
  LandmarkPositions prev_canon;
  for (int k = 0; k < kNumLandmarks; ++k)
    prev_canon.row(k) = cf.V.row(c.previous_vertex[size_t(k)]);
  const Eigen::Affine3d T = align_landmarks(prev_canon, c.model.reference, true);
  std::array<std::vector<int>, kNumLandmarks> labels;
  std::array<std::array<double, 3>, kNumLandmarks> node{};  // log node potential + prior
  std::array<std::array<Eigen::Vector3d, 3>, kNumLandmarks> canon{};
  for (int k = 0; k < kNumLandmarks; ++k) {
    labels[size_t(k)] = nearest_vertices(c.mesh, c.previous.row(k), 3);
    const Eigen::MatrixXd D = disk_area_descriptors(fm, labels[size_t(k)], c.model.radii);
    for (int i = 0; i < 3; ++i) {
      const int v = labels[size_t(k)][size_t(i)];
      node[size_t(k)][size_t(i)] = c.model.node[size_t(k)].log_density(D.row(i).transpose()) -
                                   0.5 * (c.mesh.V.row(v) - c.previous.row(k)).squaredNorm() /
                                       (po.motion_sigma * po.motion_sigma);
      canon[size_t(k)][size_t(i)] = T * cf.V.row(v).transpose();
    }
  }
  // Edge log potentials of every (parent label, child label) pair.
  std::array<std::array<std::array<double, 3>, 3>, kNumLandmarks - 1> edge{};
  for (int e = 0; e < kNumLandmarks - 1; ++e) {
    const auto [a, b] = kLandmarkTree[size_t(e)];
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) {
        const Eigen::Vector3d d = canon[size_t(b)][size_t(j)] - canon[size_t(a)][size_t(i)];
        Eigen::VectorXd f(4);
        f << d.norm(), d / d.norm();
        edge[size_t(e)][size_t(i)][size_t(j)] = c.model.edge[size_t(e)].log_density(f);
      }
  }
  double best = -std::numeric_limits<double>::infinity();
  std::array<int, kNumLandmarks> arg{}, x{};
  for (int code = 0; code < 4782969; ++code) {  // 3^14
    int rest = code;
    for (int k = 0; k < kNumLandmarks; ++k, rest /= 3) x[size_t(k)] = rest % 3;
    double sum = 0;
    for (int k = 0; k < kNumLandmarks; ++k) sum += node[size_t(k)][size_t(x[size_t(k)])];
    for (int e = 0; e < kNumLandmarks - 1; ++e) {
      const auto [a, b] = kLandmarkTree[size_t(e)];
      sum += edge[size_t(e)][size_t(x[size_t(a)])][size_t(x[size_t(b)])];
    }
    if (sum > best) {
      best = sum;
      arg = x;
    }
  }
  EXPECT_NEAR(r.log_potential, best, 1e-9 * std::abs(best));
  for (int k = 0; k < kNumLandmarks; ++k)
    EXPECT_EQ(r.vertex[size_t(k)], labels[size_t(k)][size_t(arg[size_t(k)])])
        << kLandmarkNames[size_t(k)];
}

// The sphere case with the points the landmarks are predicted from moved off the surface by 1 cm
// Gaussian noise.
SphereCase moved_sphere_case(const LandmarkPredictionOptions& po, std::uint64_t seed) {
  SphereCase c = sphere_case(po);
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> n(0, 0.01);
  for (int k = 0; k < kNumLandmarks; ++k)
    c.previous.row(k) += Eigen::RowVector3d(n(rng), n(rng), n(rng));
  return c;
}

TEST(LandmarkPrediction, MotionPriorAloneSnapsToTheNearestVertex) {
  // With both potentials weighted 0, only the motion prior is left: every landmark goes to the
  // vertex nearest to the point it is predicted from (brute force), whatever the sigma.
  LandmarkPredictionOptions po = prediction_options(0, 0, 0.05, 50);
  const SphereCase c = moved_sphere_case(po, 9);
  const LandmarkPredictionResult r = predict_landmarks(c.model, c.mesh, c.previous, po);
  for (int k = 0; k < kNumLandmarks; ++k)
    EXPECT_EQ(r.vertex[size_t(k)], nearest_vertices(c.mesh, c.previous.row(k), 1)[0])
        << kLandmarkNames[size_t(k)];
  EXPECT_EQ(r.descriptor_seconds, 0);  // no descriptors computed
  po.motion_sigma = -1;
  EXPECT_THROW(predict_landmarks(c.model, c.mesh, c.previous, po), InvalidInput);
}

TEST(LandmarkPrediction, ALargeFrameIsDecimatedAndTheLandmarksStayItsVertices) {
  // A frame over max_frame_vertices is predicted on its decimation (mesh/simplify.h): with the
  // motion prior alone every landmark goes to the decimated frame's vertex nearest to its
  // centre (brute force), reported as the vertex of the frame it is.
  LandmarkPredictionOptions po = prediction_options(0, 0, 0.05, 20);
  po.max_frame_vertices = 200;
  const SphereCase c = moved_sphere_case(po, 11);
  const LandmarkPredictionResult r = predict_landmarks(c.model, c.mesh, c.previous, po);
  const SimplifyResult d = simplify(c.mesh, po.max_frame_vertices);
  ASSERT_LE(d.mesh.V.rows(), 200);
  for (int k = 0; k < kNumLandmarks; ++k) {
    const int nearest = nearest_vertices(d.mesh, c.previous.row(k), 1)[0];
    EXPECT_EQ(r.vertex[size_t(k)], d.source_vertex(nearest)) << kLandmarkNames[size_t(k)];
    EXPECT_EQ(r.landmarks.row(k), c.mesh.V.row(r.vertex[size_t(k)])) << kLandmarkNames[size_t(k)];
  }
  // Under the limit the frame is used as it is.
  po.max_frame_vertices = int(c.mesh.V.rows());
  const LandmarkPredictionResult whole = predict_landmarks(c.model, c.mesh, c.previous, po);
  for (int k = 0; k < kNumLandmarks; ++k)
    EXPECT_EQ(whole.vertex[size_t(k)], nearest_vertices(c.mesh, c.previous.row(k), 1)[0]);
  po.max_frame_vertices = 50;
  EXPECT_THROW(predict_landmarks(c.model, c.mesh, c.previous, po), InvalidInput);
}

TEST(LandmarkPrediction, NodePotentialsAloneTakeEachLabelSetsBest) {
  // Edges weighted 0 and no prior: the landmarks are independent, each the label of highest
  // node potential (brute force over its label set).
  const LandmarkPredictionOptions po = prediction_options(1, 0, 0, 40);
  const SphereCase c = sphere_case(po);
  const LandmarkPredictionResult r = predict_landmarks(c.model, c.mesh, c.previous, po);
  const FastMarching fm(c.mesh.V, c.mesh.F);
  for (int k = 0; k < kNumLandmarks; ++k) {
    const std::vector<int> l = nearest_vertices(c.mesh, c.previous.row(k), po.labels);
    const Eigen::MatrixXd D = disk_area_descriptors(fm, l, c.model.radii);
    int best = 0;
    for (int i = 1; i < po.labels; ++i)
      if (c.model.node[size_t(k)].log_density(D.row(i).transpose()) >
          c.model.node[size_t(k)].log_density(D.row(best).transpose()))
        best = i;
    EXPECT_EQ(r.vertex[size_t(k)], l[size_t(best)]) << kLandmarkNames[size_t(k)];
  }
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
      po.use_paper_potentials();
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
