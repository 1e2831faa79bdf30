// `bodyshape render`: pictures of meshes (a fitted body, a scan over it, landmarks) as PNG.
#include <iostream>
#include <sstream>

#include "bodyshape/core/error.h"
#include "bodyshape/io/mesh_io.h"
#include "bodyshape/landmarks/landmarks.h"
#include "bodyshape/render/render.h"
#include "commands.h"

namespace bodyshape::cli {
namespace {

RenderView parse_view(const std::string& s) {
  if (s == "front") return RenderView::kFront;
  if (s == "left") return RenderView::kLeft;
  if (s == "back") return RenderView::kBack;
  if (s == "right") return RenderView::kRight;
  throw InvalidInput("--views: unknown view \"" + s + "\" (front, left, back, right)");
}

const CommandRegistrar kRender(600, [](CLI::App& app) {
  struct Args {
    std::vector<std::string> meshes, scans, views{"front", "left"};
    std::string out, landmarks, title;
    int width = 480, height = 800;
    float scan_opacity = 0.35f;
  };
  auto args = std::make_shared<Args>();
  auto* cmd = app.add_subcommand("render",
                                 "Render meshes to a PNG: bodies shaded opaque, scans transparent "
                                 "over them, landmarks marked");
  cmd->add_option("meshes", args->meshes, "Body meshes (PLY/OBJ), drawn opaque")
      ->check(CLI::ExistingFile);
  cmd->add_option("--scan", args->scans,
                  "A scan mesh drawn transparent over the bodies (repeat for several)")
      ->allow_extra_args(false)
      ->check(CLI::ExistingFile);
  cmd->add_option("--landmarks", args->landmarks, "Landmark JSON file to mark (first frame)")
      ->check(CLI::ExistingFile);
  cmd->add_option("--out,-o", args->out, "Output PNG file")->required();
  cmd->add_option("--views", args->views,
                  "Views side by side, comma separated: front, left, back, right")
      ->delimiter(',')
      ->allow_extra_args(false)
      ->capture_default_str();
  cmd->add_option("--width", args->width, "Pixels per view")
      ->capture_default_str()
      ->check(CLI::Range(16, 4096));
  cmd->add_option("--height", args->height, "Pixels per view")
      ->capture_default_str()
      ->check(CLI::Range(16, 4096));
  cmd->add_option("--scan-opacity", args->scan_opacity, "Opacity of scans")
      ->check(finite_range(0.0, 1.0))
      ->capture_default_str();
  cmd->add_option("--title", args->title, "Text at the top left");
  cmd->callback([args] {
    if (args->meshes.empty() && args->scans.empty()) {
      throw InvalidInput("render: give at least one mesh or --scan");
    }
    static const Eigen::Vector3f kColors[] = {
        {0.85f, 0.68f, 0.55f}, {0.55f, 0.75f, 0.55f}, {0.6f, 0.6f, 0.85f}, {0.85f, 0.55f, 0.6f}};
    std::vector<RenderItem> items;
    for (size_t i = 0; i < args->meshes.size(); ++i) {
      const Mesh m = read_mesh(args->meshes[i]);
      items.push_back({m.V, m.F, kColors[i % 4], 1.0f});
    }
    for (const auto& s : args->scans) {
      const Mesh m = read_mesh(s);
      items.push_back({m.V, m.F, Eigen::Vector3f(0.35f, 0.5f, 0.8f), args->scan_opacity});
    }
    std::vector<RenderMarker> markers;
    if (!args->landmarks.empty()) {
      const auto frames = read_landmarks(args->landmarks);
      for (int k = 0; k < kNumLandmarks; ++k) {
        markers.push_back({frames[0].row(k).transpose(), Eigen::Vector3f(0.9f, 0.1f, 0.1f),
                           std::string(kLandmarkNames[size_t(k)])});
      }
    }
    RenderOptions opt;
    opt.views.clear();
    for (const auto& v : args->views) opt.views.push_back(parse_view(v));
    opt.view_width = args->width;
    opt.view_height = args->height;
    opt.title = args->title;
    write_png(args->out, render_meshes(items, markers, opt));
    std::cout << "wrote " << args->out << "\n";
  });
});

}  // namespace
}  // namespace bodyshape::cli
