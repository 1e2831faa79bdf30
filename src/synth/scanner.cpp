// Virtual scanner (DESIGN §9): cameras, Embree 3 ray casting into depth maps, and the distance
// and visibility queries; the fusion of the maps is in tsdf_fusion.cpp. See scanner.h for the
// pipeline.
#include "bodyshape/synth/scanner.h"

#include <embree3/rtcore.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

#include "bodyshape/core/clock.h"
#include "bodyshape/core/error.h"
#include "bodyshape/mesh/simplify.h"
#include "synth/scanner_detail.h"

namespace bodyshape {

namespace {

using scanner_detail::CameraFrame;
using scanner_detail::check_camera;
using scanner_detail::check_options;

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
  if (decimation_seconds > 0)
    s << "; decimated from " << fused_vertices << " vertices in " << decimation_seconds << " s";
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
  r.fused_vertices = static_cast<std::size_t>(r.scan.V.rows());
  if (options.max_vertices > 0 && r.scan.V.rows() > options.max_vertices) {
    const auto t1 = Clock::now();
    r.scan = simplify(r.scan, options.max_vertices).mesh;
    r.decimation_seconds = seconds_since(t1);
  }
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
