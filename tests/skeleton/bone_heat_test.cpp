#include "bodyshape/skeleton/bone_heat.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>

#include "bodyshape/core/error.h"
#include "bodyshape/fit/skinning_eval.h"
#include "bodyshape/mesh/primitives.h"
#include "bodyshape/mesh/topology.h"
#include "bodyshape/synth/population.h"
#include "bodyshape/synth/subject.h"
#include "makehuman_fixture.h"
#include "test_util.h"

namespace bodyshape {
namespace {

using testing::dense;

// Rows sum to 1, entries in [0, 1], no entry below the drop threshold.
void expect_partition_of_unity(const SkinWeights& W, double min_weight) {
  const Eigen::MatrixXd D = dense(W);
  EXPECT_LT((D.rowwise().sum().array() - 1.0).abs().maxCoeff(), 1e-12);
  EXPECT_GE(D.minCoeff(), 0.0);
  EXPECT_LE(D.maxCoeff(), 1.0 + 1e-15);
  for (int k = 0; k < W.outerSize(); ++k)
    for (SkinWeights::InnerIterator it(W, k); it; ++it) EXPECT_GE(it.value(), min_weight * 0.999);
}

// Dirichlet energy Σ_b ∫|∇w_b|² of piecewise-linear weights: per triangle ½ Σ cot θ_k (w_i − w_j)²
// over the edges (i, j) opposite the angles θ_k (independent of the implementation's matrix).
double dirichlet_energy(const Vertices& V, const Faces& F, const Eigen::MatrixXd& W) {
  double e = 0;
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    for (int k = 0; k < 3; ++k) {
      const int o = F(f, k), i = F(f, (k + 1) % 3), j = F(f, (k + 2) % 3);
      const Eigen::Vector3d a = V.row(i) - V.row(o), b = V.row(j) - V.row(o);
      const double cot = a.dot(b) / a.cross(b).norm();
      e += 0.5 * cot * (W.row(i) - W.row(j)).squaredNorm();
    }
  }
  return e;
}

// Per vertex the bone whose segment is nearest (brute force), one-hot.
Eigen::MatrixXd hard_nearest_bone(const Vertices& V, const Skeleton& s) {
  Eigen::MatrixXd P = Eigen::MatrixXd::Zero(V.rows(), kNumBones);
  for (Eigen::Index i = 0; i < V.rows(); ++i) {
    double best = 1e300;
    int arg = 0;
    for (int b = 0; b < kNumBones; ++b) {
      const Eigen::Vector3d a = s.joints.row(kBoneFrom[size_t(b)]),
                            c = s.joints.row(kBoneTo[size_t(b)]), x = V.row(i);
      const double len2 = (c - a).squaredNorm();
      const double t = len2 > 0 ? std::clamp((x - a).dot(c - a) / len2, 0.0, 1.0) : 0.0;
      const double d = (a + t * (c - a) - x).norm();
      if (d < best) best = d, arg = b;
    }
    P(i, arg) = 1;
  }
  return P;
}

Eigen::VectorXi dominant_bone(const SkinWeights& W) {
  const Eigen::MatrixXd D = dense(W);
  Eigen::VectorXi arg(D.rows());
  for (Eigen::Index i = 0; i < D.rows(); ++i) D.row(i).maxCoeff(&arg(i));
  return arg;
}

// A skeleton with every joint at `far` except those given.
Skeleton far_skeleton(const Eigen::Vector3d& far) {
  Skeleton s;
  s.joints.rowwise() = far.transpose();
  return s;
}

// Cylinder of radius 0.1 along y over [0, 2] with an upper arm over y ∈ [1, 2.5] and a forearm
// over [−0.5, 1] (the "elbow" at the middle ring; both bones stick out of the caps so that no
// vertex is nearest to a bone end). The mesh is invariant under the half turn about the x axis
// through (0, 1, 0) (y → 2 − y, z → −z; the quad diagonals map onto each other), which swaps the
// two bones, so w_upperarm(v) = w_forearm(σ v) exactly; far from the elbow the heat equation
// decays like exp(−√c |y − 1| / r), so there a vertex belongs to its own bone alone.
TEST(BoneHeat, CylinderWithTwoBoneChainIsSymmetricAboutTheJoint) {
  const Mesh m = cylinder(0.1, 0.1, 2.0, 24, 40);
  Skeleton s = far_skeleton(Eigen::Vector3d(0, 10, 0));
  s.joints.row(joint::kShoulderL) = Eigen::RowVector3d(0, 2.5, 0);
  s.joints.row(joint::kElbowL) = Eigen::RowVector3d(0, 1, 0);
  s.joints.row(joint::kHandL) = Eigen::RowVector3d(0, -0.5, 0);
  const BoneHeatResult r = bone_heat_weights(m.V, m.F, s);
  std::printf("%s\n", r.summary().c_str());
  expect_partition_of_unity(r.weights, 1e-3);
  const Eigen::MatrixXd W = dense(r.weights);
  const Eigen::VectorXd up = W.col(bone::kUpperarmL), fore = W.col(bone::kForearmL);
  // Only the two bones get weight (the clavicle runs from y = 2.5 upwards, outside the body).
  EXPECT_LT((up + fore - Eigen::VectorXd::Ones(W.rows())).cwiseAbs().maxCoeff(), 1e-12);
  double asym = 0, far_min = 1, elbow_dev = 0;
  for (Eigen::Index i = 0; i < m.V.rows(); ++i) {
    const Eigen::RowVector3d x = m.V.row(i);
    const Eigen::RowVector3d mirrored(x.x(), 2.0 - x.y(), -x.z());
    Eigen::Index j = 0;
    EXPECT_LT((m.V.rowwise() - mirrored).rowwise().norm().minCoeff(&j), 1e-9);
    asym = std::max(asym, std::abs(up(i) - fore(j)));
    if (x.y() > 1.5) far_min = std::min(far_min, up(i));
    if (x.y() < 0.5) far_min = std::min(far_min, fore(i));
    if (std::abs(x.y() - 1.0) < 1e-9) elbow_dev = std::max(elbow_dev, std::abs(up(i) - 0.5));
  }
  std::printf(
      "cylinder: asymmetry %.2e, min own weight 5 radii from the joint %.5f, max |w - "
      "0.5| on the joint ring %.2e\n",
      asym, far_min, elbow_dev);
  EXPECT_LT(asym, 1e-6);
  EXPECT_GT(far_min, 0.99);
  EXPECT_LT(elbow_dev, 1e-6);
  // Along one generator line the upper-arm weight rises monotonically through the joint. Not
  // on the last rings: the nearest bone of a cap rim vertex lies in the cap plane (not behind
  // the surface), so its nearest *visible* bone is the other one, seen through the inside
  // (paper's rule), which pulls the rim slightly towards it.
  for (int ring = 5; ring <= 35; ++ring) EXPECT_GE(up(ring * 24), up((ring - 1) * 24) - 1e-12);
  EXPECT_GT(up(21 * 24) - up(19 * 24), 0.1);  // and it is a transition, not a step of nothing
  // With Pinocchio's rule (only the nearest bone, if visible) the rims get no heat and the
  // profile is monotone from cap to cap.
  BoneHeatOptions pinocchio;
  pinocchio.nearest_only = true;
  const BoneHeatResult rp = bone_heat_weights(m.V, m.F, s, pinocchio);
  EXPECT_EQ(rp.invisible_vertices, 2 * 24);
  const Eigen::VectorXd upp = dense(rp.weights).col(bone::kUpperarmL);
  for (int ring = 1; ring <= 40; ++ring) EXPECT_GE(upp(ring * 24), upp((ring - 1) * 24) - 1e-12);
}

// A thin slab with one bone inside (forearm_l) and one bone just above it, outside
// (forearm_r, 5 cm over the top face). The outside bone is the nearest bone of the vertices
// under it on both faces, but from the top face the segment to it leaves the body (normal
// test) and from the bottom face it crosses the slab (ray test): with visibility it gets no
// weight anywhere; without, it owns those vertices.
TEST(BoneHeat, VisibilityKeepsBonesOutsideTheSurfaceAway) {
  const Mesh slab = box(Eigen::Vector3d(-0.5, 0, -0.5), Eigen::Vector3d(0.5, 0.05, 0.5), 12);
  Skeleton s = far_skeleton(Eigen::Vector3d(0.3, 10, 0));
  s.joints.row(joint::kElbowL) = Eigen::RowVector3d(-0.45, 0.025, -0.45);
  s.joints.row(joint::kHandL) = Eigen::RowVector3d(-0.35, 0.025, -0.45);
  s.joints.row(joint::kElbowR) = Eigen::RowVector3d(0.2, 0.1, 0);
  s.joints.row(joint::kHandR) = Eigen::RowVector3d(0.4, 0.1, 0);
  const BoneHeatResult on = bone_heat_weights(slab.V, slab.F, s);
  std::printf("%s\n", on.summary().c_str());
  expect_partition_of_unity(on.weights, 1e-3);
  const Eigen::MatrixXd W = dense(on.weights);
  EXPECT_EQ(W.col(bone::kForearmR).maxCoeff(), 0.0);
  EXPECT_EQ(W.col(bone::kUpperarmR).maxCoeff(), 0.0);
  // Every vertex of a convex body sees a bone inside it: no false occlusion.
  EXPECT_EQ(on.invisible_vertices, 0);
  EXPECT_EQ(on.fallback_vertices, 0);

  BoneHeatOptions off;
  off.visibility = false;
  const Eigen::MatrixXd Woff = dense(bone_heat_weights(slab.V, slab.F, s, off).weights);
  int top = 0, bottom = 0;
  for (Eigen::Index i = 0; i < slab.V.rows(); ++i) {
    const Eigen::RowVector3d x = slab.V.row(i);
    if (x.x() > 0.25 && x.x() < 0.35 && std::abs(x.z()) < 0.05) {
      EXPECT_GT(Woff(i, bone::kForearmR), 0.5) << "vertex " << i;
      (x.y() > 0.01 ? top : bottom) += 1;
    }
  }
  EXPECT_GT(top, 0);
  EXPECT_GT(bottom, 0);
}

TEST(BoneHeat, TiedBonesShareTheVertexEqually) {
  // Every joint at the centre of a box: all 17 bones are that point, every vertex is equally
  // near to all of them, so each bone gets exactly 1/17 everywhere.
  const Mesh b = box(Eigen::Vector3d(-0.1, -0.1, -0.1), Eigen::Vector3d(0.1, 0.1, 0.1), 4);
  const Skeleton s = far_skeleton(Eigen::Vector3d(0, 0, 0));
  const Eigen::MatrixXd W = dense(bone_heat_weights(b.V, b.F, s).weights);
  EXPECT_LT((W.array() - 1.0 / kNumBones).abs().maxCoeff(), 1e-9);
  BoneHeatOptions no_ties;
  no_ties.tie_tolerance = 0;  // exact ties still count
  const Eigen::MatrixXd W0 = dense(bone_heat_weights(b.V, b.F, s, no_ties).weights);
  EXPECT_LT((W0 - W).cwiseAbs().maxCoeff(), 1e-9);
}

TEST(BoneHeat, RejectsBadInput) {
  const Mesh m = cylinder(0.1, 0.1, 2.0, 8, 4);
  Skeleton s = far_skeleton(Eigen::Vector3d(0, 1, 0));
  EXPECT_THROW(bone_heat_weights(Vertices(0, 3), m.F, s), InvalidInput);
  EXPECT_THROW(bone_heat_weights(m.V, Faces(0, 3), s), InvalidInput);
  Faces bad = m.F;
  bad(3, 1) = static_cast<int>(m.V.rows());
  EXPECT_THROW(bone_heat_weights(m.V, bad, s), InvalidInput);
  bad = m.F;
  bad(3, 1) = bad(3, 0);
  EXPECT_THROW(bone_heat_weights(m.V, bad, s), InvalidInput);
  Vertices V = m.V;
  V(2, 1) = std::nan("");
  EXPECT_THROW(bone_heat_weights(V, m.F, s), InvalidInput);
  V = m.V;
  V.row(m.F(0, 1)) = V.row(m.F(0, 0));  // collapses face 0 to a segment
  EXPECT_THROW(bone_heat_weights(V, m.F, s), InvalidInput);
  Skeleton inf = s;
  inf.joints(3, 0) = std::numeric_limits<double>::infinity();
  EXPECT_THROW(bone_heat_weights(m.V, m.F, inf), InvalidInput);
  BoneHeatOptions o;
  o.heat_constant = 0;
  EXPECT_THROW(bone_heat_weights(m.V, m.F, s, o), InvalidInput);
  o = {};
  o.min_weight = 1;
  EXPECT_THROW(bone_heat_weights(m.V, m.F, s, o), InvalidInput);
  o = {};
  o.tie_tolerance = -1;
  EXPECT_THROW(bone_heat_weights(m.V, m.F, s, o), InvalidInput);
}

// The MakeHuman body at full resolution (13380 vertices): weights are a smooth partition of
// unity whose dominant bone is mostly the asset weights' (collapsed to 17 bones, DESIGN §3).
TEST(BoneHeat, MakeHumanBodyAgreesWithTheAssetWeights) {
  const auto& d = testing::makehuman_data();
  const Vertices V = d.V.topRows(testing::kBodyVertices);
  const BoneHeatResult r = bone_heat_weights(V, d.body_faces, d.skeleton);
  std::printf("%s\n", r.summary().c_str());
  expect_partition_of_unity(r.weights, 1e-3);
  EXPECT_EQ(r.fallback_vertices, 0);

  const SkinWeights asset = d.weights17.topRows(testing::kBodyVertices);
  const Eigen::VectorXi a = dominant_bone(asset), h = dominant_bone(r.weights);
  const double agree =
      static_cast<double>((a.array() == h.array()).count()) / static_cast<double>(V.rows());
  std::array<int, kNumBones> per_bone{}, per_bone_agree{};
  for (Eigen::Index i = 0; i < V.rows(); ++i) {
    ++per_bone[size_t(a(i))];
    if (a(i) == h(i)) ++per_bone_agree[size_t(a(i))];
  }
  std::printf("dominant bone agreement with the asset weights: %.1f %%\n", 100 * agree);
  for (int b = 0; b < kNumBones; ++b)
    std::printf("  %-11s %5d asset-dominant vertices, %5.1f %% agree\n",
                std::string(kBoneNames[size_t(b)]).c_str(), per_bone[size_t(b)],
                per_bone[size_t(b)] ? 100.0 * per_bone_agree[size_t(b)] / per_bone[size_t(b)] : 0);
  EXPECT_GT(agree, 0.75);

  // Smoothness: far less Dirichlet energy than the hard nearest-bone assignment, and no big
  // jump across any edge.
  const Eigen::MatrixXd W = dense(r.weights);
  const double e_heat = dirichlet_energy(V, d.body_faces, W);
  const double e_hard = dirichlet_energy(V, d.body_faces, hard_nearest_bone(V, d.skeleton));
  const auto E = edges(d.body_faces);
  double max_jump = 0;
  for (Eigen::Index e = 0; e < E.rows(); ++e)
    max_jump = std::max(max_jump, (W.row(E(e, 0)) - W.row(E(e, 1))).cwiseAbs().maxCoeff());
  std::printf(
      "Dirichlet energy: bone heat %.1f, hard nearest bone %.1f (ratio %.3f); max weight "
      "jump across an edge %.3f\n",
      e_heat, e_hard, e_heat / e_hard, max_jump);
  EXPECT_LT(e_heat, 0.25 * e_hard);
  EXPECT_LT(max_jump, 0.5);
}

// Held-out comparison: subjects posed with the full 163-bone MakeHuman skeleton (how all
// synthetic data is made), fitted with the 17-bone LBS of the same subject's template carrying
// either the collapsed asset weights or bone heat weights (one entry per BoneHeatOptions
// variant). The bone heat weights never see the posed bodies.
struct HeldOut {
  SkinningFitError asset;
  std::vector<SkinningFitError> heat;
};

double agreement(const SkinWeights& a, const SkinWeights& b) {
  return static_cast<double>((dominant_bone(a).array() == dominant_bone(b).array()).count()) /
         static_cast<double>(a.rows());
}

HeldOut held_out_comparison(const std::string& resolution, int subjects, int poses,
                            std::uint64_t seed, const std::vector<BoneHeatOptions>& variants) {
  const BodyFactory factory(testing::makehuman_dir());
  const auto people = sample_population(subjects, seed, factory.model());
  std::mt19937_64 rng(seed);
  HeldOut out;
  out.heat.resize(variants.size());
  auto add = [&](SkinningFitError& sum, const SkinningFitError& e) {
    sum.mean += e.mean / subjects, sum.p95 += e.p95 / subjects, sum.meshes += e.meshes;
  };
  for (int s = 0; s < subjects; ++s) {
    const Subject subject = make_subject(factory, people[size_t(s)]);
    RiggedTemplate t = subject_template(factory, subject, resolution);
    std::vector<Vertices> posed;
    for (int k = 0; k < poses; ++k) {
      const PosedSubject p =
          pose_subject(factory, subject, random_pose(factory, subject, rng).pose);
      if (resolution == "full") {
        posed.push_back(body_of(factory, p.V).V);
      } else {
        const ProxyFit& fit = factory.proxy(factory.proxy_path(resolution.substr(6)));
        posed.push_back(posed_proxy(factory, fit, subject, p).V);
      }
    }
    const SkinningFitError a = skinning_fit_error(t, posed);
    add(out.asset, a);
    std::printf("subject %d (%s, %lld vertices): asset weights mean %.2f mm p95 %.2f mm\n", s,
                resolution.c_str(), static_cast<long long>(t.V.rows()), a.mean * 1e3, a.p95 * 1e3);
    const SkinWeights asset = t.weights;
    for (size_t v = 0; v < variants.size(); ++v) {
      const BoneHeatResult bh = bone_heat_weights(t.V, t.F, t.skeleton, variants[v]);
      RiggedTemplate th = t;
      th.weights = bh.weights;
      const SkinningFitError h = skinning_fit_error(th, posed);
      add(out.heat[v], h);
      std::printf(
          "  bone heat variant %zu (%.2f s, %d invisible, %.1f %% dominant-bone "
          "agreement): mean %.2f mm p95 %.2f mm\n",
          v, bh.seconds, bh.invisible_vertices, 100 * agreement(asset, bh.weights), h.mean * 1e3,
          h.p95 * 1e3);
    }
  }
  std::printf(
      "held out (%s, %d subjects x %d random postures): asset weights mean %.2f mm "
      "(p95 %.2f)\n",
      resolution.c_str(), subjects, poses, out.asset.mean * 1e3, out.asset.p95 * 1e3);
  for (size_t v = 0; v < variants.size(); ++v)
    std::printf(
        "  bone heat variant %zu (c %.1f, visibility %d, nearest_only %d): mean %.2f mm "
        "(p95 %.2f)\n",
        v, variants[v].heat_constant, int(variants[v].visibility), int(variants[v].nearest_only),
        out.heat[v].mean * 1e3, out.heat[v].p95 * 1e3);
  return out;
}

TEST(BoneHeat, HeldOutPosedBodiesFitWithBothWeights) {
  const HeldOut r = held_out_comparison("proxy:female1605", 2, 2, 7, {BoneHeatOptions{}});
  EXPECT_EQ(r.asset.meshes, 4);
  EXPECT_TRUE(std::isfinite(r.asset.mean) && std::isfinite(r.heat[0].mean));
  // Both models explain MakeHuman's own posing to within a few centimetres on average (the
  // 17-bone LBS cannot reproduce the 163-bone rig exactly, so neither is zero).
  EXPECT_GT(r.asset.mean, 0);
  EXPECT_LT(r.heat[0].mean, 0.03);
  EXPECT_LT(r.heat[0].p95, 0.08);
}

std::vector<BoneHeatOptions> variants_to_compare() {
  std::vector<BoneHeatOptions> v(6);
  v[1].nearest_only = true;  // Pinocchio's rule
  v[2].heat_constant = 3;    // Pinocchio's area normalisation (one-ring area)
  v[3].nearest_only = true, v[3].heat_constant = 3;  // Pinocchio as coded
  v[4].visibility = false;
  v[5].heat_constant = 10;  // sharper still
  return v;
}

// Full resolution and more subjects, and the option variants: run by hand,
//   build/bodyshape_tests --gtest_also_run_disabled_tests \
//     --gtest_filter='BoneHeat.DISABLED_HeldOutComparison*'
TEST(BoneHeat, DISABLED_HeldOutComparisonAtFullResolution) {
  std::vector<BoneHeatOptions> v(3);
  v[1].heat_constant = 3, v[2].heat_constant = 10;
  const HeldOut r = held_out_comparison("full", 3, 2, 11, v);
  EXPECT_TRUE(std::isfinite(r.asset.mean));
}

TEST(BoneHeat, DISABLED_HeldOutComparisonAtProxyResolution) {
  const HeldOut r = held_out_comparison("proxy:female1605", 4, 3, 11, variants_to_compare());
  EXPECT_TRUE(std::isfinite(r.asset.mean));
}

}  // namespace
}  // namespace bodyshape
