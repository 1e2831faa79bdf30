// The fit folder's page of `bodyshape report`: measurements, per-frame distances as a chart,
// renders of the bodies over their scans.
#include <algorithm>
#include <cmath>
#include <optional>
#include <sstream>
#include <system_error>

#include "bodyshape/core/error.h"
#include "bodyshape/fit/scan_input.h"
#include "bodyshape/io/folder_path.h"
#include "bodyshape/io/mesh_io.h"
#include "bodyshape/io/plot.h"
#include "bodyshape/render/render.h"
#include "page.h"

// Renders are encoded with stb_image_write (Debian's libstb, as in render.cpp).
extern "C" {
int stbi_write_png_to_func(void (*func)(void*, void*, int), void* context, int w, int h, int comp,
                           const void* data, int stride_in_bytes);
}

namespace bodyshape::report_detail {

namespace {

std::string png_bytes(const Image& img) {
  std::string out;
  auto sink = [](void* ctx, void* data, int size) {
    static_cast<std::string*>(ctx)->append(static_cast<const char*>(data), size_t(size));
  };
  if (!stbi_write_png_to_func(sink, &out, img.width, img.height, 3, img.rgb.data(), img.width * 3))
    throw Error("report: PNG encoding of a render failed");
  return out;
}

// Where a frame's scan was looked for, and where it was found.
struct ScanLookup {
  std::optional<fs::path> found;
  bool outside = false;  // it exists, but outside the folders a scan may be read from
};

// A scan path of result.json is as given to `bodyshape fit` (relative to the folder it ran in).
// It is read only inside `scans` (ReportOptions::scans_dir) or the fit folder `dir`: tried
// relative to each, or as it is if absolute.
ScanLookup find_scan(const std::string& scan, const fs::path& dir, const fs::path& scans) {
  ScanLookup r;
  if (scan.empty()) return r;
  const fs::path p(scan);
  std::error_code ec;
  for (const fs::path& base : {scans, dir}) {
    const fs::path c = p.is_absolute() ? p : base / p;
    if (!fs::is_regular_file(c, ec)) continue;
    if (is_inside(c, base)) {
      r.found = c;
      return r;
    }
    r.outside = true;
  }
  return r;
}

const Eigen::Vector3f kBodyColor(0.85f, 0.68f, 0.55f);
const Eigen::Vector3f kScanColor(0.35f, 0.5f, 0.8f);

RenderOptions render_options(const ReportOptions& o) {
  RenderOptions ro;
  ro.views = {RenderView::kFront, RenderView::kLeft};
  ro.view_width = o.render_width;
  ro.view_height = o.render_height;
  return ro;
}

// A step's one-line summary in result.json (frames[i].posture_fit.summary, ...).
std::string summary(const ojson& frame, const char* step) {
  return frame.contains(step) && frame[step].is_object() ? str(frame[step], "summary") : "";
}

std::string mm(double metres) {
  return fixed(metres * 1000, 1);
}

}  // namespace

std::string fit_page(const ReportOptions& o, const ojson& res, ReportResult& r) {
  const fs::path result_file = o.dir / "result.json";
  Page p{{}, &r, &o};
  const ojson frames =
      res.contains("frames") && res["frames"].is_array() ? res["frames"] : ojson::array();
  for (const auto& f : frames) {
    if (!f.is_object() || !f.contains("index") || !f["index"].is_number_integer())
      throw IOError(result_file.string(), "malformed: a frame without an integer \"index\"");
  }
  const std::string method = str(res, "method", "ours");
  const int failed = int(num(res, "frames_failed"));

  p.heading(2, "Run");
  p.table({{"folder", folder_path(o.dir).string()},
           {"method", method == "sscape" ? "sscape (S-SCAPE baseline)" : method},
           {"mode", str(res, "mode")},
           {"model", str(res, "model")},
           {"frames", std::to_string(frames.size())},
           {"frames failed", std::to_string(failed)},
           {"units", str(res, "units", "m")}},
          false);

  if (res.contains("measurements") && res["measurements"].is_object()) {
    p.heading(2, "Body measurements (standard posture)");
    Rows rows{{"measurement", "cm"}};
    const ojson& m = res["measurements"];
    std::vector<std::string> keys{"height", "chest", "waist", "hip"};  // DESIGN §10's order
    for (const auto& [k, v] : m.items())
      if (std::find(keys.begin(), keys.end(), k) == keys.end()) keys.push_back(k);
    for (const auto& k : keys) {
      if (!m.contains(k)) continue;
      const ojson& v = m[k];
      rows.push_back({k, v.is_number() ? fixed(v.get<double>() * 100, 1) : v.dump()});
    }
    p.table(rows, true);
  }

  // Renders: the standard posture, then a few frames with their scans.
  std::vector<size_t> ok;
  for (size_t i = 0; i < frames.size(); ++i)
    if (str(frames[i], "status") == "ok") ok.push_back(i);
  std::vector<size_t> chosen;
  const size_t n = std::min(size_t(o.render_frames), ok.size());
  for (size_t k = 0; k < n; ++k) {
    const size_t at =
        n == 1 ? 0 : size_t(std::lround(double(k) * double(ok.size() - 1) / double(n - 1)));
    if (chosen.empty() || chosen.back() != ok[at]) chosen.push_back(ok[at]);
  }
  const int total_steps = 1 + int(chosen.size());
  int step = 0;
  auto progress = [&](const std::string& note) {
    if (o.progress) o.progress(step, total_steps, note);
    ++step;
  };

  p.heading(2, "Estimated body");
  {
    progress("standard posture");
    const fs::path body =
        path_inside(o.dir, str(res, "body_standard", "body_standard.ply"), result_file);
    std::error_code ec;
    if (!fs::is_regular_file(body, ec)) {
      p.warn("The estimated body " + body.string() + " is missing: not rendered.");
    } else {
      const Mesh m = read_mesh(body);
      const Image img =
          render_meshes({RenderItem{m.V, m.F, kBodyColor, 1.0f}}, {}, render_options(o));
      p.figure(data_uri("image/png", png_bytes(img)), "estimated body, standard posture",
               "The estimated body in the standard posture (" + body.filename().string() +
                   "), front and left side.",
               "render");
      ++r.renders;
    }
  }
  if (!chosen.empty()) {
    p.heading(2, "Frames with their scans");
    p.paragraph(
        "The estimated body in each frame's posture (opaque) with the scan it was fitted "
        "to drawn transparently over it; front and left side.",
        "note");
    p.open_gallery();
  }
  std::vector<std::string> frame_warnings;  // said after the gallery, not inside it
  for (const size_t i : chosen) {
    const ojson& f = frames[i];
    const int index = f["index"].get<int>();
    progress("frame " + std::to_string(index));
    std::vector<RenderItem> items;
    std::string caption = "Frame " + std::to_string(index);
    const fs::path mesh = path_inside(o.dir, str(f, "mesh", "frames/missing.ply"), result_file);
    std::error_code ec;
    if (fs::is_regular_file(mesh, ec)) {
      const Mesh m = read_mesh(mesh);
      items.push_back({m.V, m.F, kBodyColor, 1.0f});
      caption += ": " + fs::relative(mesh, o.dir).string();
    } else {
      frame_warnings.push_back("Frame " + std::to_string(index) + ": the estimated body " +
                               mesh.string() + " is missing.");
    }
    const std::string scan = str(f, "scan");
    const fs::path scans = o.scans_dir.empty() ? fs::current_path() : o.scans_dir;
    const ScanLookup lookup = find_scan(scan, o.dir, scans);
    if (const auto& found = lookup.found) {
      try {
        // As `bodyshape fit` reads it: units converted to metres, debris dropped.
        const PreparedScan s = prepare_scan(read_mesh(*found), found->string());
        items.push_back({s.mesh.V, s.mesh.F, kScanColor, o.scan_opacity});
        caption += " with scan " + scan;
      } catch (const Error& e) {
        frame_warnings.push_back("Frame " + std::to_string(index) + ": the scan " +
                                 found->string() + " could not be read (" + e.what() +
                                 "); the body is drawn alone.");
      }
    } else if (lookup.outside) {
      frame_warnings.push_back("Frame " + std::to_string(index) + ": the scan \"" + scan +
                               "\" lies outside " + scans.string() + " and " + o.dir.string() +
                               " and was not read (name its folder with --scans); the body is "
                               "drawn alone.");
    } else {
      frame_warnings.push_back("Frame " + std::to_string(index) + ": the scan \"" + scan +
                               "\" was not found (tried it relative to " + scans.string() +
                               " and to " + o.dir.string() + "); the body is drawn alone.");
    }
    if (items.empty()) continue;
    const Image img = render_meshes(items, {}, render_options(o));
    p.figure(data_uri("image/png", png_bytes(img)), "frame " + std::to_string(index), caption + ".",
             "render");
    ++r.renders;
  }
  if (!chosen.empty()) p.close_gallery();
  for (const auto& w : frame_warnings) p.warn(w);

  // Per-frame tables.
  if (!frames.empty()) {
    p.heading(2, "Frames");
    Rows rows{{"frame", "scan", "status", "landmarks", "snap (mm)", "mean distance (mm)",
               "p95 distance (mm)", "landmarks (s)", "posture (s)", "shape (s)", "restriction (s)",
               "total (s)"}};
    double stage[5] = {0, 0, 0, 0, 0};
    double sum_mean = 0;
    int n_ok = 0;
    for (const auto& f : frames) {
      const bool is_ok = str(f, "status") == "ok";
      const ojson sec =
          f.contains("seconds") && f["seconds"].is_object() ? f["seconds"] : ojson::object();
      const char* keys[5] = {"landmarks", "posture", "shape", "restriction", "total"};
      std::vector<std::string> row{std::to_string(f["index"].get<int>()),
                                   fs::path(str(f, "scan")).filename().string(),
                                   is_ok ? "ok" : "failed: " + str(f, "failure"),
                                   f.value("landmarks_given", false) ? "given" : "predicted",
                                   f.contains("landmark_snap") ? mm(num(f, "landmark_snap")) : "",
                                   is_ok ? mm(num(f, "mean_distance")) : "",
                                   is_ok ? mm(num(f, "p95_distance")) : ""};
      for (int s = 0; s < 5; ++s) {
        const double v = num(sec, keys[s]);
        stage[s] += v;
        row.push_back(fixed(v, 2));
      }
      if (is_ok) {
        sum_mean += num(f, "mean_distance");
        ++n_ok;
      }
      rows.push_back(std::move(row));
    }
    // Distance per frame: how the fit holds over the sequence (drift shows as a trend).
    Plot chart;
    chart.title = "Distance of the estimated body to the scan";
    chart.xlabel = "frame";
    chart.ylabel = "distance (mm)";
    chart.points = true;
    chart.legend = LegendPosition::kBelow;
    chart.width = 640;
    chart.height = 380;
    chart.series = {{"mean", {}, {}, {}}, {"95th percentile", {}, {}, {}}};
    double top = 0;
    for (const auto& f : frames) {
      if (str(f, "status") != "ok") continue;
      const double x = f["index"].get<double>(), mean = num(f, "mean_distance") * 1000,
                   p95 = num(f, "p95_distance") * 1000;
      if (!std::isfinite(x) || !std::isfinite(mean) || !std::isfinite(p95)) continue;
      chart.series[0].x.push_back(x);
      chart.series[0].y.push_back(mean);
      chart.series[1].x.push_back(x);
      chart.series[1].y.push_back(p95);
      top = std::max({top, mean, p95});
    }
    if (chart.series[0].x.size() >= 2) {
      // The distance axis from 0 up to the first nice tick above the data; whole frames on x.
      const double ystep = top > 0 ? nice_ticks(0, top, 5)[1] : 1.0;
      chart.ymax = std::max(ystep, std::ceil(top / ystep) * ystep);
      const auto [x0, x1] = std::minmax_element(chart.series[0].x.begin(), chart.series[0].x.end());
      const std::vector<double> xt = nice_ticks(*x0, *x1, 8);
      chart.xtics = xt.size() > 1 ? std::max(1.0, xt[1] - xt[0]) : 1.0;
      const std::string svg = plot_svg(chart);
      p.figure(data_uri("image/svg+xml", svg), "distance per frame",
               "Distance from every vertex of the estimated body to its nearest scan vertex, per "
               "frame that succeeded.",
               "plot svg chart");
      ++r.plots;
    }
    p.table(rows, true,
            "Distances: every vertex of the estimated body to its nearest scan vertex.");
    if (n_ok > 0)
      p.paragraph("Mean distance over the " + std::to_string(n_ok) +
                      " frames that succeeded: " + mm(sum_mean / n_ok) + " mm.",
                  "note");

    p.heading(2, "Time per stage");
    Rows t{{"stage", "total (s)", "per frame (s)"}};
    const char* names[5] = {"landmarks (step 1)", "posture (step 2)", "shape (step 3)",
                            "restriction (step 4)", "total"};
    for (int s = 0; s < 5; ++s)
      t.push_back({names[s], fixed(stage[s], 2), fixed(stage[s] / double(frames.size()), 2)});
    if (res.contains("shape") && res["shape"].is_object() && res["shape"].contains("seconds"))
      t.push_back(
          {"step 4 as a whole (shape.seconds)", fixed(num(res["shape"], "seconds"), 2), ""});
    p.table(t, true);

    p.heading(2, "Solver summaries per frame");
    Rows s{{"frame", "posture fit", "shape fit", "restriction"}};
    for (const auto& f : frames)
      s.push_back({std::to_string(f["index"].get<int>()), summary(f, "posture_fit"),
                   summary(f, "shape_fit"), str(f, "restriction")});
    p.table(s, true);
  }

  if (res.contains("shape") && res["shape"].is_object()) {
    p.heading(2, "Shape estimate");
    emit_json(p, res["shape"], "", 2);
  }
  return p.body;
}

}  // namespace bodyshape::report_detail
