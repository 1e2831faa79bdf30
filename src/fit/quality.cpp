#include "bodyshape/fit/quality.h"

#include <algorithm>
#include <limits>
#include <numbers>
#include <sstream>

#include "bodyshape/core/error.h"
#include "bodyshape/fit/posture_fit.h"
#include "bodyshape/fit/scan_term.h"
#include "bodyshape/fit/unpose.h"
#include "bodyshape/measure/measurements.h"
#include "bodyshape/skeleton/skinning.h"

namespace bodyshape {

namespace {

constexpr int kSternum = 1, kCrotch = 3, kAcromionL = 4, kAcromionR = 5;

std::string mm(double metres) {
  std::ostringstream s;
  s.precision(3);
  s << metres * 1000 << " mm";
  return s.str();
}

}  // namespace

bool landmarks_mirrored(const LandmarkPositions& l, const ScanIndex& scan) {
  const Eigen::Vector3d across = (l.row(kAcromionL) - l.row(kAcromionR)).transpose();
  const Eigen::Vector3d up = (l.row(kSternum) - l.row(kCrotch)).transpose();
  const Eigen::Vector3d front = across.cross(up);
  // The outer normal there, averaged over the nearest scan vertices against scanner noise.
  std::vector<int> near;
  std::vector<double> d2;
  scan.k_nearest(l.row(kSternum).transpose(), 32, near, d2);
  Eigen::Vector3d n = Eigen::Vector3d::Zero();
  for (int j : near) n += scan.N().row(j).transpose();
  return front.dot(n) < 0;
}

std::vector<std::string> FitQuality::warnings() const {
  std::vector<std::string> w;
  if (shape_bounded)
    w.push_back(
        "the shape estimate lies outside 3 standard deviations of the shape space and "
        "was moved onto the bound: an unusual body, or clothes the fit took for body");
  if (spread_flag)
    w.push_back("the frames disagree on the " + spread_measurement + " by " +
                mm(measurement_spread) + " (un-skinned frame bodies)");
  if (outside_flag)
    w.push_back(std::to_string(static_cast<int>(outside_share * 100 + 0.5)) +
                " % of the body lies outside the scan of frame " + std::to_string(outside_frame) +
                " (clothes cannot make the body larger than the scan)");
  if (landmark_flag)
    w.push_back("the fitted landmarks of frame " + std::to_string(landmark_frame) + " are " +
                mm(landmark_distance) + " from the given or predicted ones on average");
  if (limit_flag)
    w.push_back("the posture of frame " + std::to_string(limit_frame) + " turns the " + limit_bone +
                " " + std::to_string(static_cast<int>(limit_excess + 0.5)) +
                "° beyond what a person's joint allows: the limb is likely twisted or folded "
                "the wrong way");
  for (int f : mirrored_frames)
    w.push_back("the given landmarks of frame " + std::to_string(f) +
                " look mirrored (left and right swapped): check the landmark file");
  return w;
}

nlohmann::json quality_json(const FitQuality& q, const QualityThresholds& th) {
  return {{"flags",
           {{"shape_bounded", q.shape_bounded},
            {"measurements_disagree", q.spread_flag},
            {"body_outside_scan", q.outside_flag},
            {"landmarks_far", q.landmark_flag},
            {"landmarks_mirrored", !q.mirrored_frames.empty()},
            {"posture_beyond_limits", q.limit_flag}}},
          {"values",
           {{"measurement_spread", q.measurement_spread},
            {"spread_measurement", q.spread_measurement},
            {"outside_share", q.outside_share},
            {"outside_frame", q.outside_frame},
            {"landmark_distance", q.landmark_distance},
            {"landmark_frame", q.landmark_frame},
            {"mirrored_frames", q.mirrored_frames},
            {"limit_excess_deg", q.limit_excess},
            {"limit_frame", q.limit_frame},
            {"limit_bone", q.limit_bone}}},
          {"thresholds",
           {{"measurement_spread", th.measurement_spread},
            {"outside_distance", th.outside_distance},
            {"outside_share", th.outside_share},
            {"landmark_distance", th.landmark_distance},
            {"limit_excess_deg", th.limit_excess}}},
          {"warnings", q.warnings()}};
}

FitQuality assess_fit(const Fitter& fitter, const FitRun& run, const std::vector<Mesh>& scans,
                      const QualityThresholds& th) {
  if (scans.size() != run.frames.size())
    throw InvalidInput("assess_fit: " + std::to_string(run.frames.size()) + " frames but " +
                       std::to_string(scans.size()) + " scans");
  const Model& model = fitter.model();
  FitQuality q;
  q.shape_bounded = run.shape.bounded;
  std::array<double, 4> lo{1e9, 1e9, 1e9, 1e9}, hi{-1e9, -1e9, -1e9, -1e9};
  // The frame bodies in the standard posture, on the subject's rig as step 4 un-skins them.
  std::vector<Vertices> bodies;
  std::vector<Posture> postures;
  for (const FrameFit& f : run.frames) {
    if (!f.ok || f.body.rows() == 0) continue;
    bodies.push_back(f.body);
    postures.push_back(f.posture);
  }
  const SubjectRig rig =
      bodies.empty() ? SubjectRig{model.rigged, {}} : fitter.subject_rig(bodies, postures, {});
  const auto frames = joint_frames(model.rigged.skeleton);
  size_t measured = 0;
  for (const FrameFit& f : run.frames) {
    const ScanIndex scan(scans[static_cast<size_t>(f.index)]);
    if (f.landmarks_given && landmarks_mirrored(f.landmarks, scan))
      q.mirrored_frames.push_back(f.index);
    if (!f.ok || f.body.rows() == 0) continue;
    // Share of the body outside the scan, along the scan's outer normals, however far.
    const double share =
        share_outside(f.body, scan, th.outside_distance, std::numeric_limits<double>::infinity());
    if (share > q.outside_share) {
      q.outside_share = share;
      q.outside_frame = f.index;
    }
    // The bone farthest beyond the fit's joint limits, in the template's frames.
    for (int b = 1; b < kNumBones; ++b) {
      const Eigen::Vector3d e =
          limit_excess(frames[static_cast<size_t>(b)], fit_joint_limits()[static_cast<size_t>(b)],
                       f.posture.rotation[static_cast<size_t>(b)], false)
              .excess;
      const double deg = e.cwiseAbs().maxCoeff() * 180 / std::numbers::pi;
      if (deg > q.limit_excess) {
        q.limit_excess = deg;
        q.limit_frame = f.index;
        q.limit_bone = kBoneNames[static_cast<size_t>(b)];
      }
    }
    const double lm = (f.fitted_landmarks - f.landmarks).rowwise().norm().mean();
    if (lm > q.landmark_distance) {
      q.landmark_distance = lm;
      q.landmark_frame = f.index;
    }
    // Its measurements in the standard posture (root transform removed, its scale put back).
    const Measurements m = measure_standard_posture(
        unskin_at_size(rig.rig, rig.postures[measured], f.body), model.measurement);
    const std::array<double, 4> v{m.height, m.chest, m.waist, m.hip};
    for (size_t k = 0; k < 4; ++k) {
      lo[k] = std::min(lo[k], v[k]);
      hi[k] = std::max(hi[k], v[k]);
    }
    ++measured;
  }
  constexpr const char* kNames[4] = {"height", "chest", "waist", "hip"};
  if (measured > 1) {
    for (size_t k = 0; k < 4; ++k) {
      if (hi[k] - lo[k] > q.measurement_spread) {
        q.measurement_spread = hi[k] - lo[k];
        q.spread_measurement = kNames[k];
      }
    }
  }
  q.spread_flag = q.measurement_spread > th.measurement_spread;
  q.outside_flag = q.outside_share > th.outside_share;
  q.landmark_flag = q.landmark_distance > th.landmark_distance;
  q.limit_flag = q.limit_excess > th.limit_excess;
  return q;
}

}  // namespace bodyshape
