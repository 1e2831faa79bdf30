// Synthetic dressed scans with ground truth (DESIGN §9, paper §6): what a scanner sees of a
// dressed person, with the body underneath known exactly. Static scan sets (one subject in K
// postures, posture 0 the standard one) and motion sequences (interpolated key postures).
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "bodyshape/landmarks/landmarks.h"
#include "bodyshape/measure/measurements.h"
#include "bodyshape/skeleton/skeleton.h"
#include "bodyshape/skeleton/skinning.h"
#include "bodyshape/synth/makehuman.h"
#include "bodyshape/synth/scanner.h"

namespace bodyshape {

class BodyFactory;

struct ScanSetOptions {
  std::filesystem::path out;  ///< output folder: scans/, truth/
  std::uint64_t seed = 1;     ///< subject, postures and noise
  /// Garments (folders under clothes/ of the assets, e.g. male_casualsuit01, shoes03). Empty:
  /// minimal clothing, the bare body (the paper's "minimal tight clothing" case).
  std::vector<std::string> clothes;
  std::string noise;  ///< noise spec, e.g. "gaussian=0.01,outliers=0.02,holes=5" (empty: none)
  ScannerOptions scanner;
  /// Topology of the ground-truth bodies: "full" (hm08 body) or "proxy:NAME".
  std::string resolution = "full";
  /// How the body and its garments are posed (DatabaseOptions::skinning).
  Skinning skinning = Skinning::kLinearBlend;
  /// The subject's shape; unset = drawn from the adult population with the seed.
  std::optional<ShapeParameters> shape;
  /// Called after each frame (done, total).
  std::function<void(int, int)> progress;
  /// Write only the first `max_frames` frames (0 = all) of a motion timed for `frames` frames:
  /// the start of a slow sequence, e.g. the first 5 of the paper's 31-frame squat.
  int max_frames = 0;
};

/// Static scans: posture 0 is the standard posture, the others alternate CC0 library poses and
/// random postures within joint limits.
struct ScanSetResult {
  int frames = 0;
  Measurements truth;  ///< measurements of the true body (standard posture)
  double seconds = 0;
  std::string summary() const;
};
ScanSetResult generate_scan_set(const BodyFactory& factory, int postures,
                                const ScanSetOptions& options);

/// The motions of `synth sequence`. squat is the paper's synthetic sequence (§6.2): standing,
/// squatting, standing; for 31 frames frame 16 is the deepest and frames i and 32 − i share a
/// posture. walk, kick and dance are the dressed motions of evaluation E4.
enum class Motion { kSquat, kWalk, kKick, kDance };
Motion parse_motion(const std::string& name);
const char* to_string(Motion m);

/// The 17-bone posture of frame `i` (0-based) of `frames` of a motion, for a subject skeleton.
/// Smooth in time (key angles eased with sin²), within the joint limits of posture_sampling.h.
Posture motion_posture(Motion motion, int i, int frames, const Skeleton& skeleton);

ScanSetResult generate_sequence(const BodyFactory& factory, Motion motion, int frames,
                                const ScanSetOptions& options);

/// What `synth scan` / `synth sequence` wrote, read back (paths absolute).
struct ScanSetFiles {
  std::filesystem::path dir;
  std::string resolution;                           ///< topology of the truth bodies
  std::vector<std::filesystem::path> scans;         ///< scans/NNN.ply (noisy if noise was asked)
  std::vector<std::filesystem::path> clean_scans;   ///< truth/clean/NNN.ply (empty: no noise)
  std::vector<std::filesystem::path> truth_bodies;  ///< truth/bodies/NNN.ply
  std::vector<LandmarkPositions> landmarks;         ///< truth/landmarks.json, one set per scan
  std::filesystem::path body_standard;              ///< truth/body_standard.ply (hm08 body)
  Measurements truth;                               ///< truth/measurements.json
};
/// Reads DIR/truth/subject.json and the files it lists; IOError naming the file and problem.
ScanSetFiles read_scan_set(const std::filesystem::path& dir);

}  // namespace bodyshape
