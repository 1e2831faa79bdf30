// Tests of the PCA shape space (paper §4.2) and of the restriction-step operations (paper §5.4).
#include "bodyshape/shape_space/shape_space.h"

#include <gtest/gtest.h>

#include <Eigen/SVD>
#include <algorithm>
#include <cstdio>
#include <random>

#include "bodyshape/core/error.h"
#include "bodyshape/shape_space/reconstruction.h"
#include "shape_space/synthetic_shapes.h"

namespace bodyshape {
namespace {

Eigen::MatrixXd random_features(int k, int nv, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> N(0, 1);
  Eigen::MatrixXd X(k, 3 * nv + 1);
  // Correlated data of decaying variance, plus a scale column with its own spread.
  Eigen::MatrixXd basis(6, 3 * nv + 1);
  for (Eigen::Index i = 0; i < basis.size(); ++i) basis.data()[i] = N(rng);
  for (int r = 0; r < k; ++r) {
    Eigen::RowVectorXd x = Eigen::RowVectorXd::Zero(3 * nv + 1);
    for (int b = 0; b < 6; ++b) x += (1.0 / (1 + b)) * N(rng) * basis.row(b);
    for (int c = 0; c < 3 * nv; ++c) x(c) = 1e-3 * (x(c) + 0.05 * N(rng));
    x(3 * nv) = 0.5 + 0.05 * x(3 * nv);
    X.row(r) = x;
  }
  return X;
}

TEST(ShapeSpace, PcaMatchesThinSvdOfTheWeightedData) {
  const Eigen::MatrixXd X = random_features(15, 20, 5);
  ShapeSpaceOptions opt;
  opt.variance_kept = 0.9;
  const ShapeSpace S = train_shape_space(X, opt);
  // Brute force: SVD of the centred, weighted data matrix.
  Eigen::MatrixXd Y = X;
  Y.col(Y.cols() - 1) *= S.scale_weight;
  const Eigen::RowVectorXd mu = Y.colwise().mean();
  Y.rowwise() -= mu;
  EXPECT_LT((S.mean.transpose() - mu).cwiseAbs().maxCoeff(), 1e-15);
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(Y, Eigen::ComputeThinV);
  const Eigen::VectorXd var = svd.singularValues().array().square() / (X.rows() - 1);
  ASSERT_GE(S.num_components(), 1);
  // Fewest components reaching 90 %.
  const double total = var.sum();
  EXPECT_NEAR(S.total_variance, total, 1e-12 * total);
  EXPECT_GE(S.explained_variance(), 0.9);
  EXPECT_LT(var.head(S.num_components() - 1).sum() / total, 0.9);
  for (Eigen::Index c = 0; c < S.num_components(); ++c) {
    EXPECT_NEAR(S.variances(c), var(c), 1e-10 * var(0));
    // Same direction up to sign.
    EXPECT_NEAR(std::abs(S.components.col(c).dot(svd.matrixV().col(c))), 1.0, 1e-8);
  }
  const Eigen::MatrixXd I = S.components.transpose() * S.components;
  EXPECT_LT((I - Eigen::MatrixXd::Identity(I.rows(), I.cols())).cwiseAbs().maxCoeff(), 1e-12);
  // The projections of the training data have the component variances.
  Eigen::VectorXd sq = Eigen::VectorXd::Zero(S.num_components());
  for (Eigen::Index r = 0; r < X.rows(); ++r)
    sq += S.project(Eigen::VectorXd(X.row(r).transpose())).array().square().matrix();
  EXPECT_LT(((sq / (X.rows() - 1)) - S.variances).cwiseAbs().maxCoeff(), 1e-10 * var(0));
}

TEST(ShapeSpace, AutomaticScaleWeightGivesScaleTheMeanCoordinateVariance) {
  const Eigen::MatrixXd X = random_features(12, 10, 6);
  const ShapeSpace S = train_shape_space(X);
  const Eigen::Index d = X.cols();
  const Eigen::MatrixXd C = X.rowwise() - X.colwise().mean();
  const double var_s = C.col(d - 1).squaredNorm() / (X.rows() - 1);
  const double mean_var = C.leftCols(d - 1).squaredNorm() / (X.rows() - 1) / (d - 1);
  EXPECT_NEAR(S.scale_weight * S.scale_weight * var_s, mean_var, 1e-12 * mean_var);
  ShapeSpaceOptions fixed;
  fixed.scale_weight = 2.5;
  EXPECT_EQ(train_shape_space(X, fixed).scale_weight, 2.5);
}

TEST(ShapeSpace, AllVarianceRoundTripsTrainingMeshesExactly) {
  const Eigen::MatrixXd X = random_features(10, 8, 7);
  ShapeSpaceOptions opt;
  opt.variance_kept = 1.0;
  const ShapeSpace S = train_shape_space(X, opt);
  EXPECT_EQ(S.num_components(), 9);  // k − 1 after centring
  for (Eigen::Index r = 0; r < X.rows(); ++r) {
    const Eigen::VectorXd x = X.row(r).transpose();
    const Eigen::VectorXd back = S.reconstruct(S.project(x));
    EXPECT_LT((back - x).cwiseAbs().maxCoeff(), 1e-12) << r;
  }
  opt.max_components = 3;
  EXPECT_EQ(train_shape_space(X, opt).num_components(), 3);
}

TEST(ShapeSpace, BoundMovesOutsidePointsOntoTheEllipsoidAlongTheRay) {
  const Eigen::Vector3d var(4.0, 1.0, 0.25);
  const Eigen::Vector3d inside(1.0, 1.0, 0.5);  // 0.25 + 1 + 1 = 2.25 ≤ 9
  bool moved = true;
  EXPECT_EQ(bound_to_ellipsoid(inside, var, 9.0, &moved), inside);
  EXPECT_FALSE(moved);
  const Eigen::Vector3d outside(6.0, 2.0, 1.0);  // 9 + 4 + 4 = 17
  EXPECT_NEAR(mahalanobis_squared(outside, var), 17.0, 1e-14);
  const Eigen::Vector3d b = bound_to_ellipsoid(outside, var, 9.0, &moved);
  EXPECT_TRUE(moved);
  EXPECT_NEAR(mahalanobis_squared(b, var), 9.0, 1e-12);               // on the ellipsoid
  EXPECT_NEAR(b.normalized().dot(outside.normalized()), 1.0, 1e-15);  // on the ray, same side
  EXPECT_NEAR(b.norm(), outside.norm() * 3 / std::sqrt(17.0), 1e-12);
  // The bound is an option: √3 standard deviations (the paper's (3Σ)⁻¹ formula) moves `inside`.
  EXPECT_NEAR(mahalanobis_squared(bound_to_ellipsoid(inside, var, 3.0), var), 2.25, 1e-14);
  EXPECT_NEAR(mahalanobis_squared(bound_to_ellipsoid(outside, var, 3.0), var), 3.0, 1e-12);
  EXPECT_THROW(bound_to_ellipsoid(outside, var, 0.0), InvalidInput);
  EXPECT_THROW(mahalanobis_squared(Eigen::Vector2d(1, 1), var), InvalidInput);
}

TEST(ShapeSpace, MahalanobisBoundHoldsTheThreeSigmaMassInEveryDimension) {
  const double p = std::erf(3 / std::sqrt(2.0));  // P(|x| ≤ 3σ) in one dimension
  EXPECT_NEAR(mahalanobis_bound(3, 1), 9.0, 1e-9);
  EXPECT_NEAR(mahalanobis_bound(2, 1), 4.0, 1e-9);
  EXPECT_NEAR(mahalanobis_bound(3, 2), -2 * std::log(1 - p), 1e-9);  // χ²₂ is exponential
  // Monte Carlo: the fraction of standard normal points of 12 dimensions inside the bound.
  std::mt19937_64 rng(5);
  std::normal_distribution<double> N(0, 1);
  const double b = mahalanobis_bound(3, 12);
  const int n = 200000;
  int inside = 0;
  for (int i = 0; i < n; ++i) {
    double m2 = 0;
    for (int d = 0; d < 12; ++d) m2 += std::pow(N(rng), 2);
    inside += m2 <= b;
  }
  EXPECT_NEAR(double(inside) / n, p, 4 * std::sqrt(p * (1 - p) / n));
  EXPECT_GT(b, 12.0);  // above the mean zᵀΣ⁻¹z of the population
  RestrictionOptions o;
  EXPECT_DOUBLE_EQ(o.bound_for(12), b);
  o.bound = 9;
  EXPECT_DOUBLE_EQ(o.bound_for(12), 9.0);
  EXPECT_THROW(mahalanobis_bound(0, 3), InvalidInput);
  EXPECT_THROW(mahalanobis_bound(3, 0), InvalidInput);
}

TEST(ShapeSpace, WeightedMeanOfProjections) {
  const std::vector<Eigen::VectorXd> z{Eigen::Vector2d(1, 0), Eigen::Vector2d(0, 2),
                                       Eigen::Vector2d(3, 3)};
  EXPECT_LT((mean_of_projections(z) - Eigen::Vector2d(4.0 / 3, 5.0 / 3)).norm(), 1e-15);
  EXPECT_LT((mean_of_projections(z, {1, 0, 3}) - Eigen::Vector2d(2.5, 2.25)).norm(), 1e-15);
  EXPECT_THROW(mean_of_projections(z, {0, 0, 0}), InvalidInput);
  EXPECT_THROW(mean_of_projections(z, {1, -1, 1}), InvalidInput);
  EXPECT_THROW(mean_of_projections(z, {1, 1}), InvalidInput);
  EXPECT_THROW(mean_of_projections({}), InvalidInput);
}

TEST(ShapeSpace, BadInputIsRejected) {
  EXPECT_THROW(train_shape_space(Eigen::MatrixXd::Zero(1, 7)), InvalidInput);  // one mesh
  EXPECT_THROW(train_shape_space(Eigen::MatrixXd::Zero(3, 6)), InvalidInput);  // not 3n+1
  EXPECT_THROW(train_shape_space(Eigen::MatrixXd::Zero(3, 7)), InvalidInput);  // all equal
  Eigen::MatrixXd X = random_features(4, 2, 1);
  X(1, 2) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(train_shape_space(X), InvalidInput);
  ShapeSpaceOptions bad;
  bad.variance_kept = 0;
  EXPECT_THROW(train_shape_space(random_features(4, 2, 1), bad), InvalidInput);
  const ShapeSpace S = train_shape_space(random_features(4, 2, 1));
  EXPECT_THROW(S.project(Eigen::VectorXd::Zero(3)), InvalidInput);
  EXPECT_THROW(S.reconstruct(Eigen::VectorXd::Zero(S.num_components() + 1)), InvalidInput);
}

/// Mean within-subject over mean between-subject distance of the points, subject-major with
/// `per` points per subject.
double within_between_ratio(const std::vector<Eigen::VectorXd>& z, int per) {
  double win = 0, btw = 0;
  int nw = 0, nb = 0;
  for (std::size_t i = 0; i < z.size(); ++i)
    for (std::size_t j = i + 1; j < z.size(); ++j) {
      const double d = (z[i] - z[j]).norm();
      if (static_cast<int>(i) / per == static_cast<int>(j) / per) {
        win += d;
        ++nw;
      } else {
        btw += d;
        ++nb;
      }
    }
  return (win / nw) / (btw / nb);
}

TEST(ShapeSpace, PostureInvariance) {
  // 8 subjects × 5 postures (bends of ±0.8 rad over a 40 cm joint, random rigid motions).
  const int P = 5;
  const testing::LimbDatabase db = testing::limb_database(8, P, 0.8, 0.2, 11);
  const LaplaceTopology topo(db.templ.F, db.templ.V.rows());
  const ShapeSpace S = train_shape_space(db.meshes, db.scales, topo);
  std::vector<Eigen::VectorXd> z;
  for (std::size_t i = 0; i < db.meshes.size(); ++i)
    z.push_back(S.project(db.meshes[i], topo, db.scales[i]));
  const double laplace_ratio = within_between_ratio(z, P);

  // Plain PCA on vertex positions (rigidly aligned to the first mesh, 70 % of the variance).
  const Eigen::Index n = db.templ.V.rows();
  Eigen::MatrixXd X(static_cast<Eigen::Index>(db.meshes.size()), 3 * n);
  for (std::size_t i = 0; i < db.meshes.size(); ++i) {
    const Vertices& A = db.meshes[i];
    const Vertices& B = db.meshes[0];
    const Eigen::RowVector3d ca = A.colwise().mean(), cb = B.colwise().mean();
    const Eigen::MatrixX3d a = A.rowwise() - ca, b = B.rowwise() - cb;
    Eigen::JacobiSVD<Eigen::Matrix3d> svd(a.transpose() * b,
                                          Eigen::ComputeFullU | Eigen::ComputeFullV);
    Eigen::Matrix3d D = Eigen::Matrix3d::Identity();
    D(2, 2) = (svd.matrixV() * svd.matrixU().transpose()).determinant() < 0 ? -1 : 1;
    const Vertices al = a * (svd.matrixV() * D * svd.matrixU().transpose()).transpose();
    X.row(static_cast<Eigen::Index>(i)) = Eigen::Map<const Eigen::RowVectorXd>(al.data(), 3 * n);
  }
  X.rowwise() -= X.colwise().mean();
  Eigen::BDCSVD<Eigen::MatrixXd> svd(X, Eigen::ComputeThinV);
  const Eigen::VectorXd sv2 = svd.singularValues().array().square();
  Eigen::Index c = 0;
  for (double acc = 0; acc < 0.7 * sv2.sum();) acc += sv2(c++);
  std::vector<Eigen::VectorXd> zp;
  for (Eigen::Index i = 0; i < X.rows(); ++i)
    zp.push_back(svd.matrixV().leftCols(c).transpose() * X.row(i).transpose());
  const double position_ratio = within_between_ratio(zp, P);
  std::printf(
      "posture invariance: within/between distance ratio %.4f in the Laplace shape space "
      "(%ld components), %.3f with PCA on vertex positions (%ld components)\n",
      laplace_ratio, static_cast<long>(S.num_components()), position_ratio, static_cast<long>(c));
  EXPECT_LT(laplace_ratio, 0.1);
  EXPECT_GT(position_ratio, 0.8);
}

TEST(ShapeSpace, HeldOutErrorShrinksWithVarianceKept) {
  // Train on 10 subjects × 3 postures; a held-out subject (same family, new parameters) in a
  // bent posture is projected, reconstructed (ω, s) and the mesh rebuilt from itself by E_human.
  const testing::LimbDatabase db = testing::limb_database(10, 3, 0.6, 0.2, 21);
  const testing::LimbDatabase held = testing::limb_database(1, 3, 0.6, 0.2, 99);
  const LaplaceTopology topo(db.templ.F, db.templ.V.rows());
  const Vertices& truth = held.meshes[2];
  const Eigen::VectorXd x = feature_vector(laplace_coordinates(truth, topo), held.scales[2]);
  double prev_feature = std::numeric_limits<double>::infinity();
  std::vector<double> mesh_err;
  for (double kept : {0.5, 0.7, 0.9, 0.99}) {
    ShapeSpaceOptions opt;
    opt.variance_kept = kept;
    const ShapeSpace S = train_shape_space(db.meshes, db.scales, topo, opt);
    const Eigen::VectorXd back = S.reconstruct(S.project(x));
    const double feature_err =
        (back.head(x.size() - 1) - x.head(x.size() - 1)).norm() / x.head(x.size() - 1).norm();
    Vertices omega;
    double s = 0;
    split_feature_vector(back, omega, s);
    ReconstructionOptions ro;
    ro.max_iterations = 300;  // the error is the model's, not the optimiser's
    ro.target_scale = s;
    ro.average_geodesic_distance = testing::proxy_scale;
    const ReconstructionResult r = reconstruct_from_coordinates(truth, topo, omega, ro);
    const double err = testing::rigid_aligned_distances(r.V, truth).mean();
    std::printf(
        "variance kept %.2f: %ld components, relative ω error %.4f, scale error %.2f mm, "
        "mean vertex error %.2f mm (%s)\n",
        kept, static_cast<long>(S.num_components()), feature_err,
        1e3 * std::abs(s - held.scales[2]), 1e3 * err, r.message.c_str());
    EXPECT_LE(feature_err, prev_feature + 1e-12);
    prev_feature = feature_err;
    mesh_err.push_back(err);
  }
  EXPECT_LT(mesh_err.back(), 0.5 * mesh_err.front());
  EXPECT_LT(mesh_err.back(), 0.003);  // 3 mm on a 80 cm limb
}

TEST(ShapeSpace, RestrictionProjectsAveragesBoundsAndRescales) {
  // Paper §5.4 on a held-out subject in 3 postures, each frame "dressed" by a different smooth
  // bulge (what clothing does to T_i).
  const testing::LimbDatabase db = testing::limb_database(10, 3, 0.6, 0.2, 21);
  const testing::LimbDatabase held = testing::limb_database(1, 3, 0.6, 0.2, 77);
  const LaplaceTopology topo(db.templ.F, db.templ.V.rows());
  const ShapeSpace S = train_shape_space(db.meshes, db.scales, topo);
  std::vector<Vertices> frames = held.meshes;
  for (std::size_t i = 0; i < frames.size(); ++i) {
    const Eigen::RowVector3d c = frames[i].colwise().mean();
    for (Eigen::Index v = 0; v < frames[i].rows(); ++v) {
      const double z = db.templ.V(v, 2);  // template height −0.5..0.5
      const double bulge =
          0.1 * std::exp(-std::pow(z - 0.3 * (static_cast<double>(i) - 1), 2) / 0.01);
      frames[i].row(v) = c + (1 + bulge) * (frames[i].row(v) - c);
    }
  }
  RestrictionOptions opt;
  opt.confidence = {1.0, 2.0, 1.0};
  opt.reconstruction.max_iterations = 300;
  const RestrictionResult r = restrict_to_shape_space(S, topo, frames, testing::proxy_scale, opt);
  ASSERT_EQ(r.frames.size(), 3u);
  EXPECT_LT((r.mean - mean_of_projections(r.projections, opt.confidence)).norm(), 1e-15);
  EXPECT_LE(mahalanobis_squared(r.z, S.variances), opt.bound_for(S.num_components()) + 1e-9);
  double before = 0, after = 0;
  for (std::size_t i = 0; i < frames.size(); ++i) {
    EXPECT_NEAR(testing::proxy_scale(r.frames[i].V, topo.faces()), r.scale, 1e-9);
    before += (r.projections[i] - r.mean).norm();
    after += (S.project(r.frames[i].V, topo, r.scale) - r.z).norm();
  }
  std::printf(
      "restriction: mean distance of the frames' projections to z %.4g before, %.4g "
      "after (bounded: %d)\n",
      before / 3, after / 3, static_cast<int>(r.bounded));
  // Measured, not bounded: after 300 L-BFGS iterations on this coarse cylinder E_human is not at
  // its minimum and ω(z) is not exactly realisable, so the results' projections are not z.
  for (const ReconstructionResult& f : r.frames) EXPECT_LT(f.final_energy, f.initial_energy);
  // A tight bound moves the representative onto its ellipsoid.
  RestrictionOptions tight = opt;
  tight.bound = 1e-4;
  const RestrictionResult b = restrict_to_shape_space(S, topo, frames, testing::proxy_scale, tight);
  EXPECT_TRUE(b.bounded);
  EXPECT_NEAR(mahalanobis_squared(b.z, S.variances), 1e-4, 1e-12);
  EXPECT_THROW(restrict_to_shape_space(S, topo, {}, testing::proxy_scale), InvalidInput);
}

TEST(ShapeSpace, PostureOffsetsCarryTheFramesPostureThroughTheRestriction) {
  // A space of straight limbs only (every component kept) and one of its subjects in two bent
  // postures. Without offsets the bend is not in the space; with the frames' own offsets
  // (posed minus straight) the restriction returns the frames; with a template's (another
  // subject bent alike) it comes closer to them than without.
  const testing::LimbDatabase db = testing::limb_database(10, 1, 0.0, 0.2, 21);
  const LaplaceTopology topo(db.templ.F, db.templ.V.rows());
  ShapeSpaceOptions so;
  so.variance_kept = 1.0;
  const ShapeSpace S = train_shape_space(db.meshes, db.scales, topo, so);
  const testing::LimbSubject& s = db.subject[3];
  const Vertices straight = testing::limb_shape(db.templ.V, s.a, s.b, s.c, s.bump);
  const Vertices other = testing::limb_shape(db.templ.V, 0.06, 0.05, 0.8, 0.0);
  std::vector<Vertices> frames;
  RestrictionOptions own, templ, none;
  for (const double angle : {0.5, -0.4}) {
    frames.push_back(
        testing::rigid_motion(testing::bend(straight, angle, 0.2), {0, 1, 1}, angle, {0, 1, 0}));
    own.posture_offsets.push_back(posture_offsets(frames.back(), straight, 1.0, topo));
    templ.posture_offsets.push_back(
        posture_offsets(testing::bend(other, angle, 0.2), other, 1.0, topo));
  }
  for (RestrictionOptions* o : {&own, &templ, &none}) o->reconstruction.max_iterations = 300;
  const auto error = [&](const RestrictionOptions& o) {
    const RestrictionResult r = restrict_to_shape_space(S, topo, frames, testing::proxy_scale, o);
    double e = 0;
    for (size_t i = 0; i < frames.size(); ++i)
      e = std::max(e, testing::rigid_aligned_distances(r.frames[i].V, frames[i]).maxCoeff());
    return e;
  };
  const double e_own = error(own), e_templ = error(templ), e_none = error(none);
  std::printf("largest error to the frames: own offsets %.3f mm, template's %.3f, none %.3f\n",
              1e3 * e_own, 1e3 * e_templ, 1e3 * e_none);
  EXPECT_LT(e_own, 0.1 * e_none);
  EXPECT_LT(e_templ, e_none);
  // Every frame needs one offset of the topology's size.
  RestrictionOptions bad;
  bad.posture_offsets = {own.posture_offsets[0]};
  EXPECT_THROW(restrict_to_shape_space(S, topo, frames, testing::proxy_scale, bad), InvalidInput);
  bad.posture_offsets = {own.posture_offsets[0], Vertices::Zero(3, 3)};
  EXPECT_THROW(restrict_to_shape_space(S, topo, frames, testing::proxy_scale, bad), InvalidInput);
  EXPECT_THROW(posture_offsets(straight, straight, 0.0, topo), InvalidInput);
  // A rigid motion and a uniform scale change no coordinate beyond the scale.
  const Vertices moved = 1.2 * testing::rigid_motion(straight, {1, 0, 0}, 0.7, {1, 2, 3});
  EXPECT_LT(posture_offsets(moved, straight, 1.2, topo).cwiseAbs().maxCoeff(), 1e-12);
}

}  // namespace
}  // namespace bodyshape
