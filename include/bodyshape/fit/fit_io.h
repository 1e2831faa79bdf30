// The files of a fit (docs/FIT.md): result.json, body_standard.ply, frames/NNN.ply, motion.bvh,
// and the per-frame state that lets an interrupted run resume.
#pragma once

#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "bodyshape/fit/pipeline.h"

namespace bodyshape {

/// JSON forms used in result.json and the state files: {"head_top": [x, y, z], ...}; a posture
/// with named bone rotations and its flat 55-vector; seconds per stage.
nlohmann::json landmarks_json(const LandmarkPositions& p);
LandmarkPositions landmarks_from_json(const nlohmann::json& j);
nlohmann::json posture_json(const Posture& p);
Posture posture_from_json(const nlohmann::json& j);
nlohmann::json seconds_json(const StageSeconds& s);

/// "NNN<ext>" for frame i (0-based), as the synth outputs name frames.
std::string frame_name(int i, const char* ext);

/// Saves frame f after steps 1–3 (DIR/NNN.json and, if it succeeded, DIR/NNN.ply with T_i),
/// atomically, with the scan it came from.
void save_frame_state(const std::filesystem::path& dir, const FrameFit& f,
                      const std::string& scan_file, const Mesh& scan, const Faces& F);
/// The saved frame `index` if DIR/NNN.json exists (nullopt otherwise); IOError if it is
/// unreadable, was made from another scan, or is not in the topology F.
std::optional<FrameFit> load_frame_state(const std::filesystem::path& dir, int index,
                                         const std::string& scan_file, const Mesh& scan,
                                         const Faces& F);

/// What result.json records about the run besides the fit itself.
struct FitOutputInfo {
  FitMode mode = FitMode::kSequence;
  std::filesystem::path model;
  std::vector<std::string> scans;  ///< one per frame
  std::string method = "ours";     ///< "ours" or "sscape"
  /// What the person wears (FitOptions::clothing), written for ours; S-SCAPE has no such term.
  std::optional<Clothing> clothing;
  /// result.json's "quality" section (quality_json of fit/quality.h); null: not written.
  nlohmann::json quality;
};

/// Writes DIR/body_standard.ply, DIR/frames/NNN.ply (frames that succeeded), DIR/motion.bvh
/// (a failed frame repeats the last good posture) and DIR/result.json last, all atomically.
void write_fit_result(const std::filesystem::path& dir, const FitRun& run, const Faces& F,
                      const FitOutputInfo& info);

}  // namespace bodyshape
