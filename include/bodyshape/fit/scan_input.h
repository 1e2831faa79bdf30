// Preparing the inputs of a fit: scans (frames F_i) and landmark sets, checked and made
// consistent before any optimisation runs (DESIGN §6 step 1): wrong units are detected and
// converted with a message, landmarks slightly off the scan are snapped to it, landmarks far from
// it and mirrored sets are errors naming the landmark and the file.
#pragma once

#include <array>
#include <filesystem>
#include <string>
#include <vector>

#include "bodyshape/landmarks/landmarks.h"
#include "bodyshape/mesh/mesh.h"

namespace bodyshape {

class ScanIndex;

struct ScanInputOptions {
  /// A person's surface is 0.1–8 m² (an adult's skin is 1.5–2.5 m²; the range also holds a
  /// small child, a scan with large holes, and loose clothes). Unlike the height, the area does
  /// not depend on the posture or the orientation. A scan whose area is 10⁴ or 10⁶ times that is
  /// taken to be in centimetres or millimetres and converted; anything else outside the range
  /// is an error (DESIGN §2). The ranges of the three units do not overlap.
  double min_area = 0.1;
  double max_area = 8;
  /// Connected components with fewer vertices than this fraction of the scan are dropped as
  /// debris (floating scanner artefacts); the body may still come in several large pieces.
  double min_component_fraction = 0.002;
};

/// A scan ready for fitting, with what was done to it.
struct PreparedScan {
  Mesh mesh;                          ///< in metres, debris removed
  double unit_factor = 1;             ///< multiplied into the file's coordinates (1, 0.01 or 0.001)
  int components = 0;                 ///< connected components kept
  int dropped_vertices = 0;           ///< vertices of the dropped debris components
  std::vector<std::string> messages;  ///< human-readable notes (unit conversion, debris)
};

/// Checks a scan read from `source` (used in messages): non-empty, finite, triangles present,
/// plausible size; converts cm/mm to metres; drops debris components. InvalidInput naming the
/// file and the problem otherwise.
PreparedScan prepare_scan(Mesh mesh, const std::string& source, const ScanInputOptions& o = {});

/// The length factor (1, 0.01, 0.001) that makes a scan of surface area `area` (in file units
/// squared) plausible as a person's; 0 if none does.
double unit_factor_from_area(double area, const ScanInputOptions& o = {});

struct LandmarkSnapOptions {
  /// A given landmark farther than this from the scan (metres) is an error: it belongs to
  /// another scan, another subject or another unit.
  double max_distance = 0.05;
};

/// Given landmarks snapped onto the scan (each to its nearest scan vertex, as the paper's
/// landmarks are scan points). `max_snap` receives the largest move (metres).
LandmarkPositions snap_landmarks(const LandmarkPositions& given, const ScanIndex& scan,
                                 const std::string& source, const LandmarkSnapOptions& o = {},
                                 double* max_snap = nullptr);

/// The landmark sets of a fit checked against its scans (after `prepare_scan`), in place, before
/// any fitting: with `per_scan` (postures mode) there must be one set per scan, otherwise only the
/// first set is used (a note says so if there are more); a set left in its scan's file units
/// (the scan was converted from cm or mm, its landmarks were not: their length along the body,
/// head to ankles, is no person's in metres but is in the scan's unit) is converted the same way; a
/// mirrored set (left and right swapped, `landmarks_mirrored`) is refused. Errors name `source`
/// (an IOError if `source_is_file`, else InvalidInput) and the scan. Returns the notes for the
/// user.
std::vector<std::string> check_fit_landmarks(std::vector<LandmarkPositions>& given,
                                             const std::vector<Mesh>& scans,
                                             const std::vector<double>& unit_factors,
                                             const std::vector<std::string>& scan_names,
                                             bool per_scan, const std::string& source,
                                             bool source_is_file);

/// The landmark vertices (`vertex`, template topology) of the body V, each moved to its nearest
/// scan vertex, without a distance limit: the landmarks a fitted or tracked body gives a frame.
LandmarkPositions landmarks_on_scan(const Vertices& V, const std::array<int, kNumLandmarks>& vertex,
                                    const ScanIndex& scan);

}  // namespace bodyshape
