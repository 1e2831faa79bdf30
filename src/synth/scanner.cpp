// Virtual scanner: Embree 3 ray casting, TSDF fusion on an OpenVDB grid, masked zero-level-set
// extraction (DESIGN §9). See scanner.h for the pipeline.
#include "bodyshape/synth/scanner.h"

#include <embree3/rtcore.h>
#include <omp.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <limits>
#include <map>
#include <mutex>
#include <sstream>
#include <unordered_map>

// OpenVDB's headers are not clean under the project's warning set; they are a system library.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wconversion"
#pragma GCC diagnostic ignored "-Wshadow"
#pragma GCC diagnostic ignored "-Wpedantic"
#pragma GCC diagnostic ignored "-Wextra"
#include <openvdb/openvdb.h>
#include <openvdb/tools/Morphology.h>
#include <openvdb/tools/VolumeToMesh.h>
#include <openvdb/tree/LeafManager.h>
#pragma GCC diagnostic pop

#include "bodyshape/core/clock.h"
#include "bodyshape/core/error.h"

namespace bodyshape {

namespace {

// ---------------------------------------------------------------------------------------------
// Embree scene of a list of meshes (RAII).

struct EmbreeScene {
  RTCDevice device = nullptr;
  RTCScene scene = nullptr;
  std::vector<const Mesh*> by_geom_id;  // rtcAttachGeometry numbers geometries 0, 1, ...

  explicit EmbreeScene(const std::vector<const Mesh*>& meshes) {
    device = rtcNewDevice(nullptr);
    if (!device)
      throw Error("Embree: cannot create a device (error " +
                  std::to_string(rtcGetDeviceError(nullptr)) + ")");
    scene = rtcNewScene(device);
    rtcSetSceneBuildQuality(scene, RTC_BUILD_QUALITY_HIGH);
    rtcSetSceneFlags(scene, RTC_SCENE_FLAG_ROBUST);  // watertight: no rays through shared edges
    for (const Mesh* m : meshes) {
      if (m->F.rows() == 0) continue;
      RTCGeometry geom = rtcNewGeometry(device, RTC_GEOMETRY_TYPE_TRIANGLE);
      auto* vb = static_cast<float*>(rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_VERTEX, 0,
                                                             RTC_FORMAT_FLOAT3, 3 * sizeof(float),
                                                             static_cast<size_t>(m->V.rows())));
      for (Eigen::Index i = 0; i < m->V.rows(); ++i)
        for (int k = 0; k < 3; ++k) vb[3 * i + k] = static_cast<float>(m->V(i, k));
      auto* ib = static_cast<unsigned*>(
          rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3,
                                  3 * sizeof(unsigned), static_cast<size_t>(m->F.rows())));
      for (Eigen::Index f = 0; f < m->F.rows(); ++f)
        for (int k = 0; k < 3; ++k) ib[3 * f + k] = static_cast<unsigned>(m->F(f, k));
      rtcCommitGeometry(geom);
      const unsigned id = rtcAttachGeometry(scene, geom);
      by_geom_id.resize(std::max<std::size_t>(by_geom_id.size(), id + 1), nullptr);
      by_geom_id[id] = m;
      rtcReleaseGeometry(geom);
    }
    rtcCommitScene(scene);
  }
  ~EmbreeScene() {
    if (scene) rtcReleaseScene(scene);
    if (device) rtcReleaseDevice(device);
  }
  EmbreeScene(const EmbreeScene&) = delete;
  EmbreeScene& operator=(const EmbreeScene&) = delete;
};

void check_mesh(const Mesh& m, const std::string& what) {
  if (m.V.rows() == 0 && m.F.rows() == 0) return;
  if (!m.V.allFinite()) throw InvalidInput(what + ": vertex coordinates are not finite");
  if (m.F.rows() > 0 && (m.F.minCoeff() < 0 || m.F.maxCoeff() >= m.V.rows()))
    throw InvalidInput(what + ": face index out of range [0, " + std::to_string(m.V.rows()) + ")");
}

// ---------------------------------------------------------------------------------------------
// Pinhole camera frame.

struct CameraFrame {
  Eigen::Vector3d c, fwd, right, up;  // orthonormal, image y runs along -up
  double tan_half_v = 0, tan_half_h = 0;
  int width = 0, height = 0;

  explicit CameraFrame(const Camera& cam) : c(cam.position), width(cam.width), height(cam.height) {
    fwd = (cam.target - cam.position).normalized();
    right = fwd.cross(cam.up).normalized();
    up = right.cross(fwd);
    tan_half_v = std::tan(0.5 * cam.vertical_fov);
    tan_half_h = tan_half_v * static_cast<double>(width) / static_cast<double>(height);
  }
  // Unnormalised ray direction through pixel (x, y) centre; its component along fwd is 1, so
  // the ray parameter t of a hit is its z-depth.
  Eigen::Vector3d ray(int x, int y) const {
    const double u = (2.0 * (x + 0.5) / width - 1.0) * tan_half_h;
    const double v = (1.0 - 2.0 * (y + 0.5) / height) * tan_half_v;
    return fwd + u * right + v * up;
  }
  // Pixel of a world point (nearest pixel centre); false if behind the camera or off-image.
  bool project(const Eigen::Vector3d& p, int& x, int& y, double& z) const {
    const Eigen::Vector3d d = p - c;
    z = d.dot(fwd);
    if (z <= 0) return false;
    const double u = d.dot(right) / (z * tan_half_h), v = d.dot(up) / (z * tan_half_v);
    const double fx = 0.5 * (u + 1.0) * width, fy = 0.5 * (1.0 - v) * height;
    if (!(fx >= 0 && fx < width && fy >= 0 && fy < height)) return false;
    x = static_cast<int>(fx);
    y = static_cast<int>(fy);
    return true;
  }
};

void check_camera(const Camera& cam, std::size_t i) {
  const std::string what = "scanner camera " + std::to_string(i);
  if (cam.width <= 0 || cam.height <= 0) throw InvalidInput(what + ": image size must be positive");
  if (!(cam.vertical_fov > 0 && cam.vertical_fov < M_PI))
    throw InvalidInput(what + ": vertical_fov must be in (0, pi) radians");
  if (!cam.position.allFinite() || !cam.target.allFinite() || !cam.up.allFinite())
    throw InvalidInput(what + ": position/target/up not finite");
  const Eigen::Vector3d f = cam.target - cam.position;
  if (f.norm() == 0) throw InvalidInput(what + ": target equals position");
  if (f.normalized().cross(cam.up).norm() < 1e-6)
    throw InvalidInput(what + ": up is parallel to the viewing direction");
}

void check_options(const ScannerOptions& o) {
  auto positive = [](double v, const char* name) {
    if (!(v > 0) || !std::isfinite(v))
      throw InvalidInput(std::string("ScannerOptions.") + name + " must be positive (got " +
                         std::to_string(v) + ")");
  };
  positive(o.voxel_size, "voxel_size");
  positive(o.pixel_size, "pixel_size");
  positive(o.max_depth, "max_depth");
  if (!(o.min_depth >= 0 && o.min_depth < o.max_depth))
    throw InvalidInput("ScannerOptions.min_depth must be in [0, max_depth)");
  if (!(o.truncation >= 0)) throw InvalidInput("ScannerOptions.truncation must be >= 0");
  if (o.truncation > 0 && o.truncation < o.voxel_size)
    throw InvalidInput("ScannerOptions.truncation must be at least one voxel_size");
  if (!(o.behind_truncation >= 0))
    throw InvalidInput("ScannerOptions.behind_truncation must be >= 0");
  if (o.behind_truncation > 0 && o.behind_truncation < o.voxel_size)
    throw InvalidInput("ScannerOptions.behind_truncation must be at least one voxel_size");
  if (!(o.free_space_weight >= 0))
    throw InvalidInput("ScannerOptions.free_space_weight must be >= 0");
  if (!(o.max_incidence_angle > 0 && o.max_incidence_angle <= 0.5 * M_PI))
    throw InvalidInput("ScannerOptions.max_incidence_angle must be in (0, pi/2] radians");
  if (o.cameras_per_ring < 0) throw InvalidInput("ScannerOptions.cameras_per_ring must be >= 0");
  if (o.min_component_faces < 0)
    throw InvalidInput("ScannerOptions.min_component_faces must be >= 0");
}

double truncation_of(const ScannerOptions& o) {
  return o.truncation > 0 ? o.truncation : 3.0 * o.voxel_size;
}
double behind_truncation_of(const ScannerOptions& o) {
  return o.behind_truncation > 0 ? o.behind_truncation : 2.0 * o.voxel_size;
}

// ---------------------------------------------------------------------------------------------
// Closest point on a triangle (Ericson, Real-Time Collision Detection §5.1.5). Returns the point
// and which feature it lies on: 0 face interior, 1..3 vertex a/b/c, 4..6 edge ab/bc/ca.

Eigen::Vector3d closest_on_triangle(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                                    const Eigen::Vector3d& b, const Eigen::Vector3d& c,
                                    int& feature) {
  const Eigen::Vector3d ab = b - a, ac = c - a, ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0 && d2 <= 0) return feature = 1, a;
  const Eigen::Vector3d bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0 && d4 <= d3) return feature = 2, b;
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) return feature = 4, a + (d1 / (d1 - d3)) * ab;
  const Eigen::Vector3d cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0 && d5 <= d6) return feature = 3, c;
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) return feature = 6, a + (d2 / (d2 - d6)) * ac;
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0)
    return feature = 5, b + ((d4 - d3) / ((d4 - d3) + (d5 - d6))) * (c - b);
  const double denom = 1.0 / (va + vb + vc);
  feature = 0;
  return a + ab * (vb * denom) + ac * (vc * denom);
}

struct PointQueryData {
  const Mesh* mesh;
  Eigen::Vector3d p;
  double best = std::numeric_limits<double>::infinity();
  Eigen::Vector3d closest = Eigen::Vector3d::Zero();
  int face = -1, feature = 0;
};

bool point_query_callback(RTCPointQueryFunctionArguments* args) {
  auto* d = static_cast<PointQueryData*>(args->userPtr);
  const int f = static_cast<int>(args->primID);
  const auto& V = d->mesh->V;
  const auto& F = d->mesh->F;
  int feature = 0;
  const Eigen::Vector3d q =
      closest_on_triangle(d->p, V.row(F(f, 0)).transpose(), V.row(F(f, 1)).transpose(),
                          V.row(F(f, 2)).transpose(), feature);
  const double dist = (q - d->p).norm();
  // Ties (the closest point on an edge or vertex shared by several faces) go to the smallest
  // face index, and the query radius is never shrunk below a tie, so the answer does not depend
  // on the BVH's traversal order (deterministic across runs and thread counts).
  if (dist < d->best - 1e-12 || (dist <= d->best + 1e-12 && f < d->face)) {
    d->best = std::min(dist, d->best);
    d->closest = q;
    d->face = f;
    d->feature = feature;
    args->query->radius = static_cast<float>(dist * (1 + 1e-5) + 1e-7);
    return true;
  }
  return false;
}

}  // namespace

// =============================================================================================

std::size_t DepthMap::num_hits() const {
  return static_cast<std::size_t>(
      std::count_if(depth.begin(), depth.end(), [](float d) { return std::isfinite(d); }));
}

std::string ScanResult::summary() const {
  std::ostringstream s;
  s << "scan: " << num_cameras << " cameras, " << num_rays << " rays, " << num_hits << " hits, "
    << active_voxels << " observed voxels ("
    << static_cast<double>(grid_memory_bytes) / (1024.0 * 1024.0) << " MiB grid), " << scan.V.rows()
    << " vertices, " << scan.F.rows() << " faces, " << components_kept << " components kept, "
    << components_dropped << " dropped; ray casting " << raycast_seconds << " s, fusion "
    << fusion_seconds << " s, extraction " << extraction_seconds << " s";
  return s.str();
}

std::vector<Camera> scanner_cameras(const BoundingBox& box, const ScannerOptions& options) {
  check_options(options);
  const Eigen::Vector3d centre = box.center();
  const double radius = 0.5 * box.extent().norm();  // bounding ball about the box centre
  std::vector<Camera> cams;
  if (options.cameras_per_ring > 0 && !options.ring_elevations.empty()) {
    if (!(options.camera_distance > radius * 1.05))
      throw InvalidInput("ScannerOptions.camera_distance (" +
                         std::to_string(options.camera_distance) +
                         " m) must exceed the subject's bounding-ball radius (" +
                         std::to_string(radius) + " m) by 5 %");
    for (std::size_t r = 0; r < options.ring_elevations.size(); ++r) {
      const double el = options.ring_elevations[r];
      if (!(std::abs(el) < 0.5 * M_PI - 1e-3))
        throw InvalidInput("ScannerOptions.ring_elevations must be in (-pi/2, pi/2) radians");
      for (int k = 0; k < options.cameras_per_ring; ++k) {
        const double az = 2.0 * M_PI * k / options.cameras_per_ring +
                          static_cast<double>(r) * options.ring_azimuth_offset;
        Camera cam;
        cam.position = centre + options.camera_distance *
                                    Eigen::Vector3d(std::cos(el) * std::sin(az), std::sin(el),
                                                    std::cos(el) * std::cos(az));
        cam.target = centre;
        cam.up = Eigen::Vector3d::UnitY();
        // Frame the image tightly on the projected bounding box (+2 %): a standing subject is
        // tall and narrow, so a square image around the bounding ball would waste most rays
        // and most of the depth maps' memory. Pixels are square, pixel_size at the centre.
        cam.vertical_fov = 1.0;
        cam.width = cam.height = 1;
        const CameraFrame fr(cam);
        double tu = 0, tv = 0;
        for (int c = 0; c < 8; ++c) {
          const Eigen::Vector3d corner((c & 1) ? box.max.x() : box.min.x(),
                                       (c & 2) ? box.max.y() : box.min.y(),
                                       (c & 4) ? box.max.z() : box.min.z());
          const Eigen::Vector3d d = corner - fr.c;
          const double z = d.dot(fr.fwd);
          tu = std::max(tu, std::abs(d.dot(fr.right)) / z);
          tv = std::max(tv, std::abs(d.dot(fr.up)) / z);
        }
        tu = std::max(1.02 * tu, 1e-3);
        tv = std::max(1.02 * tv, 1e-3);
        const double D = options.camera_distance;
        cam.height = std::max(16, static_cast<int>(std::ceil(2.0 * D * tv / options.pixel_size)));
        cam.width = std::max(16, static_cast<int>(std::ceil(2.0 * D * tu / options.pixel_size)));
        // Square pixels: the vertical field of view follows from the rounded image height.
        cam.vertical_fov = 2.0 * std::atan(0.5 * cam.height * options.pixel_size / D);
        cams.push_back(cam);
      }
    }
  }
  cams.insert(cams.end(), options.extra_cameras.begin(), options.extra_cameras.end());
  if (cams.empty())
    throw InvalidInput("ScannerOptions: no cameras (cameras_per_ring = 0 and no extra_cameras)");
  for (std::size_t i = 0; i < cams.size(); ++i) check_camera(cams[i], i);
  return cams;
}

std::vector<DepthMap> render_depth_maps(const std::vector<Mesh>& meshes,
                                        const std::vector<Camera>& cameras,
                                        const ScannerOptions& options) {
  check_options(options);
  std::vector<const Mesh*> ptrs;
  for (std::size_t i = 0; i < meshes.size(); ++i) {
    check_mesh(meshes[i], "scanner mesh " + std::to_string(i));
    ptrs.push_back(&meshes[i]);
  }
  for (std::size_t i = 0; i < cameras.size(); ++i) check_camera(cameras[i], i);
  EmbreeScene es(ptrs);
  const float inf = std::numeric_limits<float>::infinity();
  const double min_cos = std::cos(options.max_incidence_angle);

  std::vector<DepthMap> maps(cameras.size());
  for (std::size_t ci = 0; ci < cameras.size(); ++ci) {
    const Camera& cam = cameras[ci];
    const CameraFrame fr(cam);
    DepthMap& dm = maps[ci];
    dm.camera = cam;
    const std::size_t n = static_cast<std::size_t>(cam.width) * cam.height;
    dm.depth.assign(n, inf);
    dm.normal.assign(n, Eigen::Vector3f::Zero());
#pragma omp parallel for schedule(dynamic, 4)
    for (int y = 0; y < cam.height; ++y) {
      RTCIntersectContext ctx;
      rtcInitIntersectContext(&ctx);
      for (int x = 0; x < cam.width; ++x) {
        const Eigen::Vector3d dir = fr.ray(x, y);  // z-component (along fwd) is 1
        RTCRayHit rh;
        rh.ray.org_x = static_cast<float>(fr.c.x());
        rh.ray.org_y = static_cast<float>(fr.c.y());
        rh.ray.org_z = static_cast<float>(fr.c.z());
        rh.ray.dir_x = static_cast<float>(dir.x());
        rh.ray.dir_y = static_cast<float>(dir.y());
        rh.ray.dir_z = static_cast<float>(dir.z());
        rh.ray.tnear = static_cast<float>(options.min_depth);  // t is the z-depth (see ray())
        rh.ray.tfar = static_cast<float>(options.max_depth);
        rh.ray.time = 0;
        rh.ray.mask = 0xFFFFFFFFu;
        rh.ray.id = 0;
        rh.ray.flags = 0;
        rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
        rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
        rtcIntersect1(es.scene, &ctx, &rh);
        if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) continue;
        Eigen::Vector3d ng(rh.hit.Ng_x, rh.hit.Ng_y, rh.hit.Ng_z);
        const double len = ng.norm();
        if (!(len > 0)) continue;
        ng /= len;
        const Eigen::Vector3d u = dir.normalized();
        double c = ng.dot(u);
        if (options.drop_back_face_hits) {
          // The mesh's own orientation (counter-clockwise = outside), not Embree's Ng
          // convention: a hit on a triangle's back is the inside of an open garment.
          const Mesh& hm = *es.by_geom_id[rh.hit.geomID];
          const auto tri = hm.F.row(rh.hit.primID);
          const Eigen::Vector3d own = (hm.V.row(tri(1)) - hm.V.row(tri(0)))
                                          .cross(hm.V.row(tri(2)) - hm.V.row(tri(0)))
                                          .transpose();
          if (own.dot(dir) > 0) continue;  // the return is discarded; the sheet still occludes
        }
        if (c > 0) ng = -ng;  // face the camera
        c = std::abs(c);
        if (c < min_cos) continue;  // grazing return lost
        const std::size_t idx = static_cast<std::size_t>(y) * cam.width + x;
        dm.depth[idx] = rh.ray.tfar;
        dm.normal[idx] = ng.cast<float>();
      }
    }
  }
  return maps;
}

Mesh fuse_depth_maps(const std::vector<DepthMap>& maps, const ScannerOptions& options,
                     ScanResult* result) {
  check_options(options);
  static std::once_flag vdb_init;
  std::call_once(vdb_init, [] { openvdb::initialize(); });

  const double vs = options.voxel_size;
  const double trunc = truncation_of(options);
  const float ftrunc = static_cast<float>(trunc);
  const auto t_fuse = Clock::now();

  std::vector<CameraFrame> frames;
  for (const DepthMap& dm : maps) {
    frames.emplace_back(dm.camera);
    const std::size_t n = static_cast<std::size_t>(dm.camera.width) * dm.camera.height;
    if (dm.depth.size() != n || dm.normal.size() != n)
      throw InvalidInput("fuse_depth_maps: depth map size does not match its camera's image");
  }

  // The TSDF grid: voxel (i,j,k) sits at world (i,j,k)·vs. Background +trunc ("free, far from
  // any surface"); a voxel is active iff it was observed (fused weight > 0), like KinectFusion's
  // weight-zero test.
  auto grid = openvdb::FloatGrid::create(ftrunc);
  grid->setTransform(openvdb::math::Transform::createLinearTransform(vs));
  grid->setGridClass(openvdb::GRID_LEVEL_SET);
  auto& tree = grid->tree();

  // 1. Narrow band topology: the voxel of every hit, dilated by the truncation distance. This
  //    keeps memory proportional to the observed surface area, not to the bounding volume.
  std::size_t hits = 0;
  {
    auto acc = grid->getAccessor();
    for (std::size_t m = 0; m < maps.size(); ++m) {
      const DepthMap& dm = maps[m];
      const CameraFrame& fr = frames[m];
      for (int y = 0; y < fr.height; ++y)
        for (int x = 0; x < fr.width; ++x) {
          const float d = dm.depth[static_cast<std::size_t>(y) * fr.width + x];
          if (!std::isfinite(d)) continue;
          ++hits;
          const Eigen::Vector3d p = fr.c + static_cast<double>(d) * fr.ray(x, y);
          acc.setValueOn(openvdb::Coord(static_cast<int>(std::lround(p.x() / vs)),
                                        static_cast<int>(std::lround(p.y() / vs)),
                                        static_cast<int>(std::lround(p.z() / vs))),
                         ftrunc);
        }
    }
  }
  const int band = static_cast<int>(std::ceil(trunc / vs)) + 1;
  openvdb::tools::dilateActiveValues(tree, band, openvdb::tools::NN_FACE_EDGE_VERTEX,
                                     openvdb::tools::IGNORE_TILES);

  // 2. Integration. Per voxel x and depth map: the pixel x projects to, its hit p and normal n
  //    (facing the camera); the point-to-plane signed distance n·(x − p) is exact for planar
  //    surfaces, unlike the projective (along-ray) distance, which overestimates it by 1/cos θ.
  //    Observations behind the surface by more than the truncation are occlusion (skipped);
  //    observations in front by more than the truncation are free space outside the band
  //    (skipped: the band is only where the surface is). Each observation is weighted by cos θ
  //    (grazing returns are less reliable). The weighted running average of Curless & Levoy
  //    (D ← (W D + w d)/(W + w), W ← W + w) over all maps equals the weighted mean computed here
  //    in one pass per voxel, in map order (deterministic).
  std::vector<openvdb::FloatTree::LeafNodeType*> leaves;
  leaves.reserve(tree.leafCount());
  for (auto it = tree.beginLeaf(); it; ++it) leaves.push_back(it.getLeaf());
  const double max_offset = 2.0 * trunc;  // hit must be near the voxel (silhouettes)
  const double behind = behind_truncation_of(options);
  const double wfree = options.free_space_weight;
  std::size_t observed = 0;
#pragma omp parallel for schedule(dynamic, 8) reduction(+ : observed)
  for (std::size_t li = 0; li < leaves.size(); ++li) {
    auto* leaf = leaves[li];
    for (auto it = leaf->beginValueOn(); it; ++it) {
      const openvdb::Coord ijk = it.getCoord();
      const Eigen::Vector3d xw(ijk.x() * vs, ijk.y() * vs, ijk.z() * vs);
      double wsum = 0, dsum = 0;
      for (std::size_t m = 0; m < maps.size(); ++m) {
        const CameraFrame& fr = frames[m];
        int px = 0, py = 0;
        double z = 0;
        if (!fr.project(xw, px, py, z)) continue;
        const std::size_t idx = static_cast<std::size_t>(py) * fr.width + px;
        const float d = maps[m].depth[idx];
        if (!std::isfinite(d)) {
          // The pixel's ray passes the voxel and hits nothing: free space (KinectFusion carves).
          if (z >= options.min_depth && z <= options.max_depth)
            wsum += wfree, dsum += wfree * trunc;
          continue;
        }
        const Eigen::Vector3d dir = fr.ray(px, py);
        const double along = (static_cast<double>(d) - z) * dir.norm();  // > 0: voxel in front
        const Eigen::Vector3d p = fr.c + static_cast<double>(d) * dir;
        if ((xw - p).norm() <= max_offset) {
          const Eigen::Vector3d n = maps[m].normal[idx].cast<double>();
          const double sdf = n.dot(xw - p);
          if (sdf <= trunc) {
            if (sdf < -behind) continue;
            // cos θ weight (n faces the camera); behind the surface the weight ramps down to 0
            // at −behind (Curless & Levoy): a voxel just behind an edge is often free space
            // seen by other cameras, whose votes must win.
            double w = -n.dot(dir.normalized());
            if (sdf < 0) w *= 1.0 + sdf / behind;
            wsum += w;
            dsum += w * sdf;
            continue;
          }
        }
        if (along > trunc) wsum += wfree, dsum += wfree * trunc;  // free space in front
      }
      if (wsum > 0) {
        it.setValue(static_cast<float>(dsum / wsum));
        ++observed;
      } else {
        leaf->setValueOff(it.pos(), ftrunc);
      }
    }
  }
  tree.prune();
  const double fusion_seconds = seconds_since(t_fuse);

  // 3. Extraction. OpenVDB's volumeToMesh (adaptivity 0) puts one point in every cell (the cube
  //    between eight voxel centres) that the zero level set crosses and one quad per crossed
  //    voxel edge. It reads unobserved voxels as the background +trunc, so it also emits a
  //    spurious sheet where observed inside (negative) voxels meet unobserved ones at the back
  //    of the band; keeping only polygons whose every point lies in a cell with all eight voxels
  //    observed removes exactly those (KinectFusion extracts only between weighted voxels), so
  //    unseen regions stay holes instead of being closed by the band's back side.
  const auto t_extract = Clock::now();
  std::vector<openvdb::Vec3s> points;
  std::vector<openvdb::Vec3I> tris;
  std::vector<openvdb::Vec4I> quads;
  openvdb::tools::volumeToMesh(*grid, points, tris, quads, 0.0, 0.0, false);

  const auto cacc = grid->getConstAccessor();
  std::vector<char> point_ok(points.size(), 0);
  std::vector<Eigen::Vector3d> point_normal(points.size(), Eigen::Vector3d::Zero());
  for (std::size_t i = 0; i < points.size(); ++i) {
    const Eigen::Vector3d q(points[i].x() / vs, points[i].y() / vs, points[i].z() / vs);
    const openvdb::Coord c0(static_cast<int>(std::floor(q.x())),
                            static_cast<int>(std::floor(q.y())),
                            static_cast<int>(std::floor(q.z())));
    bool ok = true;
    std::array<double, 8> val{};
    for (int k = 0; k < 8 && ok; ++k) {
      const openvdb::Coord ck = c0.offsetBy(k & 1, (k >> 1) & 1, (k >> 2) & 1);
      float v = 0;
      ok = cacc.probeValue(ck, v);
      val[static_cast<std::size_t>(k)] = v;
    }
    if (!ok) continue;
    point_ok[i] = 1;
    // Outward normal: gradient of the trilinear interpolant of the TSDF inside the cell (the
    // TSDF grows outwards, so its gradient points out of the object).
    const double fx = q.x() - c0.x(), fy = q.y() - c0.y(), fz = q.z() - c0.z();
    Eigen::Vector3d g = Eigen::Vector3d::Zero();
    for (int k = 0; k < 8; ++k) {
      const double ax = (k & 1) ? fx : 1 - fx, ay = ((k >> 1) & 1) ? fy : 1 - fy,
                   az = ((k >> 2) & 1) ? fz : 1 - fz;
      const double sx = (k & 1) ? 1 : -1, sy = ((k >> 1) & 1) ? 1 : -1,
                   sz = ((k >> 2) & 1) ? 1 : -1;
      const double v = val[static_cast<std::size_t>(k)];
      g += v * Eigen::Vector3d(sx * ay * az, ax * sy * az, ax * ay * sz);
    }
    point_normal[i] = g;
  }

  // Triangles (quads split along the shorter diagonal) with all points in observed cells.
  std::vector<std::array<int, 3>> faces;
  auto P = [&](unsigned i) { return Eigen::Vector3d(points[i].x(), points[i].y(), points[i].z()); };
  for (const auto& q : quads) {
    if (!point_ok[q[0]] || !point_ok[q[1]] || !point_ok[q[2]] || !point_ok[q[3]]) continue;
    // OpenVDB orders level-set polygons clockwise seen from outside; flip to counter-clockwise.
    if ((P(q[0]) - P(q[2])).squaredNorm() <= (P(q[1]) - P(q[3])).squaredNorm()) {
      faces.push_back({static_cast<int>(q[0]), static_cast<int>(q[2]), static_cast<int>(q[1])});
      faces.push_back({static_cast<int>(q[0]), static_cast<int>(q[3]), static_cast<int>(q[2])});
    } else {
      faces.push_back({static_cast<int>(q[0]), static_cast<int>(q[3]), static_cast<int>(q[1])});
      faces.push_back({static_cast<int>(q[1]), static_cast<int>(q[3]), static_cast<int>(q[2])});
    }
  }
  for (const auto& t : tris) {
    if (!point_ok[t[0]] || !point_ok[t[1]] || !point_ok[t[2]]) continue;
    faces.push_back({static_cast<int>(t[0]), static_cast<int>(t[2]), static_cast<int>(t[1])});
  }

  // Connected components over the kept faces; drop those with fewer than min_component_faces.
  Mesh raw;
  raw.V.resize(static_cast<Eigen::Index>(points.size()), 3);
  for (std::size_t i = 0; i < points.size(); ++i)
    raw.V.row(static_cast<Eigen::Index>(i)) = P(static_cast<unsigned>(i));
  raw.F.resize(static_cast<Eigen::Index>(faces.size()), 3);
  for (std::size_t f = 0; f < faces.size(); ++f)
    for (int k = 0; k < 3; ++k)
      raw.F(static_cast<Eigen::Index>(f), k) = faces[f][static_cast<std::size_t>(k)];
  raw.N.resize(raw.V.rows(), 3);
  for (std::size_t i = 0; i < points.size(); ++i) {
    const double len = point_normal[i].norm();
    const Eigen::Vector3d n =
        len > 0 ? Eigen::Vector3d(point_normal[i] / len) : Eigen::Vector3d::Zero();
    raw.N.row(static_cast<Eigen::Index>(i)) = n.transpose();
  }
  int ncomp = 0;
  const Eigen::VectorXi comp = connected_components(raw.F, raw.V.rows(), &ncomp);
  std::vector<int> comp_faces(static_cast<std::size_t>(ncomp), 0);
  for (Eigen::Index f = 0; f < raw.F.rows(); ++f)
    ++comp_faces[static_cast<std::size_t>(comp(raw.F(f, 0)))];
  std::vector<int> keep;
  keep.reserve(static_cast<std::size_t>(raw.F.rows()));
  for (Eigen::Index f = 0; f < raw.F.rows(); ++f)
    if (comp_faces[static_cast<std::size_t>(comp(raw.F(f, 0)))] >=
        std::max(1, options.min_component_faces))
      keep.push_back(static_cast<int>(f));
  int kept = 0, dropped = 0;
  for (int c : comp_faces) {
    if (c == 0) continue;  // isolated vertex (point in an unobserved cell or unused)
    (c >= std::max(1, options.min_component_faces) ? kept : dropped)++;
  }
  Mesh out = submesh(raw, keep);

  if (result) {
    result->num_cameras = static_cast<int>(maps.size());
    result->num_rays = 0;
    for (const DepthMap& dm : maps) result->num_rays += dm.depth.size();
    result->num_hits = hits;
    result->active_voxels = observed;
    result->grid_memory_bytes = static_cast<std::size_t>(tree.memUsage());
    result->components_kept = kept;
    result->components_dropped = dropped;
    result->fusion_seconds = fusion_seconds;
    result->extraction_seconds = seconds_since(t_extract);
  }
  return out;
}

ScanResult scan(const std::vector<Mesh>& meshes, const ScannerOptions& options) {
  check_options(options);
  Eigen::Index nv = 0;
  for (const Mesh& m : meshes) nv += m.V.rows();
  if (nv == 0) throw InvalidInput("scan: no vertices in the meshes to scan");
  Vertices all(nv, 3);
  nv = 0;
  for (const Mesh& m : meshes) {
    all.middleRows(nv, m.V.rows()) = m.V;
    nv += m.V.rows();
  }
  const std::vector<Camera> cams = scanner_cameras(bounding_box(all), options);
  ScanResult r;
  const auto t0 = Clock::now();
  const std::vector<DepthMap> maps = render_depth_maps(meshes, cams, options);
  const double raycast = seconds_since(t0);
  r.scan = fuse_depth_maps(maps, options, &r);
  r.raycast_seconds = raycast;
  return r;
}

Eigen::VectorXd signed_distances(const Vertices& points, const Mesh& surface) {
  check_mesh(surface, "signed_distances: surface");
  if (surface.F.rows() == 0) throw InvalidInput("signed_distances: surface has no faces");
  EmbreeScene es({&surface});
  // Side test with the normal interpolated (barycentrically) from the vertex normals at the
  // closest point: it is the same whichever of several equally close faces the query returns
  // (a shared vertex or edge), so the sign is deterministic and continuous over the surface.
  const Normals vn = surface.has_normals() ? surface.N : vertex_normals(surface.V, surface.F);
  Eigen::VectorXd out(points.rows());
#pragma omp parallel for schedule(dynamic, 64)
  for (Eigen::Index i = 0; i < points.rows(); ++i) {
    PointQueryData d;
    d.mesh = &surface;
    d.p = points.row(i).transpose();
    RTCPointQuery q;
    q.x = static_cast<float>(d.p.x());
    q.y = static_cast<float>(d.p.y());
    q.z = static_cast<float>(d.p.z());
    q.time = 0;
    q.radius = std::numeric_limits<float>::infinity();
    RTCPointQueryContext ctx;
    rtcInitPointQueryContext(&ctx);
    rtcPointQuery(es.scene, &q, &ctx, point_query_callback, &d);
    const auto& F = surface.F;
    const int f = d.face;
    const Eigen::Vector3d A = surface.V.row(F(f, 0)), B = surface.V.row(F(f, 1)),
                          C = surface.V.row(F(f, 2));
    const Eigen::Vector3d cr = (B - A).cross(C - A);
    const double area2 = cr.squaredNorm();
    Eigen::Vector3d n = cr;
    if (area2 > 0) {
      const double wa = (C - B).cross(d.closest - B).dot(cr) / area2;
      const double wb = (A - C).cross(d.closest - C).dot(cr) / area2;
      n = wa * vn.row(F(f, 0)).transpose() + wb * vn.row(F(f, 1)).transpose() +
          (1 - wa - wb) * vn.row(F(f, 2)).transpose();
    }
    out(i) = (d.p - d.closest).dot(n) >= 0 ? d.best : -d.best;
  }
  return out;
}

std::vector<char> visible_points(const Vertices& points, const std::vector<DepthMap>& maps,
                                 double tolerance) {
  std::vector<CameraFrame> frames;
  for (const DepthMap& dm : maps) frames.emplace_back(dm.camera);
  std::vector<char> seen(static_cast<std::size_t>(points.rows()), 0);
#pragma omp parallel for schedule(static)
  for (Eigen::Index i = 0; i < points.rows(); ++i) {
    const Eigen::Vector3d x = points.row(i).transpose();
    for (std::size_t m = 0; m < maps.size() && !seen[static_cast<std::size_t>(i)]; ++m) {
      int px = 0, py = 0;
      double z = 0;
      if (!frames[m].project(x, px, py, z)) continue;
      const float d = maps[m].depth[static_cast<std::size_t>(py) * frames[m].width + px];
      if (std::isfinite(d) && std::abs(static_cast<double>(d) - z) <= tolerance)
        seen[static_cast<std::size_t>(i)] = 1;
    }
  }
  return seen;
}

double fraction_inside(const Vertices& points, const Mesh& surface, double tolerance) {
  if (points.rows() == 0) throw InvalidInput("fraction_inside: no points");
  const Eigen::VectorXd sd = signed_distances(points, surface);
  return static_cast<double>((sd.array() <= tolerance).count()) /
         static_cast<double>(points.rows());
}

}  // namespace bodyshape
