// Body measurements (paper §6.1, DESIGN §10): height, and chest, waist and hip circumferences
// as the perimeter of the convex hull of a horizontal section of the torso.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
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

struct RiggedTemplate;

/// A body in the template topology in any posture, brought to the standard posture (DESIGN §10):
/// the template's 17-bone posture is fitted to the body with the known vertex correspondence
/// (least squares over all vertices, fit/posture_fit.h), then every vertex is un-posed by
/// inverting its blended skinning matrix, v = (Σ_k w_k B_k)⁻¹ v'.
struct UnposeResult {
  Vertices V;           ///< the body in the standard posture
  double fit_rms = 0;   ///< RMS distance of the posed template to the body, metres
  std::string summary;  ///< what was done
};
UnposeResult unpose(const Vertices& posed, const RiggedTemplate& t);

// ---- Un-posing with the MakeHuman rig (hm08 body topology) ----
//
// Why not the 17-bone skinning for MakeHuman-posed bodies: the synthetic bodies are posed with
// the full 163-bone MakeHuman skeleton (spine05…spine01 bend smoothly, clavicle, breast, pelvis
// and upperleg bones deform the torso), which the collapsed 17-bone skinning cannot represent;
// un-posing through it leaves the chest girth up to 65 mm off over 5 CC0 poses. With the rig's own
// weights the skinning is exactly the generator's, so un-posing is exact once the 163 bone
// transforms are known. They are not determined by the posed body alone: for every choice of
// bone transforms, inverting the skinning gives *some* rest body (which is why re-rigging and
// repeating has its first estimate as fixed point). What removes the ambiguity is a prior on the
// rest shape: the rest body must be a body in the standard posture. So the bone transforms and
// the rest shape are fitted together: the rest shape in a PCA space of generated standard-
// posture bodies, the transforms free rigid motions per bone (the generator's chained
// transforms are a special case), minimising the skinning residual over all vertices with known
// correspondence (Gauss-Newton / Levenberg-Marquardt). The body's own rest geometry (including
// what the shape space cannot represent) is then the inverse of the blended skinning matrices of
// the fitted transforms, v = (Σ_k w_k B_k)⁻¹ v'. Joint positions are never needed: with free
// per-bone rigid motions, the joints only parametrise B_k.
//
// Rejected alternative: the posture from joints regressed on the posed body gives each bone's
// swing but not its twist, and regressed joints are ~5 mm off (joint regressor held-out error),
// which moves whole body parts in the un-posed body.

class BodyFactory;

struct MakeHumanUnposeOptions {
  /// Generated standard-posture bodies (sample_population with `seed`) spanning the shape space.
  int training_subjects = 80;
  std::uint64_t seed = 0x5eed'3a5e;
  /// Principal components kept (at most training_subjects − 1).
  int components = 60;
  /// Expected size of the skinning residual, metres: weighs the shape prior (Mahalanobis
  /// distance of the PCA coefficients) against the residual, E = Σ‖r‖² + noise² Σ (c_j/σ_j)².
  double noise = 0.002;
  /// Weight of the joint constraint B_k h_k = B_parent h_k (bones stay connected at their rest
  /// joints h_k, which follow the rest shape), in vertices: each joint counts like this many
  /// vertices of the skinning residual.
  double joint_weight = 1000;
  /// The skinning residual is fitted on every `stride`-th vertex (the un-posing itself uses all).
  int stride = 3;
  /// Move every bone below wrist, foot and head with that bone (fewer unknowns, less accurate;
  /// see unpose_makehuman.cpp).
  bool merge_extremities = false;
  int max_iterations = 40;
  /// Stop when an iteration lowers the energy by less than this fraction.
  double tolerance = 1e-6;
};

/// What un-posing with the MakeHuman rig needs, precomputed once: the rig's weights on the body
/// vertices (bones without weight on the body dropped), and the shape space.
struct MakeHumanUnposeModel {
  SkinWeights weights;      ///< 13380 × #bones used (rows sum to 1)
  std::vector<int> bones;   ///< per column, the MakeHuman bone index
  std::vector<int> parent;  ///< per column, the column of its nearest used ancestor or −1
  /// per column, the column of its rig parent if that is used (the joint constraint), else −1
  std::vector<int> joint_parent;
  /// per vertex, whether the fit uses it (not moved by a bone merged into wrist, foot or head)
  std::vector<char> fitted;
  Eigen::MatrixXd head_mean;   ///< #bones × 3 rest head (joint) positions of the mean body
  Eigen::MatrixXd head_basis;  ///< 3·#bones × K: heads of the components (same combination)
  Vertices mean;               ///< 13380 × 3 mean standard-posture body
  Eigen::MatrixXd basis;  ///< 3·13380 × K orthonormal components (row 3i + d = vertex i, axis d)
  Eigen::VectorXd sd;     ///< K standard deviations of the coefficients, metres
  MakeHumanUnposeOptions options;
};

MakeHumanUnposeModel make_makehuman_unpose_model(const BodyFactory& factory,
                                                 const MakeHumanUnposeOptions& options = {});

/// Un-poses a body in the hm08 body topology (13380 vertices) posed with the MakeHuman rig (or
/// anything close to it). InvalidInput for a wrong vertex count or non-finite positions.
UnposeResult unpose(const Vertices& posed, const MakeHumanUnposeModel& model);

}  // namespace bodyshape
