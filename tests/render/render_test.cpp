#include "bodyshape/render/render.h"

#include <gtest/gtest.h>

#include "bodyshape/core/error.h"
#include "bodyshape/io/atomic_file.h"
#include "bodyshape/landmarks/landmarks.h"
#include "bodyshape/mesh/primitives.h"
#include "bodyshape/synth/subject.h"
#include "test_util.h"

namespace bodyshape {
namespace {

RenderItem item_of(const Mesh& m, Eigen::Vector3f color, float opacity = 1.0f) {
  return RenderItem{m.V, m.F, color, opacity};
}

bool is_background(const Image& img, int x, int y) {
  const auto* p = &img.rgb[(size_t(y) * size_t(img.width) + size_t(x)) * 3];
  return p[0] == 255 && p[1] == 255 && p[2] == 255;
}

TEST(Render, SphereCoversTheExpectedDiscAndIsShaded) {
  RenderOptions opt;
  opt.views = {RenderView::kFront};
  opt.view_width = opt.view_height = 200;
  const Image img = render_meshes({item_of(icosphere(1.0, 4), {1, 0, 0})}, {}, opt);
  ASSERT_EQ(img.width, 200);
  // The sphere fills 88 % of the view: a disc of radius 88 px about the centre.
  int inside_hits = 0, inside = 0, outside_hits = 0, outside = 0;
  for (int y = 0; y < 200; ++y) {
    for (int x = 0; x < 200; ++x) {
      const double r = std::hypot(x + 0.5 - 100, y + 0.5 - 100);
      if (r < 85) {
        ++inside;
        inside_hits += !is_background(img, x, y);
      }
      if (r > 91) {
        ++outside;
        outside_hits += !is_background(img, x, y);
      }
    }
  }
  EXPECT_EQ(inside_hits, inside);
  EXPECT_EQ(outside_hits, 0);
  // Lambert: the centre faces the camera (bright), the rim is darker.
  const auto* c = &img.rgb[(100 * 200 + 100) * 3];
  const auto* rim = &img.rgb[(100 * 200 + 100 + 84) * 3];
  EXPECT_GT(c[0], rim[0]);
  EXPECT_EQ(c[1], 0);
}

TEST(Render, NearerOpaqueSurfaceWinsAndTransparencyBlends) {
  RenderOptions opt;
  opt.views = {RenderView::kFront};
  opt.view_width = opt.view_height = 100;
  // A red box behind (z in [-2,-1]) and a green one in front (z in [1,2]), same x/y extent.
  Mesh back = box({-1, -1, -2}, {1, 1, -1});
  Mesh front = box({-1, -1, 1}, {1, 1, 2});
  Image img = render_meshes({item_of(back, {1, 0, 0}), item_of(front, {0, 1, 0})}, {}, opt);
  const auto* p = &img.rgb[(50 * 100 + 50) * 3];
  EXPECT_EQ(p[0], 0);
  EXPECT_GT(p[1], 200);
  // Make the front box half transparent: the centre becomes a mix of red and green.
  img = render_meshes({item_of(back, {1, 0, 0}), item_of(front, {0, 1, 0}, 0.5f)}, {}, opt);
  p = &img.rgb[(50 * 100 + 50) * 3];
  EXPECT_GT(p[0], 100);
  EXPECT_GT(p[1], 100);
}

TEST(Render, SideViewSeesDepthAndMarkersAreDrawn) {
  RenderOptions opt;
  opt.views = {RenderView::kFront, RenderView::kLeft};
  opt.view_width = 100;
  opt.view_height = 100;
  // A thin slab, wide in x: from the front it fills the width, from the side it is a thin line.
  const Mesh slab = box({-1, -1, -0.05}, {1, 1, 0.05});
  RenderMarker m;
  m.position = {0.5, 0.5, 0.05};
  m.color = {0, 0, 1};
  const Image img = render_meshes({item_of(slab, {0.8f, 0.8f, 0.8f})}, {m}, opt);
  EXPECT_EQ(img.width, 200);
  int front_cols = 0, side_cols = 0;
  for (int x = 0; x < 100; ++x) front_cols += !is_background(img, x, 50);
  for (int x = 100; x < 200; ++x) side_cols += !is_background(img, x, 50);
  EXPECT_GT(front_cols, 80);
  EXPECT_LT(side_cols, 12);
  // Marker at (0.5, 0.5) in the front panel: 44 px right and up of the centre (scale 88/2).
  const auto* p = &img.rgb[(size_t(50 - 22) * 200 + 50 + 22) * 3];
  EXPECT_EQ(p[0], p[1]);
  EXPECT_GT(p[2], 200);
}

TEST(Render, BadInputAndPngFile) {
  EXPECT_THROW(render_meshes({}, {}), InvalidInput);
  Mesh bad = icosphere(1, 0);
  bad.F(0, 0) = 99;
  EXPECT_THROW(render_meshes({item_of(bad, {1, 1, 1})}, {}), InvalidInput);
  testing::TempDir dir;
  RenderOptions opt;
  opt.title = "sphere";
  const Image img = render_meshes({item_of(icosphere(1, 2), {0.5f, 0.5f, 1})}, {}, opt);
  write_png(dir / "a.png", img);
  const std::string bytes = read_text_file(dir / "a.png");
  ASSERT_GT(bytes.size(), 8u);
  EXPECT_EQ(bytes.substr(1, 3), "PNG");
}

// The demo's picture: the 14 landmarks of a body in the proxy topology, front and left side, at
// the default size, with a title. No two labels overlap, none covers a marker or the title, and
// all lie inside their panel (the side view puts the left and right labels on one spot).
TEST(Render, LandmarkLabelsOfTheDemoPictureNeitherOverlapNorLeaveTheirPanel) {
  const BodyFactory factory(testing::makehuman_dir());
  const RiggedTemplate t =
      subject_template(factory, make_subject(factory, ShapeParameters{}), "proxy:female1605");
  std::vector<RenderMarker> markers;
  for (int k = 0; k < kNumLandmarks; ++k)
    markers.push_back({t.V.row(t.landmark_vertex[size_t(k)]).transpose(),
                       {0.9f, 0.1f, 0.1f},
                       std::string(kLandmarkNames[size_t(k)])});
  RenderOptions o;
  o.title = "subject 0, standard posture, 14 landmarks";
  const Image img = render_meshes({RenderItem{t.V, t.F, {0.85f, 0.68f, 0.55f}, 1.0f}}, markers, o);
  ASSERT_EQ(img.labels.size(), 2u * kNumLandmarks);
  // The title's extent, from a picture of it alone (the body starts lower, below the margin).
  const Image plain = render_meshes({RenderItem{t.V, t.F, {0.85f, 0.68f, 0.55f}, 1.0f}}, {}, o);
  PixelBox title{8, 8, 0, 0};
  for (int y = 0; y < 32; ++y)
    for (int x = 0; x < o.view_width; ++x)
      if (!is_background(plain, x, y)) {
        title.width = std::max(title.width, x + 1 - title.x);
        title.height = std::max(title.height, y + 1 - title.y);
      }
  ASSERT_GT(title.width, 100);
  for (size_t i = 0; i < img.labels.size(); ++i) {
    const PixelBox& a = img.labels[i];
    const int panel = i < size_t(kNumLandmarks) ? 0 : 1;
    EXPECT_GE(a.x, panel * o.view_width) << markers[i % kNumLandmarks].label;
    EXPECT_LE(a.x + a.width, (panel + 1) * o.view_width) << markers[i % kNumLandmarks].label;
    EXPECT_GE(a.y, 0);
    EXPECT_LE(a.y + a.height, o.view_height);
    EXPECT_GT(a.width, 20);
    if (panel == 0) EXPECT_FALSE(a.overlaps(title)) << markers[i].label;
    for (size_t j = i + 1; j < img.labels.size(); ++j)
      EXPECT_FALSE(a.overlaps(img.labels[j]))
          << markers[i % kNumLandmarks].label << " and " << markers[j % kNumLandmarks].label;
  }
}

TEST(Render, LabelsOfCrowdedMarkersAreSpreadApart) {
  // Three markers 2 px apart, and one at the right edge: four boxes, none overlapping, inside.
  const std::vector<Eigen::Vector2d> anchors = {{50, 50}, {52, 51}, {50, 53}, {99, 20}};
  const std::vector<Eigen::Vector2d> sizes(4, Eigen::Vector2d(40, 14));
  const std::vector<PixelBox> b = place_labels(anchors, sizes, 100, 100, 5);
  ASSERT_EQ(b.size(), 4u);
  for (size_t i = 0; i < b.size(); ++i) {
    EXPECT_GE(b[i].x, 0);
    EXPECT_LE(b[i].x + b[i].width, 100);
    for (size_t j = i + 1; j < b.size(); ++j) EXPECT_FALSE(b[i].overlaps(b[j])) << i << " " << j;
    for (const Eigen::Vector2d& a : anchors)  // no box hides a marker
      EXPECT_FALSE(a.x() > b[i].x && a.x() < b[i].x + b[i].width && a.y() > b[i].y &&
                   a.y() < b[i].y + b[i].height);
  }
  EXPECT_LT(b[3].x + b[3].width, 99);  // the edge marker's label went to its left
  EXPECT_THROW(place_labels(anchors, {}, 100, 100, 5), InvalidInput);
}

}  // namespace
}  // namespace bodyshape
