#include "bodyshape/fit/unpose.h"

#include <Eigen/Geometry>
#include <Eigen/SparseCore>
#include <algorithm>
#include <array>
#include <cmath>
#include <numeric>
#include <sstream>

#include "bodyshape/core/error.h"
#include "bodyshape/fit/posture_fit.h"
#include "bodyshape/skeleton/joint_regressor.h"

namespace bodyshape {

namespace {

// The largest turn of a bone's orientation (radians) between the template's fit and the
// subject's that fit_subject_rig accepts as making up for proportions.
constexpr double kMaxBoneTurn = 1.0;

}  // namespace

Vertices unskin_at_size(const RiggedTemplate& rig, const Posture& posture, const Vertices& posed) {
  const Eigen::RowVector3d hips = rig.skeleton.joints.row(joint::kHips);
  const Vertices U = unskin_vertices(posed, rig.weights, bone_transforms(rig.skeleton, posture));
  return ((U.rowwise() - hips) * posture.scale).rowwise() + hips;
}

UnposeResult unpose(const Vertices& posed, const RiggedTemplate& t) {
  if (posed.rows() != t.V.rows()) {
    throw InvalidInput("unpose: the body has " + std::to_string(posed.rows()) +
                       " vertices, the template topology " + std::to_string(t.V.rows()));
  }
  if (!posed.allFinite()) throw InvalidInput("unpose: non-finite vertex positions");
  // Posture: closed-form start from the landmarks, then all vertices with known correspondence.
  const Posture init = initial_posture_from_landmarks(t, landmark_positions(posed, [&] {
                                                        TemplateLandmarks l;
                                                        l.num_vertices =
                                                            static_cast<int>(t.V.rows());
                                                        l.vertex = t.landmark_vertex;
                                                        return l;
                                                      }()));
  std::vector<int> all(static_cast<size_t>(t.V.rows()));
  std::iota(all.begin(), all.end(), 0);
  const PostureFitResult fit = fit_posture_to_points(t, all, posed, init);
  const BoneTransforms B = bone_transforms(t.skeleton, fit.posture);
  UnposeResult r;
  r.V = unskin_vertices(posed, t.weights, B);
  // The root's uniform scale fitted the template's size to the body's: undo it, so the un-posed
  // body keeps its own size (x = hips + s (x̂ − hips)).
  const Eigen::RowVector3d hips = t.skeleton.joints.row(0);
  r.V = ((r.V.rowwise() - hips) * fit.posture.scale).rowwise() + hips;
  r.fit_rms = std::sqrt(fit.final_energy / static_cast<double>(posed.rows()));
  std::ostringstream s;
  s << "un-posed with the 17-bone skinning: posture fitted by least squares over " << posed.rows()
    << " corresponding vertices (" << fit.summary() << "), RMS " << r.fit_rms * 1000 << " mm";
  r.summary = s.str();
  return r;
}

SubjectRig fit_subject_rig(const RiggedTemplate& t, const JointRegressor& regressor,
                           const std::vector<Vertices>& posed, const std::vector<Posture>& postures,
                           const std::vector<double>& weights) {
  if (posed.empty() || posed.size() != postures.size() ||
      (!weights.empty() && weights.size() != posed.size()))
    throw InvalidInput("fit_subject_rig: " + std::to_string(posed.size()) + " bodies, " +
                       std::to_string(postures.size()) + " postures and " +
                       std::to_string(weights.size()) + " weights");
  for (const Vertices& V : posed)
    if (V.rows() != t.V.rows() || !V.allFinite())
      throw InvalidInput("fit_subject_rig: a body is not a finite mesh in the template topology");
  const auto weight = [&](size_t k) { return weights.empty() ? 1.0 : weights[k]; };
  double wsum = 0;
  for (size_t k = 0; k < posed.size(); ++k) wsum += weight(k);
  if (!(wsum > 0)) throw InvalidInput("fit_subject_rig: the weights are all zero");

  // The posed joints of every body, and its bone lengths (posture invariant): the median over
  // the bodies, as the regressor, trained on standard-posture bodies, can be far off on a
  // strongly bent one.
  std::vector<Skeleton> joints;
  for (const Vertices& V : posed) joints.push_back(regressor.apply(V));
  std::array<double, kNumBones> length{};
  for (int b = 0; b < kNumBones; ++b) {
    std::vector<double> l;
    for (const Skeleton& J : joints)
      l.push_back((J.joints.row(kBoneTo[b]) - J.joints.row(kBoneFrom[b])).norm());
    std::nth_element(l.begin(), l.begin() + std::ptrdiff_t(l.size() / 2), l.end());
    length[size_t(b)] = l[l.size() / 2];
  }
  // The rest skeleton: the template's bone directions (the standard posture) with the subject's
  // lengths, from the template's hips. Bones are ordered parents first.
  Skeleton rest;
  rest.joints.row(joint::kHips) = t.skeleton.joints.row(joint::kHips);
  for (int b = 0; b < kNumBones; ++b) {
    const Eigen::RowVector3d d =
        t.skeleton.joints.row(kBoneTo[b]) - t.skeleton.joints.row(kBoneFrom[b]);
    rest.joints.row(kBoneTo[b]) =
        rest.joints.row(kBoneFrom[b]) + length[size_t(b)] * d.normalized();
  }
  // The skeleton as a rig of its joints: each joint moves rigidly with the bone it heads (or,
  // for an end joint, ends), so a posture fitted to the posed joints is the subject's own.
  RiggedTemplate joint_rig;
  joint_rig.V = rest.joints;
  joint_rig.F = Faces(1, 3);
  joint_rig.F << 0, 1, 2;
  joint_rig.skeleton = rest;
  std::vector<Eigen::Triplet<double>> one_hot;
  for (int j = 0; j < kNumJoints; ++j) {
    int bone = 0;
    for (int b = kNumBones - 1; b >= 0; --b)
      if (kBoneTo[b] == j) bone = b;
    for (int b = kNumBones - 1; b >= 0; --b)
      if (kBoneFrom[b] == j) bone = b;
    one_hot.emplace_back(j, bone, 1.0);
  }
  joint_rig.weights.resize(kNumJoints, kNumBones);
  joint_rig.weights.setFromTriplets(one_hot.begin(), one_hot.end());
  std::vector<int> all(static_cast<size_t>(kNumJoints));
  std::iota(all.begin(), all.end(), 0);
  std::vector<double> joint_weight(static_cast<size_t>(kNumJoints), 1.0);
  joint_weight[joint::kFootL] = joint_weight[joint::kFootR] = 0;

  SubjectRig s{t, {}};
  s.rig.skeleton = rest;
  s.rig.V = Vertices::Zero(t.V.rows(), 3);
  const auto unskinned = [&](size_t k, const Posture& p) {
    return unskin_at_size(s.rig, p, posed[k]);
  };
  std::vector<bool> trusted(posed.size(), true);
  double trusted_weight = 0;
  for (size_t k = 0; k < posed.size(); ++k) {
    // From the template's posture at the subject's size (the twists about the bones, which the
    // joints do not see, stay the template fit's).
    Posture p = postures[k];
    p.scale = 1;
    const Vertices target = joints[k].joints;
    p = fit_posture_to_points(joint_rig, all, target, p, {}, joint_weight).posture;
    // The feet keep the template fit's orientation: a foot bone is too short for its regressed
    // ends to give its direction (millimetres of error are degrees, and centimetres at the toes),
    // while the foot's shape, which the template fit matched, varies little between people.
    const BoneTransforms given = bone_transforms(t.skeleton, postures[k]);
    BoneTransforms mine = bone_transforms(rest, p);
    for (int b : {bone::kFootL, bone::kFootR}) {
      const Eigen::Matrix3d parent = mine[size_t(kBoneParent[b])].linear() / p.scale;
      const Eigen::Matrix3d global = given[size_t(b)].linear() / postures[k].scale;
      p.rotation[size_t(b)] = matrix_to_axis_angle(parent.transpose() * global);
    }
    // The template fit's bones are off by the proportions only (a few tenths of a radian); a
    // bone turned further from it means regressed joints that do not belong to this posture.
    mine = bone_transforms(rest, p);
    for (int b = 0; b < kNumBones; ++b) {
      const Eigen::Matrix3d d = (given[size_t(b)].linear() / postures[k].scale).transpose() *
                                (mine[size_t(b)].linear() / p.scale);
      if (Eigen::AngleAxisd(d).angle() > kMaxBoneTurn) trusted[k] = false;
    }
    s.postures.push_back(p);
    if (!trusted[k]) continue;
    s.rig.V += weight(k) * unskinned(k, p);
    trusted_weight += weight(k);
  }
  // No body trusted: the template's rig, as given.
  if (!(trusted_weight > 0)) return SubjectRig{t, postures};
  s.rig.V /= trusted_weight;
  // An untrusted body's posture: fitted to all its vertices on the rig the trusted ones built.
  std::vector<int> vertices(static_cast<size_t>(t.V.rows()));
  std::iota(vertices.begin(), vertices.end(), 0);
  for (size_t k = 0; k < posed.size(); ++k) {
    if (trusted[k]) continue;
    Posture p = postures[k];
    p.scale = 1;
    s.postures[k] = fit_posture_to_points(s.rig, vertices, posed[k], p).posture;
  }
  return s;
}

}  // namespace bodyshape
