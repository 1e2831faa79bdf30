#include "bodyshape/skeleton/posture_sampling.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>

#include "bodyshape/core/error.h"

namespace bodyshape {

namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

bool is_right(int b) {
  return b == bone::kClavicleR || b == bone::kUpperarmR || b == bone::kForearmR ||
         b == bone::kHipR || b == bone::kThighR || b == bone::kShinR || b == bone::kFootR;
}

bool sideways_bone(int b) {
  return b == bone::kClavicleL || b == bone::kClavicleR || b == bone::kHipL || b == bone::kHipR;
}

double wrap(double a) {
  while (a > std::numbers::pi) a -= 2 * std::numbers::pi;
  while (a <= -std::numbers::pi) a += 2 * std::numbers::pi;
  return a;
}

}  // namespace

std::array<JointLimit, kNumBones> default_joint_limits() {
  std::array<JointLimit, kNumBones> L{};
  auto set = [&](std::initializer_list<int> bones, JointLimit l) {
    for (int b : bones) L[static_cast<size_t>(b)] = l;
  };
  set({bone::kLowerBack}, {{0, 0}, {0, 0}, {0, 0}});
  set({bone::kUpperBack}, {{-10, 25}, {-15, 15}, {-10, 10}});
  set({bone::kHead}, {{-20, 30}, {-40, 40}, {-20, 20}});
  set({bone::kClavicleL, bone::kClavicleR}, {{-10, 30}, {-5, 5}, {-15, 15}});
  set({bone::kUpperarmL, bone::kUpperarmR}, {{-100, 40}, {-45, 45}, {-80, 40}});
  set({bone::kForearmL, bone::kForearmR}, {{-145, 0}, {-45, 45}, {-5, 5}});
  set({bone::kHipL, bone::kHipR}, {{-5, 5}, {-5, 5}, {-5, 5}});
  set({bone::kThighL, bone::kThighR}, {{-110, 20}, {-30, 30}, {-45, 25}});
  set({bone::kShinL, bone::kShinR}, {{0, 140}, {-10, 10}, {-2, 2}});
  set({bone::kFootL, bone::kFootR}, {{-20, 50}, {-20, 20}, {-15, 15}});
  return L;
}

std::array<Eigen::Matrix3d, kNumBones> joint_frames(const Skeleton& skeleton) {
  std::array<Eigen::Matrix3d, kNumBones> F;
  const Eigen::Matrix3d M = Eigen::Vector3d(-1, 1, 1).asDiagonal();
  for (int b = 0; b < kNumBones; ++b) {
    Eigen::Vector3d d =
        (skeleton.joints.row(kBoneTo[b]) - skeleton.joints.row(kBoneFrom[b])).transpose();
    if (d.norm() == 0)
      throw InvalidInput("joint_frames: bone " + std::string(kBoneNames[b]) + " has zero length");
    d.normalize();
    const bool right = is_right(b);
    if (right) d = M * d;  // construct on the mirrored (left) bone
    const Eigen::Vector3d ref =
        sideways_bone(b) ? Eigen::Vector3d::UnitZ() : Eigen::Vector3d::UnitX();
    Eigen::Vector3d e1 = ref - ref.dot(d) * d;
    if (e1.norm() < 1e-6) e1 = d.unitOrthogonal();
    e1.normalize();
    const Eigen::Vector3d e3 = e1.cross(d);
    F[b].col(0) = e1;
    F[b].col(1) = d;
    F[b].col(2) = e3;
    if (right) F[b] = M * F[b];  // mirror image: improper, mirrors the rotations it builds
  }
  return F;
}

Eigen::Matrix3d joint_rotation(const Eigen::Matrix3d& frame, const Eigen::Vector3d& a) {
  const Eigen::Matrix3d local = (Eigen::AngleAxisd(a(0) * kDeg, Eigen::Vector3d::UnitX()) *
                                 Eigen::AngleAxisd(a(2) * kDeg, Eigen::Vector3d::UnitZ()) *
                                 Eigen::AngleAxisd(a(1) * kDeg, Eigen::Vector3d::UnitY()))
                                    .toRotationMatrix();
  return frame * local * frame.transpose();
}

Eigen::Vector3d joint_angles(const Eigen::Matrix3d& frame, const Eigen::Matrix3d& R) {
  const Eigen::Matrix3d local = frame.transpose() * R * frame;
  // Eigen gives R = Rx(e0)·Rz(e1)·Ry(e2) with e0 ∈ [0, π]; the other Tait–Bryan solution is
  // (e0 + π, π − e1, e2 + π). Take the one with |e1| ≤ π/2.
  Eigen::Vector3d e = local.eulerAngles(0, 2, 1);
  if (std::abs(wrap(e(1))) > std::numbers::pi / 2) {
    e = Eigen::Vector3d(e(0) + std::numbers::pi, std::numbers::pi - e(1), e(2) + std::numbers::pi);
  }
  for (int i = 0; i < 3; ++i) e(i) = wrap(e(i));
  return Eigen::Vector3d(e(0), e(2), e(1)) / kDeg;  // (flex, twist, abduct)
}

Posture sample_posture(const Skeleton& skeleton, std::mt19937_64& rng,
                       const PostureSamplingOptions& options) {
  if (!(options.range_fraction >= 0) || !std::isfinite(options.range_fraction)) {
    throw InvalidInput("sample_posture: range_fraction must be finite and >= 0");
  }
  const auto F = joint_frames(skeleton);
  // Draw from doubles with a fixed recipe (not std::uniform_real_distribution, whose output
  // is implementation-defined) so a seed gives the same postures on every platform.
  auto uniform = [&](double lo, double hi) {
    const double u = static_cast<double>(rng() >> 11) * 0x1.0p-53;
    return lo + (hi - lo) * u;
  };
  const double f = options.range_fraction;
  Posture p;
  const double yaw = uniform(-options.root_yaw_deg, options.root_yaw_deg) * kDeg;
  p.root_rotation = Eigen::Vector3d(0, yaw, 0);
  for (int b = 1; b < kNumBones; ++b) {
    const JointLimit& l = options.limits[static_cast<size_t>(b)];
    const Eigen::Vector3d a(uniform(f * l.flex[0], f * l.flex[1]),
                            uniform(f * l.twist[0], f * l.twist[1]),
                            uniform(f * l.abduct[0], f * l.abduct[1]));
    p.rotation[b] = matrix_to_axis_angle(joint_rotation(F[b], a));
  }
  return p;
}

LimitExcess limit_excess(const Eigen::Matrix3d& frame, const JointLimit& limit,
                         const Eigen::Vector3d& r, bool jacobian) {
  const std::array<double, 2>* range[3] = {&limit.flex, &limit.twist, &limit.abduct};
  const auto excess = [&](const Eigen::Vector3d& rv) {
    const Eigen::Vector3d a = joint_angles(frame, axis_angle_to_matrix(rv));
    Eigen::Vector3d e;
    for (int i = 0; i < 3; ++i)
      e(i) = (std::max(0.0, a(i) - (*range[i])[1]) - std::max(0.0, (*range[i])[0] - a(i))) * kDeg;
    return e;
  };
  LimitExcess out;
  out.excess = excess(r);
  if (!jacobian || out.excess.isZero()) return out;
  constexpr double h = 1e-6;  // radians
  for (int k = 0; k < 3; ++k) {
    Eigen::Vector3d rp = r, rm = r;
    rp(k) += h;
    rm(k) -= h;
    out.jacobian.col(k) = (excess(rp) - excess(rm)) / (2 * h);
  }
  return out;
}

bool within_limits(const Skeleton& skeleton, const Posture& posture,
                   const std::array<JointLimit, kNumBones>& limits, double tol) {
  const auto F = joint_frames(skeleton);
  for (int b = 1; b < kNumBones; ++b) {
    const Eigen::Vector3d a = joint_angles(F[b], axis_angle_to_matrix(posture.rotation[b]));
    const JointLimit& l = limits[static_cast<size_t>(b)];
    const std::array<double, 2>* r[3] = {&l.flex, &l.twist, &l.abduct};
    for (int i = 0; i < 3; ++i) {
      if (a(i) < (*r[i])[0] - tol || a(i) > (*r[i])[1] + tol) return false;
    }
  }
  return true;
}

double winding_number(const Vertices& V, const Faces& F, const Eigen::Vector3d& p) {
  // Van Oosterom & Strackee: tan(Ω/2) = a·(b×c) / (|a||b||c| + (a·b)|c| + (b·c)|a| + (c·a)|b|).
  double sum = 0;
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    const Eigen::Vector3d a = V.row(F(f, 0)).transpose() - p;
    const Eigen::Vector3d b = V.row(F(f, 1)).transpose() - p;
    const Eigen::Vector3d c = V.row(F(f, 2)).transpose() - p;
    const double la = a.norm(), lb = b.norm(), lc = c.norm();
    const double num = a.dot(b.cross(c));
    const double den = la * lb * lc + a.dot(b) * lc + b.dot(c) * la + c.dot(a) * lb;
    sum += 2.0 * std::atan2(num, den);
  }
  return sum / (4.0 * std::numbers::pi);
}

namespace {

bool torso_bone(int b) {
  return b == bone::kLowerBack || b == bone::kUpperBack || b == bone::kHead || b == bone::kHipL ||
         b == bone::kHipR;
}
bool limb_bone(int b) {
  return b == bone::kUpperarmL || b == bone::kForearmL || b == bone::kUpperarmR ||
         b == bone::kForearmR || b == bone::kThighL || b == bone::kShinL || b == bone::kFootL ||
         b == bone::kThighR || b == bone::kShinR || b == bone::kFootR;
}

// Winding numbers of the points `idx` of P w.r.t. the triangles T over P, T sorted into
// spatial clusters [begin[c], begin[c + 1]). A cluster far from the point (distance > 3 × its
// radius) contributes its dipole term Ω ≈ N·(c − p)/|c − p|³ (N its area vector, c its area
// centroid; the "fast winding number" of Barill et al. 2018, first order); near clusters are
// summed exactly. Points outside the bounding box of T (+1 mm) are outside: 0.
std::vector<double> winding_numbers(const Vertices& P, const Faces& T,
                                    const std::vector<int>& begin, const std::vector<int>& idx) {
  const int nc = static_cast<int>(begin.size()) - 1;
  std::vector<Eigen::Vector3d> N(static_cast<size_t>(nc)), C(static_cast<size_t>(nc));
  std::vector<double> radius(static_cast<size_t>(nc), 0.0);
  Eigen::RowVector3d lo = Eigen::RowVector3d::Constant(1e300), hi = -lo;
  for (int c = 0; c < nc; ++c) {
    Eigen::Vector3d n = Eigen::Vector3d::Zero(), centroid = Eigen::Vector3d::Zero();
    double area = 0;
    for (int f = begin[c]; f < begin[c + 1]; ++f) {
      const Eigen::Vector3d a = P.row(T(f, 0)).transpose(), b = P.row(T(f, 1)).transpose(),
                            d = P.row(T(f, 2)).transpose();
      const Eigen::Vector3d cr = 0.5 * (b - a).cross(d - a);
      n += cr;
      area += cr.norm();
      centroid += cr.norm() * (a + b + d) / 3.0;
      for (int k = 0; k < 3; ++k) {
        lo = lo.cwiseMin(P.row(T(f, k)));
        hi = hi.cwiseMax(P.row(T(f, k)));
      }
    }
    centroid = area > 0 ? Eigen::Vector3d(centroid / area)
                        : Eigen::Vector3d(P.row(T(begin[c], 0)).transpose());
    double r = 0;
    for (int f = begin[c]; f < begin[c + 1]; ++f) {
      for (int k = 0; k < 3; ++k) r = std::max(r, (P.row(T(f, k)).transpose() - centroid).norm());
    }
    N[c] = n;
    C[c] = centroid;
    radius[c] = r;
  }
  lo.array() -= 1e-3;
  hi.array() += 1e-3;
  std::vector<double> w(idx.size(), 0.0);
  const auto n = static_cast<long>(idx.size());
#pragma omp parallel for schedule(dynamic, 16) if (n > 256)
  for (long i = 0; i < n; ++i) {
    const Eigen::Vector3d q = P.row(idx[static_cast<size_t>(i)]).transpose();
    if ((q.transpose().array() < lo.array()).any() || (q.transpose().array() > hi.array()).any())
      continue;
    double omega = 0;
    for (int c = 0; c < nc; ++c) {
      const Eigen::Vector3d d = C[c] - q;
      const double dist = d.norm();
      if (dist > 3.0 * radius[c]) {
        omega += N[c].dot(d) / (dist * dist * dist);
        continue;
      }
      for (int f = begin[c]; f < begin[c + 1]; ++f) {
        const Eigen::Vector3d a = P.row(T(f, 0)).transpose() - q;
        const Eigen::Vector3d b = P.row(T(f, 1)).transpose() - q;
        const Eigen::Vector3d e = P.row(T(f, 2)).transpose() - q;
        const double la = a.norm(), lb = b.norm(), le = e.norm();
        omega += 2.0 * std::atan2(a.dot(b.cross(e)),
                                  la * lb * le + a.dot(b) * le + b.dot(e) * la + e.dot(a) * lb);
      }
    }
    w[static_cast<size_t>(i)] = omega / (4.0 * std::numbers::pi);
  }
  return w;
}

}  // namespace

TorsoPenetrationCheck::TorsoPenetrationCheck(const Vertices& rest, const Faces& faces,
                                             const SkinWeights& weights,
                                             const PenetrationOptions& options)
    : options_(options) {
  if (weights.rows() != rest.rows() || weights.cols() != kNumBones) {
    throw InvalidInput("TorsoPenetrationCheck: need #V × 17 weights for the rest vertices");
  }
  if (options.max_samples <= 0)
    throw InvalidInput("TorsoPenetrationCheck: max_samples must be > 0");
  const Eigen::Index n = rest.rows();
  const std::vector<int> dominant = dominant_bones(weights);
  std::vector<double> torso_weight(static_cast<size_t>(n), 0.0);
  for (Eigen::Index r = 0; r < n; ++r)
    for (SkinWeights::InnerIterator it(weights, r); it; ++it)
      if (torso_bone(static_cast<int>(it.col())))
        torso_weight[static_cast<size_t>(r)] += it.value();
  std::vector<int> keep;
  std::vector<char> used(static_cast<size_t>(n), 0);
  for (Eigen::Index f = 0; f < faces.rows(); ++f) {
    bool torso = true;
    for (int k = 0; k < 3; ++k) {
      const int v = faces(f, k);
      if (v < 0 || v >= n) throw InvalidInput("TorsoPenetrationCheck: face index out of range");
      used[static_cast<size_t>(v)] = 1;
      torso = torso && torso_bone(dominant[static_cast<size_t>(v)]);
    }
    if (torso) keep.push_back(static_cast<int>(f));
  }
  // Sort the torso faces into clusters: cells of a 6 cm grid over the rest face centroids.
  const double cell = 0.06;
  std::vector<std::pair<std::array<long, 3>, int>> keyed;
  for (int f : keep) {
    const Eigen::RowVector3d c =
        (rest.row(faces(f, 0)) + rest.row(faces(f, 1)) + rest.row(faces(f, 2))) / 3.0;
    keyed.push_back(
        {{static_cast<long>(std::floor(c.x() / cell)), static_cast<long>(std::floor(c.y() / cell)),
          static_cast<long>(std::floor(c.z() / cell))},
         f});
  }
  std::sort(keyed.begin(), keyed.end());
  torso_.resize(static_cast<Eigen::Index>(keyed.size()), 3);
  for (size_t i = 0; i < keyed.size(); ++i) {
    torso_.row(static_cast<Eigen::Index>(i)) = faces.row(keyed[i].second);
    if (i == 0 || keyed[i].first != keyed[i - 1].first)
      cluster_begin_.push_back(static_cast<int>(i));
  }
  cluster_begin_.push_back(static_cast<int>(keyed.size()));

  std::vector<int> candidates;
  for (Eigen::Index v = 0; v < n; ++v) {
    if (used[static_cast<size_t>(v)] && limb_bone(dominant[static_cast<size_t>(v)]) &&
        torso_weight[static_cast<size_t>(v)] < 0.05) {
      candidates.push_back(static_cast<int>(v));
    }
  }
  // Stride to twice the budget, keep those clearly outside the rest torso, stride to budget.
  auto stride = [](const std::vector<int>& in, size_t budget) {
    if (in.size() <= budget) return in;
    std::vector<int> out;
    for (size_t i = 0; i < budget; ++i) out.push_back(in[i * in.size() / budget]);
    return out;
  };
  candidates = stride(candidates, 2 * static_cast<size_t>(options.max_samples));
  const std::vector<double> w = winding_numbers(rest, torso_, cluster_begin_, candidates);
  std::vector<int> outside;
  for (size_t i = 0; i < candidates.size(); ++i) {
    if (w[i] < 0.1) outside.push_back(candidates[i]);
  }
  samples_ = stride(outside, static_cast<size_t>(options.max_samples));
}

std::vector<double> TorsoPenetrationCheck::sample_winding_numbers(const Vertices& posed) const {
  return winding_numbers(posed, torso_, cluster_begin_, samples_);
}

int TorsoPenetrationCheck::count_inside(const Vertices& posed) const {
  const std::vector<double> w = sample_winding_numbers(posed);
  return static_cast<int>(
      std::count_if(w.begin(), w.end(), [&](double x) { return x > options_.threshold; }));
}

PostureSampleResult sample_posture_without_penetration(
    const Skeleton& skeleton, const TorsoPenetrationCheck& check,
    const std::function<Vertices(const Posture&)>& pose, std::mt19937_64& rng,
    const PostureSamplingOptions& options, int max_attempts) {
  PostureSampleResult r;
  for (r.attempts = 1; r.attempts <= max_attempts; ++r.attempts) {
    r.posture = sample_posture(skeleton, rng, options);
    if (!check.penetrates(pose(r.posture))) {
      r.accepted = true;
      return r;
    }
  }
  r.attempts = max_attempts;
  return r;
}

}  // namespace bodyshape
