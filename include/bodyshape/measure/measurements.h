// Body measurements (paper §6.1, DESIGN §10): height, and chest, waist and hip circumferences
// as the perimeter of the convex hull of a horizontal section of the torso.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "bodyshape/landmarks/landmarks.h"
#include "bodyshape/mesh/mesh.h"
#include "bodyshape/skeleton/skinning.h"

namespace bodyshape {

/// What a template topology needs for measuring: its faces, which of them are torso faces, and
/// the vertices whose heights define the chest, waist and hip planes.
struct MeasurementTemplate {
  Faces faces;                   ///< #F × 3, the template's faces
  std::vector<int> torso_faces;  ///< faces whose three vertices are all torso vertices
  int chest_level = -1;          ///< vertex at the bust line
  int waist_level = -1;          ///< vertex at the narrowest level above the navel
  int hip_level = -1;            ///< vertex at the widest level of the buttocks
};

/// Torso = vertices whose dominant bone of the 17 is lower_back or upper_back (so the arms are
/// excluded, DESIGN §10). `weights` is #V × 17 in the bone order of skeleton.h.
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
