// Quality flags of a fit: the signs that a result is doubtful (docs/FIT.md, "Quality flags").
// Each flag has a threshold with a unit; result.json carries the measured values and the flags,
// and the CLI prints a warning per raised flag.
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "bodyshape/fit/pipeline.h"

namespace bodyshape {

struct QualityThresholds {
  /// Spread (max − min over the frames) of a measurement of the frame bodies un-skinned to the
  /// standard posture, metres.
  double measurement_spread = 0.03;
  /// A body vertex is outside the scan when its nearest scan vertex's outer normal puts it
  /// farther out than this (metres); the flag is raised above `outside_share` of the vertices.
  /// Clothes cannot make the body larger than the scan.
  double outside_distance = 0.01;
  double outside_share = 0.05;
  /// Mean distance of a frame's fitted landmarks from its given or predicted ones, metres.
  double landmark_distance = 0.03;
  /// Degrees by which a frame's posture may put a bone's flexion, twist or abduction beyond
  /// the fit's joint limits (fit_joint_limits: anatomical ranges widened by 30°).
  double limit_excess = 10;
};

/// The measured values behind the flags and the flags themselves.
struct FitQuality {
  bool shape_bounded = false;      ///< the shape estimate hit the 3σ bound (paper §5.4)
  double measurement_spread = 0;   ///< largest spread over height, chest, waist, hip, metres
  std::string spread_measurement;  ///< which measurement it is
  double outside_share = 0;        ///< largest share of body vertices outside a frame's scan
  int outside_frame = -1;
  double landmark_distance = 0;  ///< largest mean fitted-to-given/predicted landmark distance, m
  int landmark_frame = -1;
  std::vector<int> mirrored_frames;  ///< frames whose given landmarks are left-right mirrored
  double limit_excess = 0;  ///< largest angle of a frame's bone beyond the fit's limits, degrees
  int limit_frame = -1;
  std::string limit_bone;  ///< which bone it is
  bool spread_flag = false, outside_flag = false, landmark_flag = false, limit_flag = false;
  /// Every raised flag, one sentence each (empty: nothing doubtful found).
  std::vector<std::string> warnings() const;
};

/// Whether landmarks on a scan are mirrored (left and right swapped): the triangle of the two
/// acromions and the crotch, (acromion_l − acromion_r) × (sternum − crotch), points to the
/// body's front, where the scan's outer normal at the sternum (averaged over its 32 nearest scan
/// vertices) points; mirrored landmarks turn it backwards. Independent of the scan's orientation
/// in space.
bool landmarks_mirrored(const LandmarkPositions& landmarks, const ScanIndex& scan);

/// result.json's "quality": {"flags": {...}, "values": {...}, "thresholds": {...},
/// "warnings": [...]} (docs/FIT.md).
nlohmann::json quality_json(const FitQuality& q, const QualityThresholds& thresholds = {});

/// The flags of a finished run over its scans (the scans as given to fit_scans).
FitQuality assess_fit(const Fitter& fitter, const FitRun& run, const std::vector<Mesh>& scans,
                      const QualityThresholds& thresholds = {});

}  // namespace bodyshape
