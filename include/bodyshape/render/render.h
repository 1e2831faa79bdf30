// Pictures of meshes: a small software rasteriser (orthographic views, z-buffer, Lambert
// shading, transparency for a scan over a body, labelled markers) writing PNG files.
//
// Written by hand because it is small and self-contained: no Debian package offers headless
// mesh rendering to PNG without a GPU or an X server (the machines have neither); PNG encoding
// and the bitmap font come from Debian's stb package (stb_image_write, stb_easy_font).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "bodyshape/mesh/mesh.h"

namespace bodyshape {

/// One mesh to draw. Opaque items hide what is behind them; an item with opacity < 1 is blended
/// over the opaque image (its nearest surface per pixel).
struct RenderItem {
  Vertices V;                                                 ///< #V × 3, metres
  Faces F;                                                    ///< #F × 3
  Eigen::Vector3f color = Eigen::Vector3f(0.8f, 0.7f, 0.6f);  ///< RGB in [0,1]
  float opacity = 1.0f;                                       ///< 1 = opaque
};

/// A point to mark (drawn on top, a filled disc with a dark outline, optional text label).
struct RenderMarker {
  Eigen::Vector3d position = Eigen::Vector3d::Zero();  ///< metres
  Eigen::Vector3f color = Eigen::Vector3f(0.9f, 0.1f, 0.1f);
  std::string label;
};

/// Where the camera looks from: the body faces +Z and Y is up (DESIGN §2).
enum class RenderView {
  kFront,  ///< from +Z (the person's front)
  kLeft,   ///< from +X (the person's left side)
  kBack,   ///< from −Z
  kRight,  ///< from −X
};

struct RenderOptions {
  std::vector<RenderView> views = {RenderView::kFront, RenderView::kLeft};  ///< side by side
  int view_width = 480;                                                     ///< pixels per view
  int view_height = 800;                                                    ///< pixels per view
  int marker_radius = 5;                                                    ///< pixels
  bool labels = true;                                                       ///< draw marker labels
  std::string title;  ///< optional line of text at the top left
  Eigen::Vector3f background = Eigen::Vector3f(1, 1, 1);
};

/// A rectangle of an image in pixels: x to the right, y down from the top left corner.
struct PixelBox {
  double x = 0, y = 0, width = 0, height = 0;
  bool overlaps(const PixelBox& o) const {
    return x < o.x + o.width && o.x < x + width && y < o.y + o.height && o.y < y + height;
  }
};

/// An RGB image, row-major, 3 bytes per pixel.
struct Image {
  int width = 0;
  int height = 0;
  std::vector<std::uint8_t> rgb;
  /// Where render_meshes drew the marker labels (per panel, in marker order), image pixels.
  std::vector<PixelBox> labels;
};

/// Places text boxes of the given sizes near their anchors (marker centres) in a panel of
/// `width` × `height` pixels: each box goes right or left of its marker, moved up or down in
/// steps of its height where needed, so that no two boxes overlap, none covers another marker
/// (a disc of `marker_radius`) or a box of `taken`, and all stay inside the panel. Boxes are
/// placed from the top marker down. When a panel is too crowded for that, the box that overlaps
/// least is taken.
std::vector<PixelBox> place_labels(const std::vector<Eigen::Vector2d>& anchors,
                                   const std::vector<Eigen::Vector2d>& sizes, int width, int height,
                                   int marker_radius, const std::vector<PixelBox>& taken = {});

/// Renders all items into one image with one panel per view; every view frames the bounding
/// box of all items (so panels share a scale). Marker labels are placed by place_labels (a
/// label moved off its marker gets a leader line) and recorded in Image::labels. InvalidInput
/// if there is nothing to draw.
Image render_meshes(const std::vector<RenderItem>& items, const std::vector<RenderMarker>& markers,
                    const RenderOptions& options = {});

/// Writes a PNG atomically (IOError naming the file on failure).
void write_png(const std::filesystem::path& path, const Image& image);

}  // namespace bodyshape
