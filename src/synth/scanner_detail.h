// Private to the virtual scanner (DESIGN §9): the pinhole camera frame and the option checks
// shared by its ray casting (scanner.cpp) and its TSDF fusion (tsdf_fusion.cpp).
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <cstddef>
#include <string>

#include "bodyshape/core/error.h"
#include "bodyshape/synth/scanner.h"

namespace bodyshape::scanner_detail {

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

inline void check_camera(const Camera& cam, std::size_t i) {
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

inline void check_options(const ScannerOptions& o) {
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
  if (o.max_vertices != 0 && o.max_vertices < 100)
    throw InvalidInput(
        "ScannerOptions.max_vertices must be 0 (no decimation) or at least 100 (got " +
        std::to_string(o.max_vertices) + ")");
}

inline double truncation_of(const ScannerOptions& o) {
  return o.truncation > 0 ? o.truncation : 3.0 * o.voxel_size;
}
inline double behind_truncation_of(const ScannerOptions& o) {
  return o.behind_truncation > 0 ? o.behind_truncation : 2.0 * o.voxel_size;
}

}  // namespace bodyshape::scanner_detail
