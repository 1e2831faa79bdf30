// Virtual body scanner (DESIGN §9): ray-cast depth maps of a dressed subject from cameras around
// it and fuse them into one triangle mesh, as Kinect Fusion produced the paper's dressed scans
// (paper §6, "Subjects in casual clothing"; Izadi et al. 2011).
//
// Pipeline: scanner_cameras() places pinhole cameras on rings around the subject →
// render_depth_maps() ray-casts every pixel with Embree 3 → fuse_depth_maps() integrates the
// maps into a sparse truncated signed distance field (Curless & Levoy 1996 weighted running
// average, as KinectFusion) on an OpenVDB grid and extracts its zero level set where every voxel
// around it was observed, so surfaces no camera sees (soles, armpits, crotch) are real holes.
// scan() runs the three.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "bodyshape/mesh/mesh.h"
#include "bodyshape/mesh/topology.h"

namespace bodyshape {

/// A pinhole camera. Image x runs along `right`, image y downwards (row 0 is the top).
struct Camera {
  Eigen::Vector3d position = Eigen::Vector3d(0, 1, 2.5);  ///< optical centre, m
  Eigen::Vector3d target = Eigen::Vector3d(0, 1, 0);      ///< point on the optical axis, m
  Eigen::Vector3d up = Eigen::Vector3d::UnitY();          ///< approximate image up direction
  double vertical_fov = 0.8;  ///< full vertical field of view, radians, in (0, π)
  int width = 640;            ///< pixels
  int height = 640;           ///< pixels
};

/// One rendered depth map: per pixel (row-major, `index = y * width + x`) the depth along the
/// optical axis (z-depth, m; +infinity where the ray hits nothing or the hit is rejected) and the
/// unit surface normal at the hit, oriented towards the camera (zero where there is no hit).
/// An ideal sensor: the normal is the hit triangle's geometric normal (KinectFusion estimates
/// it from neighbouring depth pixels; this scanner is noise-free, noise comes from noise.h).
struct DepthMap {
  Camera camera;
  std::vector<float> depth;             ///< width*height, m
  std::vector<Eigen::Vector3f> normal;  ///< width*height unit vectors
  std::size_t num_hits() const;
};

/// Options of the virtual scanner. Lengths in metres, angles in radians.
struct ScannerOptions {
  // --- Cameras (scanner_cameras) ---
  /// Cameras per ring, equally spaced in azimuth around the vertical (Y) axis through the
  /// subject's bounding-box centre; the first camera of each ring faces the subject's front (+Z).
  int cameras_per_ring = 8;
  /// Elevation of each ring above the horizontal plane through the box centre, radians.
  /// Default {-15°, +30°}: a low ring that sees the legs from slightly below (but stays above the
  /// floor, so soles are unseen) and a high ring that sees the head and shoulders from above.
  std::vector<double> ring_elevations = {-0.2617993877991494, 0.5235987755982988};
  /// Azimuth offset of the second and later rings (radians) so that rings interleave.
  double ring_azimuth_offset = 0.39269908169872414;  // 22.5°
  /// Distance of every ring camera from the bounding-box centre, m (a turntable scanner at
  /// about 2.5 m). Must exceed the bounding-ball radius.
  double camera_distance = 2.5;
  /// Pixel footprint at the distance of the box centre, m (square pixels). Each ring camera's
  /// image is framed on the projected bounding box (+2 %), so its size in pixels follows from
  /// this. Default: half the default voxel size, so every surface voxel receives several rays.
  double pixel_size = 0.0025;
  /// Additional cameras (used as given, e.g. looking from the top or from below).
  std::vector<Camera> extra_cameras;

  // --- Ray casting (render_depth_maps) ---
  double min_depth = 0.1;   ///< sensor's near limit (z-depth), m; closer hits are dropped
  double max_depth = 10.0;  ///< sensor's far limit (z-depth), m
  /// Hits whose surface normal makes more than this angle with the ray are dropped (a depth
  /// sensor loses grazing returns), radians. Default 80°.
  double max_incidence_angle = 1.3962634015954636;
  /// Drop hits on the back of a triangle (its vertices clockwise seen from the camera): the
  /// camera looks at the inside of an open, single-sheet garment through an opening (neck,
  /// sleeve, hem). A TSDF cannot hold both sides of a sheet thinner than a voxel: fusing both
  /// gives a double-walled scan whose inner wall faces the body. The sheet still occludes what
  /// lies behind it. Needs outward-oriented input meshes (body, clothes, shoes all are).
  bool drop_back_face_hits = true;

  // --- Fusion (fuse_depth_maps) ---
  double voxel_size = 0.005;  ///< TSDF voxel edge, m (the scan's resolution; default 5 mm)
  /// Truncation distance of the TSDF, m; 0 means 3 voxel sizes. Voxels farther than this from
  /// every observed surface are not stored (narrow band).
  double truncation = 0.0;
  /// How far behind an observed surface a depth map still votes, m; 0 means 2 voxel sizes.
  /// Short, because behind a sharp edge lies free space seen by other cameras: a long
  /// behind-band makes the surface overshoot edges (the TSDF's classic corner artefact).
  double behind_truncation = 0.0;
  /// Weight of a free-space vote (+truncation) when a pixel's ray passes a band voxel and hits
  /// nothing, or hits a surface more than `truncation` behind it (KinectFusion's carving).
  /// Surface votes weigh cos θ ≤ 1.
  double free_space_weight = 0.0;
  /// Drop connected components of the fused mesh with fewer faces than this (specks fused from
  /// a few grazing rays). 0 keeps everything.
  int min_component_faces = 100;

  // --- Export (scan) ---
  /// Decimate the fused mesh to at most this many vertices by quadric edge collapse
  /// (mesh/simplify.h), as a capture system's software exports its scans: real captures come at
  /// 5–20 k vertices, a 5 mm fusion of a person at about 100 k. 0 keeps the fused mesh;
  /// otherwise at least 100.
  int max_vertices = 0;
};

/// What the scanner did.
struct ScanResult {
  Mesh scan;  ///< fused surface: V, F (outward, consistently oriented), N (outward unit normals)
  int num_cameras = 0;
  std::size_t num_rays = 0;
  std::size_t num_hits = 0;           ///< accepted hits over all depth maps
  std::size_t active_voxels = 0;      ///< observed TSDF voxels (narrow band)
  std::size_t grid_memory_bytes = 0;  ///< memory of the sparse TSDF grid (OpenVDB memUsage)
  int components_kept = 0;
  int components_dropped = 0;
  double raycast_seconds = 0;      ///< set by scan() (fuse_depth_maps leaves it alone)
  double fusion_seconds = 0;       ///< TSDF integration
  double extraction_seconds = 0;   ///< mesh extraction, masking, normals, component filtering
  std::size_t fused_vertices = 0;  ///< vertices of the fused mesh, before any decimation
  double decimation_seconds = 0;   ///< ScannerOptions::max_vertices (0 when not decimated)
  std::string summary() const;     ///< one line: cameras, rays, voxels, faces, timings
};

/// Ring cameras around `box` (ScannerOptions camera fields) plus `options.extra_cameras`.
/// Throws InvalidInput for bad options (no cameras, camera inside the bounding ball, ...).
std::vector<Camera> scanner_cameras(const BoundingBox& box, const ScannerOptions& options);

/// Ray-cast one depth map per camera of the union of `meshes` (body, clothes, shoes: a triangle
/// soup; meshes may intersect each other). Parallel over image rows (OpenMP).
std::vector<DepthMap> render_depth_maps(const std::vector<Mesh>& meshes,
                                        const std::vector<Camera>& cameras,
                                        const ScannerOptions& options);

/// Fuse depth maps into one triangle mesh: point-to-plane projective TSDF with weight cos θ
/// (θ the incidence angle; ramped to 0 over `behind_truncation` behind the surface), weighted
/// running average over the maps (Curless & Levoy 1996), on the narrow band (the voxels within
/// `truncation` of some hit; sparse, memory ∝ surface area), then zero-level-set extraction
/// (OpenVDB volumeToMesh) keeping only polygons whose cells have all eight voxels observed, outward
/// normals from the TSDF gradient, small components dropped. `result` (optional) receives the
/// statistics (its `scan` is left untouched).
Mesh fuse_depth_maps(const std::vector<DepthMap>& maps, const ScannerOptions& options,
                     ScanResult* result = nullptr);

/// The whole scanner: cameras around the bounding box of all meshes, depth maps, fusion, and
/// the decimation to `options.max_vertices`.
ScanResult scan(const std::vector<Mesh>& meshes, const ScannerOptions& options = {});

// --- Checks shared with the synthetic-data tests ---

/// Per point, the distance to the closest point of `surface` (m), signed by the side: positive
/// where the point lies on the side the surface's normal points to (outside), negative behind
/// it. The side uses the vertex normals (surface.N, or area-weighted ones) interpolated at the
/// closest point, which is independent of which equally close face is found (deterministic)
/// and meaningful for open scans. Embree point queries (BVH), OpenMP over points.
Eigen::VectorXd signed_distances(const Vertices& points, const Mesh& surface);

/// Per point, whether some depth map sees it: the point projects into the image and the depth
/// there is within `tolerance` (m) of the point's own z-depth (not occluded, not a hole of the
/// sensor). E.g. the body vertices "that a camera sees" under clothes of a given thickness.
std::vector<char> visible_points(const Vertices& points, const std::vector<DepthMap>& maps,
                                 double tolerance);

/// Fraction of `points` that lie inside or on `surface`: signed distance ≤ `tolerance` (m).
/// E.g. body vertices against the scan of the dressed body ("body inside the scan").
double fraction_inside(const Vertices& points, const Mesh& surface, double tolerance = 0.0);

}  // namespace bodyshape
