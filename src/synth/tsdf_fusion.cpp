// The virtual scanner's fusion (DESIGN §9): depth maps into a truncated signed distance field on
// an OpenVDB grid, then the masked zero level set as a mesh. See scanner.h for the pipeline.
#include <algorithm>
#include <array>
#include <cmath>
#include <mutex>
#include <vector>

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
#include "bodyshape/mesh/topology.h"
#include "bodyshape/synth/scanner.h"
#include "synth/scanner_detail.h"

namespace bodyshape {

using scanner_detail::behind_truncation_of;
using scanner_detail::CameraFrame;
using scanner_detail::check_options;
using scanner_detail::truncation_of;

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

}  // namespace bodyshape
