// Body measurements (paper §6.1, DESIGN §10): height, and chest, waist and hip circumferences
// as the perimeter of the convex hull of a horizontal section of the torso.
#pragma once

#include <Eigen/Core>
#include <array>
#include <string>
#include <vector>

#include "bodyshape/landmarks/landmarks.h"
#include "bodyshape/mesh/mesh.h"
#include "bodyshape/skeleton/skinning.h"

namespace bodyshape {

/// The height of a measurement plane on a template body: (1 − t)·y(a) + t·y(b) of two vertices
/// (a = b, t = 0 on the hm08 body, whose level vertices define the planes). A coarse template (a
/// proxy, 3 cm between vertices) interpolates between the vertices below and above the hm08
/// vertex, so that its plane lies where the hm08 body's does: its nearest vertex lay up to 4 cm
/// away (female1605's hip), where the girth changes by 2–4 mm per mm of height.
struct MeasurementLevel {
  int a = -1, b = -1;  ///< template vertices
  double t = 0;        ///< in [0, 1]
  double height(const Vertices& V) const { return (1 - t) * V(a, 1) + t * V(b, 1); }
  /// Both vertices among n and t in [0, 1].
  bool valid(Eigen::Index n) const {
    return a >= 0 && b >= 0 && a < n && b < n && t >= 0 && t <= 1;
  }
  bool operator==(const MeasurementLevel&) const = default;
};

/// The level of one vertex (a = b = v, t = 0).
MeasurementLevel vertex_level(int v);

/// What a template topology needs for measuring: its faces, which of them the tape goes round,
/// and the heights of the chest, waist and hip planes.
struct MeasurementTemplate {
  Faces faces;                   ///< #F × 3, the template's faces
  std::vector<int> torso_faces;  ///< faces whose three vertices are all trunk vertices
  MeasurementLevel chest;        ///< the bust line
  MeasurementLevel waist;        ///< the narrowest level above the navel
  MeasurementLevel hip;          ///< the widest level of the buttocks
};

/// Trunk = vertices whose dominant bone of the 17 is lower_back, upper_back, hip or thigh (the
/// arms are excluded, DESIGN §10). `weights` is #V × 17 in the bone order of skeleton.h.
/// InvalidInput for a level vertex outside the weights' rows or t outside [0, 1].
MeasurementTemplate make_measurement_template(const Faces& faces, const SkinWeights& weights,
                                              const MeasurementLevel& chest,
                                              const MeasurementLevel& waist,
                                              const MeasurementLevel& hip);

/// With the levels of a template's own level vertices (`landmarks.chest_level` etc.).
MeasurementTemplate make_measurement_template(const Faces& faces, const SkinWeights& weights,
                                              const TemplateLandmarks& landmarks);

/// Measurements in metres.
struct Measurements {
  double height = 0;  ///< vertical (Y) extent of the body
  double chest = 0;   ///< chest circumference
  double waist = 0;   ///< waist circumference
  double hip = 0;     ///< hip circumference
};

/// Measures a body in the template topology that stands in the standard posture (Y up).
/// InvalidInput if the vertex count does not match the template or a section is empty.
Measurements measure_standard_posture(const Vertices& V, const MeasurementTemplate& t);

/// The points where the edges of `faces` (a subset of F, all if empty) cross the plane Y = y,
/// as (x, z) pairs.
std::vector<Eigen::Vector2d> horizontal_section(const Vertices& V, const Faces& F,
                                                const std::vector<int>& faces, double y);

/// Perimeter of the convex hull of 2-D points (Andrew's monotone chain; 0 for < 2 points).
/// Hand-written: a dozen lines, and Debian's hull libraries (Qhull, CGAL) are far heavier.
double convex_hull_perimeter(std::vector<Eigen::Vector2d> points);

}  // namespace bodyshape

namespace bodyshape {

// ---- Measuring a mesh in any topology (a scan) ----
//
// A scan has no torso faces and no level vertices, so the levels come from the template
// (DESIGN §10's vertices) expressed relative to things a scan has: landmarks when given
// (chest between sternum and navel, waist between navel and sternum, hip between crotch and
// navel, at the template's relative position), else fractions of the height. The torso is
// picked from the section's contours by what a tape measure sees (see measure_scan).

/// The template's measurement levels as relative positions.
struct ScanLevels {
  /// Level = lowest point + fraction · height (no landmarks).
  double chest_height_fraction = 0, waist_height_fraction = 0, hip_height_fraction = 0;
  /// Level = y(from) + fraction · (y(to) − y(from)): chest from sternum to navel, waist from
  /// navel to sternum, hip from crotch to navel.
  double chest_sternum_navel = 0, waist_navel_sternum = 0, hip_crotch_navel = 0;
};

/// The relative positions of the template levels `lm` on a template body `V` (standard posture).
ScanLevels scan_levels_from_template(const Vertices& V, const TemplateLandmarks& lm);

struct ScanMeasureResult {
  Measurements m;
  double chest_y = 0, waist_y = 0, hip_y = 0;  ///< the planes used (Y, metres)
  std::string levels;                          ///< "landmarks" or "height fractions"
  /// Per level (chest, waist, hip): contours in the section, and how many were kept as torso.
  std::array<int, 3> contours{}, torso_contours{};
  std::string summary() const;
};

/// Measures a mesh of any topology (a scan of a person standing in the standard posture, Y up,
/// metres): height = vertical extent; each girth = convex hull perimeter of the torso's part of
/// the horizontal section at the level. The section's edge crossings are linked into contours
/// (pieces connected across shared edges; open where the scan has holes). The torso contours
/// are those seen from the torso axis: rays from the axis point (centroid of the section,
/// refined to the centroid of the torso contours) are binned by angle, and a contour is torso
/// if most of its points are the nearest of their bin; an arm's loop lies behind the torso wall
/// (or, through a hole in the wall, at least its outer half does). With `landmarks` (14 × 3, in
/// the file's order) the levels are landmark-relative. InvalidInput for an empty mesh, non-finite
/// vertices, a mesh that is not a person-sized Y-up body in metres, or a level with no torso.
ScanMeasureResult measure_scan(const Mesh& scan, const ScanLevels& levels,
                               const LandmarkPositions* landmarks = nullptr);

/// A body in the template topology in any posture, brought to the standard posture for measuring
/// (DESIGN §10): with the template's 17-bone skinning (fit/unpose.h) or, for the hm08 body, with
/// the MakeHuman rig (synth/unpose_makehuman.h).
struct UnposeResult {
  Vertices V;           ///< the body in the standard posture
  double fit_rms = 0;   ///< RMS distance of the posed template to the body, metres
  std::string summary;  ///< what was done
};

}  // namespace bodyshape
