// The 14 anthropometric landmarks of the paper (§4.1, Figure 2) and the Markov network's tree
// (DESIGN §4), the template's landmark vertices, and the landmark file format of the fitter.
#pragma once

#include <Eigen/Core>
#include <array>
#include <filesystem>
#include <string>
#include <string_view>
#include <utility>

namespace bodyshape {

inline constexpr int kNumLandmarks = 14;

/// Landmark names in their fixed order (the order of every landmark array in bodyshape).
inline constexpr std::array<std::string_view, kNumLandmarks> kLandmarkNames = {
    "head_top", "sternum", "navel",   "crotch", "acromion_l", "acromion_r", "elbow_l",
    "elbow_r",  "wrist_l", "wrist_r", "knee_l", "knee_r",     "ankle_l",    "ankle_r"};

/// The 13 edges of the landmark tree (DESIGN §4): head_top–sternum; sternum–acromion_l/r;
/// acromion–elbow; elbow–wrist; sternum–navel; navel–crotch; crotch–knee_l/r; knee–ankle.
inline constexpr std::array<std::pair<int, int>, kNumLandmarks - 1> kLandmarkTree = {{{0, 1},
                                                                                      {1, 4},
                                                                                      {1, 5},
                                                                                      {4, 6},
                                                                                      {5, 7},
                                                                                      {6, 8},
                                                                                      {7, 9},
                                                                                      {1, 2},
                                                                                      {2, 3},
                                                                                      {3, 10},
                                                                                      {3, 11},
                                                                                      {10, 12},
                                                                                      {11, 13}}};

/// Index of a landmark name, or -1.
int landmark_index(std::string_view name);

/// 14 × 3 landmark positions in metres, rows in kLandmarkNames order.
using LandmarkPositions = Eigen::Matrix<double, kNumLandmarks, 3, Eigen::RowMajor>;

/// A template's landmark vertices and measurement levels (data/landmarks/<topology>.json).
struct TemplateLandmarks {
  std::string topology;                     ///< e.g. "makehuman-hm08-body"
  int num_vertices = 0;                     ///< vertex count of the topology
  std::array<int, kNumLandmarks> vertex{};  ///< landmark vertex indices
  int chest_level = -1;                     ///< vertex whose height is the bust line (DESIGN §10)
  int waist_level = -1;                     ///< vertex at the narrowest torso level above the navel
  int hip_level = -1;                       ///< vertex at the widest level of the buttocks
};

/// The landmarks of the MakeHuman hm08 body (13380 vertices), compiled into the library from
/// data/landmarks/hm08.json (chosen by scripts/choose_landmarks.py from the anatomy).
const TemplateLandmarks& hm08_landmarks();

/// Parses a template landmark file (JSON); IOError naming the file and the problem.
TemplateLandmarks read_template_landmarks(const std::filesystem::path& path);
TemplateLandmarks parse_template_landmarks(std::string_view json, const std::string& source);

/// Landmark positions of a mesh in the template's topology: rows of V at the landmark vertices.
template <typename Derived>
LandmarkPositions landmark_positions(const Eigen::MatrixBase<Derived>& V,
                                     const TemplateLandmarks& t) {
  LandmarkPositions P;
  for (int k = 0; k < kNumLandmarks; ++k) P.row(k) = V.row(t.vertex[static_cast<size_t>(k)]);
  return P;
}

/// The landmark file the fitter takes (docs/LANDMARKS.md): JSON
///   {"format": "bodyshape-landmarks", "version": 1, "units": "m",
///    "landmarks": {"head_top": [x, y, z], ...}}          (one scan)
/// or with "frames": [{"landmarks": {...}}, ...] for several scans. All 14 names are required,
/// unknown names, non-finite or non-numeric coordinates are errors naming the file and the key.
/// "units" may be "m", "cm" or "mm"; positions are converted to metres.
std::vector<LandmarkPositions> read_landmarks(const std::filesystem::path& path);
void write_landmarks(const std::filesystem::path& path,
                     const std::vector<LandmarkPositions>& frames);

}  // namespace bodyshape
