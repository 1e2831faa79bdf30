#include "bodyshape/render/render.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "bodyshape/core/error.h"
#include "bodyshape/io/atomic_file.h"
#include "bodyshape/mesh/topology.h"

extern "C" {
int stbi_write_png_to_func(void (*func)(void*, void*, int), void* context, int w, int h, int comp,
                           const void* data, int stride_in_bytes);
}
#include <stb/stb_easy_font.h>

namespace bodyshape {

namespace {

// View rotation: maps world coordinates to camera coordinates (x right, y up, z toward camera).
Eigen::Matrix3d view_rotation(RenderView v) {
  Eigen::Matrix3d R;
  switch (v) {
    case RenderView::kFront:
      R = Eigen::Matrix3d::Identity();
      break;
    case RenderView::kLeft:
      R << 0, 0, -1, 0, 1, 0, 1, 0, 0;
      break;  // camera at +X
    case RenderView::kBack:
      R << -1, 0, 0, 0, 1, 0, 0, 0, -1;
      break;
    case RenderView::kRight:
      R << 0, 0, 1, 0, 1, 0, -1, 0, 0;
      break;  // camera at −X
  }
  return R;
}

struct Panel {
  int x0, width, height;
  std::vector<float> depth;   // opaque z-buffer (larger z = nearer)
  std::vector<float> tdepth;  // nearest transparent fragment
  std::vector<Eigen::Vector3f> tcolor;
  std::vector<float> talpha;
};

struct Projector {
  Eigen::Matrix3d R;
  Eigen::Vector2d center;
  double scale;  // pixels per metre
  int width, height;
  Eigen::Vector3d operator()(const Eigen::Vector3d& p) const {
    const Eigen::Vector3d c = R * p;
    return {width / 2.0 + (c.x() - center.x()) * scale, height / 2.0 - (c.y() - center.y()) * scale,
            c.z()};
  }
};

void put(Image& img, int x, int y, const Eigen::Vector3f& c) {
  if (x < 0 || y < 0 || x >= img.width || y >= img.height) return;
  auto* p =
      &img.rgb[(static_cast<size_t>(y) * static_cast<size_t>(img.width) + static_cast<size_t>(x)) *
               3];
  for (int k = 0; k < 3; ++k)
    p[k] = static_cast<std::uint8_t>(std::clamp(c[k], 0.0f, 1.0f) * 255.0f + 0.5f);
}

Eigen::Vector3f get(const Image& img, int x, int y) {
  const auto* p =
      &img.rgb[(static_cast<size_t>(y) * static_cast<size_t>(img.width) + static_cast<size_t>(x)) *
               3];
  return {p[0] / 255.0f, p[1] / 255.0f, p[2] / 255.0f};
}

// Rasterises one item into a panel: barycentric scan of each triangle's pixel bounding box,
// normal interpolated from vertex normals, two-sided Lambert shading with a head light.
void raster(const RenderItem& item, const Projector& proj, Panel& panel, Image& img) {
  const Normals N = vertex_normals(item.V, item.F);
  std::vector<Eigen::Vector3d> P(static_cast<size_t>(item.V.rows()));
  for (Eigen::Index i = 0; i < item.V.rows(); ++i)
    P[static_cast<size_t>(i)] = proj(item.V.row(i).transpose());
  const bool opaque = item.opacity >= 1.0f;
  for (Eigen::Index f = 0; f < item.F.rows(); ++f) {
    const int ia = item.F(f, 0), ib = item.F(f, 1), ic = item.F(f, 2);
    const Eigen::Vector3d &a = P[static_cast<size_t>(ia)], &b = P[static_cast<size_t>(ib)],
                          &c = P[static_cast<size_t>(ic)];
    const double area = (b.x() - a.x()) * (c.y() - a.y()) - (c.x() - a.x()) * (b.y() - a.y());
    if (std::abs(area) < 1e-12) continue;
    const int xmin = std::max(0, static_cast<int>(std::floor(std::min({a.x(), b.x(), c.x()}))));
    const int xmax =
        std::min(panel.width - 1, static_cast<int>(std::ceil(std::max({a.x(), b.x(), c.x()}))));
    const int ymin = std::max(0, static_cast<int>(std::floor(std::min({a.y(), b.y(), c.y()}))));
    const int ymax =
        std::min(panel.height - 1, static_cast<int>(std::ceil(std::max({a.y(), b.y(), c.y()}))));
    for (int y = ymin; y <= ymax; ++y) {
      for (int x = xmin; x <= xmax; ++x) {
        const double px = x + 0.5, py = y + 0.5;
        const double w0 = ((b.x() - px) * (c.y() - py) - (c.x() - px) * (b.y() - py)) / area;
        const double w1 = ((c.x() - px) * (a.y() - py) - (a.x() - px) * (c.y() - py)) / area;
        const double w2 = 1.0 - w0 - w1;
        if (w0 < 0 || w1 < 0 || w2 < 0) continue;
        const float z = static_cast<float>(w0 * a.z() + w1 * b.z() + w2 * c.z());
        const size_t k =
            static_cast<size_t>(y) * static_cast<size_t>(panel.width) + static_cast<size_t>(x);
        if (opaque ? z <= panel.depth[k] : z <= panel.tdepth[k]) continue;
        Eigen::Vector3d n =
            w0 * N.row(ia).transpose() + w1 * N.row(ib).transpose() + w2 * N.row(ic).transpose();
        n = proj.R * n;
        const double len = n.norm();
        const float lambert = len > 0 ? static_cast<float>(std::abs(n.z()) / len) : 0.5f;
        const Eigen::Vector3f col = item.color * (0.25f + 0.75f * lambert);
        if (opaque) {
          panel.depth[k] = z;
          put(img, panel.x0 + x, y, col);
        } else {
          panel.tdepth[k] = z;
          panel.tcolor[k] = col;
          panel.talpha[k] = item.opacity;
        }
      }
    }
  }
}

void disc(Image& img, double cx, double cy, int r, const Eigen::Vector3f& color) {
  for (int dy = -r - 1; dy <= r + 1; ++dy) {
    for (int dx = -r - 1; dx <= r + 1; ++dx) {
      const double d = std::sqrt(double(dx * dx + dy * dy));
      if (d > r + 1) continue;
      put(img, static_cast<int>(cx) + dx, static_cast<int>(cy) + dy,
          d > r - 0.5 ? Eigen::Vector3f(0.1f, 0.1f, 0.1f) : color);
    }
  }
}

constexpr int kTextScale = 2;  // stb_easy_font's 1-pixel strokes drawn 2 × 2

// The box of a line of text in pixels, as text() draws it: from its origin to the far corner of
// the glyphs' strokes.
Eigen::Vector2d text_size(const std::string& s) {
  std::vector<char> buf(s.begin(), s.end());
  buf.push_back('\0');
  std::vector<float> quads(std::max<size_t>(s.size(), 1) * 270);
  unsigned char rgba[4] = {0, 0, 0, 255};
  const int nq = stb_easy_font_print(0, 0, buf.data(), rgba, quads.data(),
                                     static_cast<int>(quads.size() * sizeof(float)));
  float w = 0, h = 0;
  for (int q = 0; q < nq; ++q) {
    const float* v = &quads[static_cast<size_t>(q) * 16];
    w = std::max({w, v[0], v[8]});
    h = std::max({h, v[1], v[9]});
  }
  return {double(w) * kTextScale, double(h) * kTextScale};
}

// A 1-pixel line from a to b.
void line(Image& img, Eigen::Vector2d a, Eigen::Vector2d b, const Eigen::Vector3f& color) {
  const int steps = int(std::ceil((b - a).cwiseAbs().maxCoeff())) + 1;
  for (int i = 0; i <= steps; ++i) {
    const Eigen::Vector2d p = a + (b - a) * (double(i) / steps);
    put(img, int(std::lround(p.x())), int(std::lround(p.y())), color);
  }
}

// Text with stb_easy_font: it emits quads (4 vertices of x, y, z, rgba) that we fill.
void text(Image& img, float x, float y, const std::string& s, const Eigen::Vector3f& color) {
  std::vector<char> buf(s.begin(), s.end());
  buf.push_back('\0');
  std::vector<float> quads(static_cast<size_t>(std::max<size_t>(s.size(), 1)) * 270);
  unsigned char rgba[4] = {0, 0, 0, 255};
  const int nq = stb_easy_font_print(0, 0, buf.data(), rgba, quads.data(),
                                     static_cast<int>(quads.size() * sizeof(float)));
  constexpr int kScale = kTextScale;
  for (int q = 0; q < nq; ++q) {
    const float* v = &quads[static_cast<size_t>(q) * 16];
    const float qx0 = std::min(v[0], v[8]), qx1 = std::max(v[0], v[8]);
    const float qy0 = std::min(v[1], v[9]), qy1 = std::max(v[1], v[9]);
    for (int yy = static_cast<int>(qy0 * kScale); yy < static_cast<int>(qy1 * kScale); ++yy) {
      for (int xx = static_cast<int>(qx0 * kScale); xx < static_cast<int>(qx1 * kScale); ++xx) {
        put(img, static_cast<int>(x) + xx, static_cast<int>(y) + yy, color);
      }
    }
  }
}

}  // namespace

std::vector<PixelBox> place_labels(const std::vector<Eigen::Vector2d>& anchors,
                                   const std::vector<Eigen::Vector2d>& sizes, int width, int height,
                                   int marker_radius, const std::vector<PixelBox>& taken) {
  if (anchors.size() != sizes.size())
    throw InvalidInput("place_labels: " + std::to_string(anchors.size()) + " anchors but " +
                       std::to_string(sizes.size()) + " sizes");
  const double pad = 1, r = marker_radius + 1;
  std::vector<PixelBox> obstacles = taken;
  for (const Eigen::Vector2d& a : anchors)
    obstacles.push_back({a.x() - r, a.y() - r, 2 * r + 1, 2 * r + 1});
  std::vector<size_t> order(anchors.size());
  for (size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::stable_sort(order.begin(), order.end(),
                   [&](size_t a, size_t b) { return anchors[a].y() < anchors[b].y(); });
  std::vector<PixelBox> placed(anchors.size());
  for (const size_t i : order) {
    const Eigen::Vector2d& a = anchors[i];
    const double w = sizes[i].x(), h = sizes[i].y();
    PixelBox best;
    double best_cost = std::numeric_limits<double>::infinity();
    // Right, then left of the marker; level with it, then one line up, one down, two up, ...
    for (int step = 0; step <= 16 && best_cost > 0; ++step) {
      const double dy = (step % 2 == 1 ? -1 : 1) * double((step + 1) / 2) * (h + pad);
      for (const double side : {1.0, -1.0}) {
        const PixelBox c{side > 0 ? a.x() + r + 2 : a.x() - r - 2 - w, a.y() - h / 2 + dy, w, h};
        double cost = 0;
        if (c.x < 0 || c.y < 0 || c.x + w > width || c.y + h > height) cost += 1e6;
        const PixelBox grown{c.x - pad, c.y - pad, w + 2 * pad, h + 2 * pad};
        for (const PixelBox& o : obstacles) {
          if (!grown.overlaps(o)) continue;
          cost += (std::min(grown.x + grown.width, o.x + o.width) - std::max(grown.x, o.x)) *
                  (std::min(grown.y + grown.height, o.y + o.height) - std::max(grown.y, o.y));
        }
        cost += 1e-3 * std::abs(dy);  // among free places, the nearest
        if (cost < best_cost) {
          best_cost = cost;
          best = c;
        }
        if (cost < 1) break;
      }
      if (best_cost < 1) break;
    }
    best.x = std::clamp(best.x, 0.0, std::max(0.0, width - w));
    best.y = std::clamp(best.y, 0.0, std::max(0.0, height - h));
    placed[i] = best;
    obstacles.push_back(best);
  }
  return placed;
}

Image render_meshes(const std::vector<RenderItem>& items, const std::vector<RenderMarker>& markers,
                    const RenderOptions& options) {
  if (options.views.empty()) throw InvalidInput("render: no views requested");
  if (options.view_width < 16 || options.view_height < 16 || options.view_width > 8192 ||
      options.view_height > 8192) {
    throw InvalidInput("render: view size must be between 16 and 8192 pixels");
  }
  Eigen::Index total = 0;
  for (const auto& it : items) {
    if (it.F.size() > 0 && (it.F.minCoeff() < 0 || it.F.maxCoeff() >= it.V.rows())) {
      throw InvalidInput("render: a mesh has face indices out of range");
    }
    if (!it.V.allFinite()) throw InvalidInput("render: a mesh has non-finite vertex positions");
    total += it.F.rows();
  }
  if (total == 0) throw InvalidInput("render: nothing to draw (no faces)");

  Image img;
  img.width = options.view_width * static_cast<int>(options.views.size());
  img.height = options.view_height;
  img.rgb.resize(static_cast<size_t>(img.width) * static_cast<size_t>(img.height) * 3);
  for (int y = 0; y < img.height; ++y) {
    for (int x = 0; x < img.width; ++x) put(img, x, y, options.background);
  }

  // One scale for all panels: the largest extent over all views, with a 6 % margin.
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  Eigen::Vector3d hi = -lo;
  for (const auto& it : items) {
    if (it.V.rows() == 0) continue;
    lo = lo.cwiseMin(it.V.colwise().minCoeff().transpose());
    hi = hi.cwiseMax(it.V.colwise().maxCoeff().transpose());
  }
  const Eigen::Vector3d mid = 0.5 * (lo + hi), ext = (hi - lo).cwiseMax(1e-6);
  const double horiz = std::max(ext.x(), ext.z());
  const double scale = 0.88 * std::min(options.view_width / horiz, options.view_height / ext.y());

  for (size_t vi = 0; vi < options.views.size(); ++vi) {
    const Eigen::Matrix3d R = view_rotation(options.views[vi]);
    const Eigen::Vector3d cm = R * mid;
    const Projector proj{R, cm.head<2>(), scale, options.view_width, options.view_height};
    Panel panel{static_cast<int>(vi) * options.view_width,
                options.view_width,
                options.view_height,
                {},
                {},
                {},
                {}};
    const size_t n = static_cast<size_t>(panel.width) * static_cast<size_t>(panel.height);
    panel.depth.assign(n, -std::numeric_limits<float>::infinity());
    panel.tdepth = panel.depth;
    panel.tcolor.assign(n, Eigen::Vector3f::Zero());
    panel.talpha.assign(n, 0.0f);
    for (const auto& it : items) {
      if (it.opacity >= 1.0f) raster(it, proj, panel, img);
    }
    for (const auto& it : items) {
      if (it.opacity < 1.0f) raster(it, proj, panel, img);
    }
    for (int y = 0; y < panel.height; ++y) {
      for (int x = 0; x < panel.width; ++x) {
        const size_t k =
            static_cast<size_t>(y) * static_cast<size_t>(panel.width) + static_cast<size_t>(x);
        if (panel.talpha[k] > 0 && panel.tdepth[k] > panel.depth[k]) {
          const float a = panel.talpha[k];
          put(img, panel.x0 + x, y, a * panel.tcolor[k] + (1 - a) * get(img, panel.x0 + x, y));
        }
      }
    }
    std::vector<Eigen::Vector2d> anchors, sizes;
    std::vector<size_t> labelled;
    for (size_t k = 0; k < markers.size(); ++k) {
      const Eigen::Vector3d p = proj(markers[k].position);
      disc(img, panel.x0 + p.x(), p.y(), options.marker_radius, markers[k].color);
      if (!options.labels || markers[k].label.empty()) continue;
      anchors.push_back(p.head<2>());
      sizes.push_back(text_size(markers[k].label));
      labelled.push_back(k);
    }
    // The title's line is kept free in the first panel.
    std::vector<PixelBox> taken;
    if (vi == 0 && !options.title.empty()) {
      const Eigen::Vector2d t = text_size(options.title);
      taken.push_back({8, 8, t.x(), t.y()});
    }
    const std::vector<PixelBox> boxes =
        place_labels(anchors, sizes, panel.width, panel.height, options.marker_radius, taken);
    const Eigen::Vector3f ink(0.1f, 0.1f, 0.4f);
    for (size_t j = 0; j < boxes.size(); ++j) {
      PixelBox b = boxes[j];
      const Eigen::Vector2d a = anchors[j];
      // A label moved off its marker's level is joined to it by a line.
      if (a.y() < b.y || a.y() > b.y + b.height) {
        const double ex = a.x() < b.x ? b.x : b.x + b.width;
        const double ey = a.y() < b.y ? b.y : b.y + b.height;
        line(img, {panel.x0 + a.x(), a.y()}, {panel.x0 + ex, ey},
             Eigen::Vector3f(0.5f, 0.5f, 0.6f));
      }
      text(img, float(panel.x0 + b.x), float(b.y), markers[labelled[j]].label, ink);
      b.x += panel.x0;
      img.labels.push_back(b);
    }
  }
  if (!options.title.empty()) text(img, 8, 8, options.title, Eigen::Vector3f(0, 0, 0));
  return img;
}

void write_png(const std::filesystem::path& path, const Image& image) {
  if (image.width <= 0 || image.height <= 0 ||
      image.rgb.size() !=
          static_cast<size_t>(image.width) * static_cast<size_t>(image.height) * 3) {
    throw InvalidInput("write_png: " + path.string() + ": image size and pixel buffer disagree");
  }
  write_file_atomic(path, [&](std::ostream& out) {
    auto sink = [](void* ctx, void* data, int size) {
      static_cast<std::ostream*>(ctx)->write(static_cast<const char*>(data), size);
    };
    if (!stbi_write_png_to_func(sink, &out, image.width, image.height, 3, image.rgb.data(),
                                image.width * 3)) {
      throw IOError(path.string(), "PNG encoding failed");
    }
  });
}

}  // namespace bodyshape
