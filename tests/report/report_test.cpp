#include "bodyshape/report/report.h"

#include <gtest/gtest.h>
#include <stb/stb_image.h>

#include <array>
#include <cstdio>
#include <fstream>
#include <sstream>

#include "bodyshape/core/error.h"
#include "bodyshape/fit/fit_io.h"
#include "bodyshape/io/atomic_file.h"
#include "bodyshape/io/mesh_io.h"
#include "bodyshape/io/plot.h"
#include "bodyshape/mesh/primitives.h"
#include "bodyshape/render/render.h"
#include "test_util.h"

namespace bodyshape {
namespace {

namespace fs = std::filesystem;
using testing::TempDir;

// --- Helpers ----------------------------------------------------------------------------------

// An independent base64 decoder (RFC 4648), so that the embedded files are checked byte for
// byte against the originals rather than against the encoder under test.
std::string base64_decode(const std::string& s) {
  static const std::string abc = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  unsigned bits = 0;
  int nbits = 0;
  for (const char c : s) {
    if (c == '=') break;
    const size_t v = abc.find(c);
    if (v == std::string::npos) throw std::runtime_error("bad base64 character");
    bits = (bits << 6) | unsigned(v);
    nbits += 6;
    if (nbits >= 8) {
      nbits -= 8;
      out += char((bits >> nbits) & 0xff);
    }
  }
  return out;
}

// Every src="..." and href="..." value of the page (a plain scan: std::regex recurses per
// character and overflows the stack on 100 kB data: URIs).
std::vector<std::string> attribute_values(const std::string& html, const std::string& name) {
  std::vector<std::string> out;
  const std::string key = " " + name + "=\"";
  for (size_t at = html.find(key); at != std::string::npos; at = html.find(key, at + 1)) {
    const size_t begin = at + key.size();
    const size_t end = html.find('"', begin);
    if (end == std::string::npos) break;
    out.push_back(html.substr(begin, end - begin));
  }
  return out;
}

// The payloads of the page's data: URIs of the given MIME type, decoded.
std::vector<std::string> embedded(const std::string& html, const std::string& mime) {
  std::vector<std::string> out;
  const std::string prefix = "data:" + mime + ";base64,";
  for (const auto& v : attribute_values(html, "src"))
    if (v.rfind(prefix, 0) == 0) out.push_back(base64_decode(v.substr(prefix.size())));
  return out;
}

size_t count(const std::string& s, const std::string& what) {
  size_t n = 0;
  for (size_t at = s.find(what); at != std::string::npos; at = s.find(what, at + 1)) ++n;
  return n;
}

// No reference outside the page: every src and href is a data: URI (or an in-page anchor), no
// stylesheet link, no script, no CSS url() other than data:.
void expect_self_contained(const std::string& html) {
  for (const auto& v : attribute_values(html, "src"))
    EXPECT_EQ(v.rfind("data:", 0), 0u) << v.substr(0, 80);
  for (const auto& v : attribute_values(html, "href"))
    EXPECT_TRUE(v.rfind("data:", 0) == 0 || v.rfind("#", 0) == 0) << v;
  EXPECT_EQ(html.find("<link"), std::string::npos);
  EXPECT_EQ(html.find("<script"), std::string::npos);
  EXPECT_EQ(html.find("url("), std::string::npos);
  EXPECT_EQ(html.find("http://"), std::string::npos);
  EXPECT_EQ(html.find("https://"), std::string::npos);
  // Every <img> has a src, and it is a data: URI.
  EXPECT_EQ(count(html, "<img "), count(html, "<img class=\""));
  EXPECT_EQ(count(html, "<img "), attribute_values(html, "src").size());
}

// A plot in pure red (#ff0000): a filled block and a thick line, on white, with axes and text.
// The browser test looks for its colour in the screenshot.
const char* kRedPlotSvg = R"(<?xml version="1.0" encoding="UTF-8" standalone="no"?>
<svg xmlns="http://www.w3.org/2000/svg" width="640" height="400" viewBox="0 0 640 400">
  <rect x="0" y="0" width="640" height="400" fill="white"/>
  <line x1="60" y1="350" x2="620" y2="350" stroke="black"/>
  <line x1="60" y1="350" x2="60" y2="20" stroke="black"/>
  <text x="300" y="390" font-size="14">distance (mm)</text>
  <rect x="100" y="100" width="200" height="150" fill="#ff0000"/>
  <polyline points="60,340 200,200 400,120 600,40" fill="none" stroke="#ff0000" stroke-width="6"/>
</svg>
)";

// A green sphere rendered to PNG (the PNG-only plot of the folder).
void write_green_png(const fs::path& file, int size = 160) {
  RenderOptions ro;
  ro.views = {RenderView::kFront};
  ro.view_width = ro.view_height = size;
  const Mesh s = icosphere(1.0, 3);
  write_png(file, render_meshes({RenderItem{s.V, s.F, Eigen::Vector3f(0, 1, 0), 1.0f}}, {}, ro));
}

// An evaluation folder as `bodyshape eval` writes one: metrics.json, CSV tables, plots.
void make_eval_folder(const fs::path& dir, bool with_red_plot = true) {
  fs::create_directories(dir);
  std::string distances = "[";
  for (int i = 0; i < 100; ++i) distances += (i ? "," : "") + std::to_string(i);
  distances += "]";
  write_text_atomic(dir / "metrics.json", R"({
  "experiment": "E1 <quick> & test",
  "quick": true,
  "note": "<script>alert(1)</script>",
  "methods": {"ours": {"mean": 0.0042, "std": 0.001}, "sscape": {"mean": 0.0061, "std": 0.002}},
  "distances": )" + distances + R"(,
  "per_frame": [{"frame": 0, "error": 0.5}, {"frame": 1, "error": 0.25}],
  "training": {"subjects": 4, "seconds": 12.5, "sizes": {"vertices": 1605, "faces": 3206}}
})");
  write_text_atomic(dir / "summary.csv",
                    "method,mean_mm,label\nours,4.2,\"<b>&\"\"x\"\"</b>\"\nsscape,6.1,plain\n");
  std::string big = "name,value\n";
  for (int i = 0; i < 500; ++i) big += "row" + std::to_string(i) + "," + std::to_string(i) + "\n";
  write_text_atomic(dir / "cdf_points.csv", big);
  if (with_red_plot) {
    write_text_atomic(dir / "cdf.svg", kRedPlotSvg);
    write_green_png(dir / "cdf.png", 40);  // the PNG twin of the SVG: the SVG is preferred
  }
  write_green_png(dir / "bars.png");
}

// --- Evaluation folders -----------------------------------------------------------------------

TEST(ReportEval, SelfContainedPageWithEveryTableAndPlot) {
  TempDir tmp;
  const fs::path dir = tmp / "e1";
  make_eval_folder(dir);
  ReportOptions o;
  o.dir = dir;
  const ReportResult r = write_report(o);
  EXPECT_EQ(r.kind, ReportKind::kEvaluation);
  EXPECT_EQ(r.out, dir / "report.html");
  EXPECT_EQ(r.plots, 2);  // cdf (svg + png twin) and bars (png)
  EXPECT_TRUE(r.complete());
  const std::string html = read_text_file(r.out);
  EXPECT_EQ(r.bytes, html.size());
  expect_self_contained(html);

  // The plots: the SVG byte for byte (not its PNG twin), and the PNG-only plot.
  const auto svgs = embedded(html, "image/svg+xml");
  ASSERT_EQ(svgs.size(), 1u);
  EXPECT_EQ(svgs[0], kRedPlotSvg);
  const auto pngs = embedded(html, "image/png");
  ASSERT_EQ(pngs.size(), 1u);
  EXPECT_EQ(pngs[0], read_text_file(dir / "bars.png"));
  EXPECT_NE(html.find("also as cdf.png"), std::string::npos);

  // The title from metrics.json, escaped.
  EXPECT_NE(html.find("<title>Evaluation report: E1 &lt;quick&gt; &amp; test</title>"),
            std::string::npos);
  // metrics.json: scalars, an object of objects as a method × statistic table, a long numeric
  // array summarised, an array of records as a table, nested objects as sub-sections.
  EXPECT_NE(html.find("<th>mean</th><th>std</th>"), std::string::npos);
  EXPECT_NE(html.find("<td>sscape</td><td class=\"num\">0.0061</td>"), std::string::npos);
  EXPECT_NE(html.find("100 numbers: min 0, mean 49.5, max 99"), std::string::npos);
  EXPECT_NE(html.find("<th>frame</th><th>error</th>"), std::string::npos);
  EXPECT_NE(html.find("<td class=\"num\">0.25</td>"), std::string::npos);
  EXPECT_NE(html.find("<h4>sizes</h4>"), std::string::npos);
  EXPECT_NE(html.find("<td class=\"num\">1605</td>"), std::string::npos);

  // The CSV tables: quoted fields parsed, HTML special characters escaped.
  EXPECT_NE(html.find("<th>method</th><th>mean_mm</th><th>label</th>"), std::string::npos);
  EXPECT_NE(html.find("<td>&lt;b&gt;&amp;&quot;x&quot;&lt;/b&gt;</td>"), std::string::npos);
  EXPECT_EQ(html.find("<b>&"), std::string::npos);
  EXPECT_NE(html.find("&lt;script&gt;alert(1)&lt;/script&gt;"), std::string::npos);
  // The long CSV is cut after max_table_rows rows, with a note.
  EXPECT_NE(html.find("<td>row59</td>"), std::string::npos);
  EXPECT_EQ(html.find("<td>row60</td>"), std::string::npos);
  EXPECT_NE(html.find("Showing the first 60 of 500 rows"), std::string::npos);
}

// Plots as `bodyshape eval` writes them (io/plot.h): NAME.svg only, with NAME.plot.csv beside
// it, and a table of the same stem (NAME.csv).
TEST(ReportEval, SvgOnlyPlotsWithTheirDataNamedInTheCaption) {
  TempDir tmp;
  const fs::path dir = tmp / "e4";
  fs::create_directories(dir);
  write_text_atomic(dir / "metrics.json", R"({"experiment": "E4"})");
  Plot line;
  line.title = "per frame";
  line.series = {{"ours", {1, 2, 3}, {4, 5, 6}, {}}};
  Plot bars;
  bars.title = "measurements";
  bars.categories = {"height", "waist"};
  bars.series = {{"ours", {}, {1, -1}, {0.5, 0.5}}};
  write_plot(line, dir, "e4_truth_error");
  write_plot(bars, dir, "e4_measurements");
  write_text_atomic(dir / "e4_measurements.csv", "motion,height_mm\nwalk,3.5\n");
  ReportOptions o;
  o.dir = dir;
  const ReportResult r = write_report(o);
  EXPECT_EQ(r.plots, 2);
  const std::string html = read_text_file(r.out);
  expect_self_contained(html);
  const auto svgs = embedded(html, "image/svg+xml");
  ASSERT_EQ(svgs.size(), 2u);
  EXPECT_EQ(svgs[0], read_text_file(dir / "e4_measurements.svg"));  // in file order
  EXPECT_EQ(svgs[1], read_text_file(dir / "e4_truth_error.svg"));
  EXPECT_TRUE(embedded(html, "image/png").empty());
  EXPECT_NE(html.find("data: e4_truth_error.plot.csv"), std::string::npos);
  EXPECT_NE(html.find("data: e4_measurements.plot.csv"), std::string::npos);
  EXPECT_NE(html.find("<h3>e4_measurements.csv</h3>"), std::string::npos);
  EXPECT_EQ(html.find("<h3>e4_measurements.plot.csv</h3>"), std::string::npos);
  EXPECT_EQ(html.find("<h3>e4_truth_error.plot.csv</h3>"), std::string::npos);
}

TEST(ReportEval, OutOptionAndPlotsInSubfolders) {
  TempDir tmp;
  const fs::path dir = tmp / "e2";
  make_eval_folder(dir, false);
  fs::create_directories(dir / "plots");
  write_text_atomic(dir / "plots" / "errors.svg", kRedPlotSvg);
  ReportOptions o;
  o.dir = dir;
  o.out = tmp / "elsewhere" / "page.html";
  o.max_table_rows = 5;
  const ReportResult r = write_report(o);
  EXPECT_FALSE(fs::exists(dir / "report.html"));
  const std::string html = read_text_file(tmp / "elsewhere" / "page.html");
  EXPECT_EQ(r.plots, 2);
  EXPECT_NE(html.find("plots/errors.svg"), std::string::npos);
  EXPECT_NE(html.find("Showing the first 5 of 500 rows"), std::string::npos);
  EXPECT_EQ(html.find("<td>row5</td>"), std::string::npos);
}

TEST(ReportEval, TitleFromTheFolderWhenMetricsNameNone) {
  TempDir tmp;
  const fs::path dir = tmp / "my_eval";
  fs::create_directories(dir);
  write_text_atomic(dir / "metrics.json", R"({"value": 1})");
  ReportOptions o;
  o.dir = dir / "";  // "…/my_eval/": the trailing separator does not hide the name
  const ReportResult r = write_report(o);
  EXPECT_EQ(r.title, "Evaluation report: my_eval");
  EXPECT_EQ(r.plots, 0);
  EXPECT_EQ(r.tables, 1);
  o.title = "Mine & yours";
  EXPECT_NE(read_text_file(write_report(o).out).find("<h1>Mine &amp; yours</h1>"),
            std::string::npos);
}

// --- Bad input --------------------------------------------------------------------------------

std::vector<std::string> listing(const fs::path& dir) {
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(dir)) names.push_back(e.path().filename().string());
  std::sort(names.begin(), names.end());
  return names;
}

template <class E>
std::string error_of(const ReportOptions& o) {
  try {
    write_report(o);
  } catch (const E& e) {
    return e.what();
  } catch (const std::exception& e) {
    return std::string("wrong exception type: ") + e.what();
  }
  return "no exception";
}

TEST(ReportInput, MissingEmptyAndUnknownFolders) {
  TempDir tmp;
  ReportOptions o;
  o.dir = tmp / "nope";
  std::string msg = error_of<IOError>(o);
  EXPECT_NE(msg.find((tmp / "nope").string()), std::string::npos) << msg;
  EXPECT_NE(msg.find("no such folder"), std::string::npos) << msg;

  fs::create_directories(tmp / "empty");
  o.dir = tmp / "empty";
  msg = error_of<InvalidInput>(o);
  EXPECT_NE(msg.find((tmp / "empty").string()), std::string::npos) << msg;
  EXPECT_NE(msg.find("metrics.json"), std::string::npos) << msg;
  EXPECT_NE(msg.find("result.json"), std::string::npos) << msg;
  EXPECT_TRUE(fs::is_empty(tmp / "empty"));

  write_text_atomic(tmp / "file", "x");
  o.dir = tmp / "file";
  msg = error_of<IOError>(o);
  EXPECT_NE(msg.find("not a folder"), std::string::npos) << msg;
}

TEST(ReportInput, CorruptedFilesLeaveNoReport) {
  TempDir tmp;
  const fs::path dir = tmp / "e";
  make_eval_folder(dir);
  ReportOptions o;
  o.dir = dir;
  const auto before = listing(dir);

  // Truncated metrics.json: an error naming it, no report written, no temporary left.
  const std::string good = read_text_file(dir / "metrics.json");
  write_text_atomic(dir / "metrics.json", good.substr(0, good.size() / 2));
  std::string msg = error_of<IOError>(o);
  EXPECT_NE(msg.find((dir / "metrics.json").string()), std::string::npos) << msg;
  EXPECT_NE(msg.find("not valid JSON"), std::string::npos) << msg;
  EXPECT_EQ(listing(dir), before);

  // A JSON array is not a metrics file.
  write_text_atomic(dir / "metrics.json", "[1, 2]");
  msg = error_of<IOError>(o);
  EXPECT_NE(msg.find("JSON object"), std::string::npos) << msg;

  // An older report stays untouched when a CSV is malformed (an unterminated quote).
  write_text_atomic(dir / "metrics.json", good);
  write_text_atomic(dir / "report.html", "old");
  write_text_atomic(dir / "summary.csv", "a,b\n1,\"open\n");
  msg = error_of<IOError>(o);
  EXPECT_NE(msg.find((dir / "summary.csv").string()), std::string::npos) << msg;
  EXPECT_NE(msg.find("malformed CSV"), std::string::npos) << msg;
  EXPECT_EQ(read_text_file(dir / "report.html"), "old");

  // A plot that is not what its name says.
  write_text_atomic(dir / "summary.csv", "a,b\n1,2\n");
  write_text_atomic(dir / "bars.png", "not a png at all");
  msg = error_of<IOError>(o);
  EXPECT_NE(msg.find((dir / "bars.png").string()), std::string::npos) << msg;
  write_green_png(dir / "bars.png");
  write_text_atomic(dir / "cdf.svg", "<html></html>");
  msg = error_of<IOError>(o);
  EXPECT_NE(msg.find("not an SVG"), std::string::npos) << msg;
  EXPECT_EQ(read_text_file(dir / "report.html"), "old");

  // A result.json of something else.
  const fs::path fit = tmp / "fit";
  fs::create_directories(fit);
  write_text_atomic(fit / "result.json", R"({"format": "other"})");
  o.dir = fit;
  msg = error_of<IOError>(o);
  EXPECT_NE(msg.find((fit / "result.json").string()), std::string::npos) << msg;
  EXPECT_NE(msg.find("bodyshape-fit"), std::string::npos) << msg;
  EXPECT_FALSE(fs::exists(fit / "report.html"));
}

TEST(ReportInput, BadOptions) {
  TempDir tmp;
  make_eval_folder(tmp / "e");
  ReportOptions o;
  o.dir = tmp / "e";
  o.max_table_rows = 0;
  EXPECT_THROW(write_report(o), InvalidInput);
  o.max_table_rows = 10;
  o.scan_opacity = 2;
  EXPECT_THROW(write_report(o), InvalidInput);
}

// --- Fit folders ------------------------------------------------------------------------------

// A fit folder written by write_fit_result (the writer of `bodyshape fit`) for a box-shaped
// "body" 1.7 m tall: frame 0 with its scan (a slightly larger box, stored in centimetres as a
// scanner may), frame 1 whose scan file is gone, frame 2 failed.
struct FitFolder {
  fs::path dir, scan_cm, missing_scan;
};

FitFolder make_fit_folder(const fs::path& root) {
  FitFolder ff;
  ff.dir = root / "fit";
  ff.scan_cm = root / "scans" / "000.ply";
  ff.missing_scan = root / "scans" / "001 <gone>.ply";
  const Mesh body = box({-0.2, 0, -0.12}, {0.2, 1.7, 0.12}, 4);
  Mesh scan = box({-0.23, -0.01, -0.15}, {0.23, 1.72, 0.15}, 4);
  scan.V *= 100.0;  // centimetres
  write_ply(ff.scan_cm, scan);

  FitRun run;
  for (int i = 0; i < 3; ++i) {
    FrameFit f;
    f.index = i;
    f.ok = i < 2;
    f.landmarks_given = i == 0;
    f.landmark_snap = 0.0021;
    f.posture = identity_posture();
    f.body = body.V;
    f.fitted = body.V;
    f.mean_distance = 0.0042 + 0.001 * i;
    f.p95_distance = 0.011;
    f.seconds.posture = 0.5;
    f.seconds.shape = 1.25;
    f.seconds.restriction = 0.25;
    f.posture_summary = "converged after 12 iterations";
    f.shape_summary = "converged";
    f.restriction_summary = "ok";
    if (!f.ok) f.failure = "line search failed <NaN & co>";
    run.frames.push_back(f);
  }
  run.failed = 1;
  run.shape.z = Eigen::VectorXd::LinSpaced(20, 0, 19);  // 0, 1, ..., 19
  run.shape.mean = run.shape.z;
  run.shape.scale = 0.51;
  run.shape.body_standard = body.V;
  run.shape.measurements = {1.70, 0.98, 0.84, 1.01};
  run.shape.frames = {0, 1};
  run.shape.seconds = 0.75;
  FitOutputInfo info;
  info.model = "model.npz";
  info.scans = {ff.scan_cm.string(), ff.missing_scan.string(),
                (root / "scans" / "002.ply").string()};
  write_fit_result(ff.dir, run, body.F, info);
  return ff;
}

struct Decoded {
  int w = 0, h = 0;
  std::vector<unsigned char> rgb;
};

Decoded decode_png(const std::string& bytes) {
  Decoded d;
  int comp = 0;
  unsigned char* px = stbi_load_from_memory(reinterpret_cast<const stbi_uc*>(bytes.data()),
                                            int(bytes.size()), &d.w, &d.h, &comp, 3);
  if (!px) throw std::runtime_error("PNG decoding failed");
  d.rgb.assign(px, px + size_t(d.w) * size_t(d.h) * 3);
  stbi_image_free(px);
  return d;
}

// Rows of the image that hold anything but the white background.
int drawn_rows(const Decoded& d) {
  int top = d.h, bottom = -1;
  for (int y = 0; y < d.h; ++y)
    for (int x = 0; x < d.w; ++x) {
      const unsigned char* p = &d.rgb[(size_t(y) * size_t(d.w) + size_t(x)) * 3];
      if (p[0] < 250 || p[1] < 250 || p[2] < 250) {
        top = std::min(top, y);
        bottom = std::max(bottom, y);
      }
    }
  return bottom - top + 1;
}

TEST(ReportFit, SummaryTablesAndRendersWithTheScanOverlaid) {
  TempDir tmp;
  const FitFolder ff = make_fit_folder(tmp.path());
  ReportOptions o;
  o.dir = ff.dir;
  o.scans_dir = tmp.path();  // where the scans are
  o.render_width = 120;
  o.render_height = 200;
  int progress_calls = 0;
  o.progress = [&](int, int total, const std::string&) {
    ++progress_calls;
    EXPECT_EQ(total, 3);
  };
  const ReportResult r = write_report(o);
  EXPECT_EQ(r.kind, ReportKind::kFit);
  EXPECT_EQ(progress_calls, 3);
  // The standard posture and the two frames that succeeded (render_frames = 3 > 2).
  EXPECT_EQ(r.renders, 3);
  // The missing scan is reported on the page and in the result, not an error.
  ASSERT_EQ(r.warnings.size(), 1u);
  EXPECT_NE(r.warnings[0].find(ff.missing_scan.string()), std::string::npos);
  const std::string html = read_text_file(r.out);
  expect_self_contained(html);
  EXPECT_NE(html.find("001 &lt;gone&gt;.ply&quot; was not found"), std::string::npos);
  EXPECT_NE(html.find("Incomplete:"), std::string::npos);

  // Measurements in cm, distances in mm, seconds per stage, the failure reason (escaped).
  EXPECT_NE(html.find("<td>height</td><td class=\"num\">170.0</td>"), std::string::npos);
  EXPECT_NE(html.find("<td>waist</td><td class=\"num\">84.0</td>"), std::string::npos);
  EXPECT_NE(html.find("<td class=\"num\">4.2</td><td class=\"num\">11.0</td>"), std::string::npos);
  EXPECT_NE(html.find("<td class=\"num\">5.2</td>"), std::string::npos);
  EXPECT_NE(html.find("failed: line search failed &lt;NaN &amp; co&gt;"), std::string::npos);
  EXPECT_NE(html.find("converged after 12 iterations"), std::string::npos);
  // Time per stage: 3 frames × 1.25 s of shape fitting; total 3 × 2.0 s.
  EXPECT_NE(
      html.find("<td>shape (step 3)</td><td class=\"num\">3.75</td><td class=\"num\">1.25</td>"),
      std::string::npos);
  EXPECT_NE(html.find("<td>total</td><td class=\"num\">6.00</td>"), std::string::npos);
  // The 20 shape coefficients summarised.
  EXPECT_NE(html.find("20 numbers: min 0, mean 9.5, max 19"), std::string::npos);

  // The chart of the distance per frame (frames 0 and 1; y ticks every 5 mm up to 15 mm, above
  // the largest p95 of 11 mm).
  EXPECT_EQ(r.plots, 1);
  const auto charts = embedded(html, "image/svg+xml");
  ASSERT_EQ(charts.size(), 1u);
  EXPECT_NE(charts[0].find("Distance of the estimated body to the scan"), std::string::npos);
  EXPECT_EQ(count(charts[0], "<circle class=\"point\""), 4u);  // 2 frames × (mean, p95)
  EXPECT_NE(charts[0].find(">15</text>"), std::string::npos);
  EXPECT_EQ(charts[0].find(">20</text>"), std::string::npos);

  // The renders: PNGs of two views side by side.
  const auto pngs = embedded(html, "image/png");
  ASSERT_EQ(pngs.size(), 3u);
  std::vector<Decoded> img;
  for (const auto& p : pngs) img.push_back(decode_png(p));
  for (const auto& d : img) {
    EXPECT_EQ(d.w, 240);
    EXPECT_EQ(d.h, 200);
  }
  // Frame 0 has its scan over the body: the picture differs from frame 1 (same body, no scan).
  EXPECT_NE(img[1].rgb, img[2].rgb);
  EXPECT_EQ(img[0].rgb, img[2].rgb);  // frame 1 = the standard posture's body, alone
  // The scan was converted from centimetres: it frames like the body (1.73 m vs 1.7 m tall),
  // instead of shrinking the body to a speck.
  EXPECT_NEAR(drawn_rows(img[1]), drawn_rows(img[0]), 0.05 * drawn_rows(img[0]));
  EXPECT_GT(drawn_rows(img[0]), 150);
}

TEST(ReportFit, MissingFrameMeshAndNoFramesRendered) {
  TempDir tmp;
  const FitFolder ff = make_fit_folder(tmp.path());
  fs::remove(ff.dir / "frames" / "001.ply");
  fs::remove(ff.dir / "body_standard.ply");
  ReportOptions o;
  o.dir = ff.dir;
  o.scans_dir = tmp.path();  // where the scans are
  o.render_width = 60;
  o.render_height = 100;
  ReportResult r = write_report(o);
  // Frame 0 rendered (body + scan); frame 1 has neither its mesh nor its scan; no standard body.
  EXPECT_EQ(r.renders, 1);
  EXPECT_EQ(r.warnings.size(), 3u);
  const std::string html = read_text_file(r.out);
  EXPECT_NE(html.find("body_standard.ply is missing"), std::string::npos);
  EXPECT_NE(html.find("001.ply is missing"), std::string::npos);

  o.render_frames = 0;
  r = write_report(o);
  EXPECT_EQ(r.renders, 0);
  EXPECT_EQ(r.warnings.size(), 1u);
}

// --- The command ------------------------------------------------------------------------------

TEST(ReportCli, HelpWritesAndErrors) {
  std::string out;
  EXPECT_EQ(testing::run_cli("report --help", &out), 0);
  EXPECT_NE(out.find("--out"), std::string::npos) << out;
  EXPECT_NE(out.find("self-contained"), std::string::npos) << out;

  TempDir tmp;
  make_eval_folder(tmp / "e");
  EXPECT_EQ(testing::run_cli("-q report '" + (tmp / "e").string() + "' --out '" +
                                 (tmp / "r.html").string() + "'",
                             &out),
            0)
      << out;
  EXPECT_NE(out.find("2 plots"), std::string::npos) << out;
  EXPECT_NE(read_text_file(tmp / "r.html").find("</html>"), std::string::npos);

  fs::create_directories(tmp / "empty");
  EXPECT_EQ(testing::run_cli("report '" + (tmp / "empty").string() + "'", &out), 1);
  EXPECT_NE(out.find("bodyshape: error: " + (tmp / "empty").string()), std::string::npos) << out;
}

// --- In a browser -----------------------------------------------------------------------------

// Headless Chromium (Debian's chromium package, installed by scripts/install-deps.sh). The flags
// keep it off the network (the machines have none) and in a fresh profile.
std::string chromium_path() {
  for (const char* p : {"/usr/bin/chromium", "/usr/bin/chromium-browser"})
    if (fs::exists(p)) return p;
  return {};
}

struct BrowserRun {
  int status = -1;
  std::string stdout_text, log;  ///< stdout (--dump-dom) and the browser's log (stderr)
};

BrowserRun run_chromium(const fs::path& work, const std::string& mode, const fs::path& page) {
  static int n = 0;
  const fs::path profile = work / ("profile" + std::to_string(n));
  const fs::path log = work / ("chromium" + std::to_string(n++) + ".log");
  const std::string cmd = "timeout 90 '" + chromium_path() +
                          "' --headless --no-sandbox --disable-gpu --disable-quic --no-first-run "
                          "--disable-background-networking --disable-component-update "
                          "--disable-sync --hide-scrollbars --enable-logging=stderr --v=0 "
                          "--user-data-dir='" +
                          profile.string() + "' " + mode + " 'file://" + page.string() + "' 2>'" +
                          log.string() + "'";
  BrowserRun r;
  FILE* pipe = popen(cmd.c_str(), "r");
  if (!pipe) return r;
  std::array<char, 4096> buf{};
  size_t got;
  while ((got = fread(buf.data(), 1, buf.size(), pipe)) > 0) r.stdout_text.append(buf.data(), got);
  r.status = pclose(pipe);
  r.log = fs::exists(log) ? read_text_file(log) : "";
  return r;
}

// The page's console messages (JavaScript errors, blocked or missing resources) as the browser
// logs them with --enable-logging: lines with ":CONSOLE".
std::vector<std::string> console_lines(const std::string& log) {
  std::vector<std::string> out;
  std::istringstream in(log);
  for (std::string line; std::getline(in, line);)
    if (line.find(":CONSOLE") != std::string::npos ||
        line.find("ERR_FILE_NOT_FOUND") != std::string::npos)
      out.push_back(line);
  return out;
}

// A copy of the page with a script appended that, once everything loaded, writes into the DOM
// how many images there are and how many failed to decode (naturalWidth 0), and how many
// tables; --dump-dom then prints the DOM after the load event.
std::string probe_images(const fs::path& work, const fs::path& page) {
  std::string html = read_text_file(page);
  const std::string probe =
      "<script>window.addEventListener('load', function () { var n = 0, broken = 0;"
      " for (const i of document.images) { n++; if (!(i.complete && i.naturalWidth > 0)) broken++; "
      "}"
      " document.body.setAttribute('data-probe', n + ' ' + broken + ' ' +"
      " document.querySelectorAll('table').length); });</script>";
  html.insert(html.rfind("</body>"), probe);
  const fs::path copy = work / ("probe-" + page.filename().string());
  write_text_atomic(copy, html);
  const BrowserRun r = run_chromium(work, "--dump-dom", copy);
  const std::string key = "data-probe=\"";
  const size_t at = r.stdout_text.find(key);
  if (at == std::string::npos) return "no probe result";
  const size_t begin = at + key.size();
  return r.stdout_text.substr(begin, r.stdout_text.find('"', begin) - begin);
}

struct Screenshot {
  Decoded img;
  std::vector<std::string> console;
};

Screenshot screenshot(const fs::path& work, const fs::path& page) {
  const fs::path png = work / (page.stem().string() + "-screenshot.png");
  const BrowserRun r =
      run_chromium(work, "--window-size=1200,2400 --screenshot='" + png.string() + "'", page);
  Screenshot s;
  s.console = console_lines(r.log);
  if (r.status != 0 || !fs::exists(png))
    throw std::runtime_error("chromium failed (status " + std::to_string(r.status) + "): " + r.log);
  s.img = decode_png(read_text_file(png));
  return s;
}

// Pixels of the plot's pure red (#ff0000; anti-aliased edges excluded).
long red_pixels(const Decoded& d) {
  long n = 0;
  for (size_t i = 0; i + 2 < d.rgb.size(); i += 3)
    n += d.rgb[i] > 240 && d.rgb[i + 1] < 16 && d.rgb[i + 2] < 16;
  return n;
}
// Pixels of the rendered green sphere (shaded pure green).
long green_pixels(const Decoded& d) {
  long n = 0;
  for (size_t i = 0; i + 2 < d.rgb.size(); i += 3)
    n += d.rgb[i] < 16 && d.rgb[i + 1] > 80 && d.rgb[i + 2] < 16;
  return n;
}

TEST(ReportBrowser, PageOpensInChromiumWithoutErrorsAndShowsThePlots) {
  ASSERT_FALSE(chromium_path().empty())
      << "headless Chromium is needed for this test: apt-get install chromium "
         "(scripts/install-deps.sh installs it, as CI does)";
  TempDir tmp;
  make_eval_folder(tmp / "with");
  make_eval_folder(tmp / "without", /*with_red_plot=*/false);
  ReportOptions o;
  o.dir = tmp / "with";
  const fs::path page = write_report(o).out;
  o.dir = tmp / "without";
  const fs::path control = write_report(o).out;
  const fs::path work = tmp / "browser";
  fs::create_directories(work);

  // The console check can fail: a page with a script error and a missing image is caught.
  write_text_atomic(work / "broken.html",
                    "<!DOCTYPE html><html><body><img src=\"missing.png\">"
                    "<script>undefinedFunction();</script></body></html>");
  const Screenshot broken = screenshot(work, work / "broken.html");
  EXPECT_FALSE(broken.console.empty()) << "the console check saw nothing on a broken page";
  EXPECT_EQ(probe_images(work, work / "broken.html"), "1 1 0");

  // The report: no console message at all (the page has no script and loads nothing).
  const Screenshot shot = screenshot(work, page);
  EXPECT_TRUE(shot.console.empty()) << shot.console.front();
  // Both images decode in the browser; the tables are parsed as tables.
  const std::string probe = probe_images(work, page);
  EXPECT_EQ(probe.substr(0, 4), "2 0 ") << probe;
  EXPECT_GE(std::stoi(probe.substr(4)), 6) << probe;

  // The screenshot shows the plots: the SVG's red block (200 × 150 px of the 640 × 400 plot,
  // drawn at least at half its size each way) and the PNG's green sphere.
  EXPECT_EQ(shot.img.w, 1200);
  EXPECT_GT(red_pixels(shot.img), 200L * 150 / 4) << "the SVG plot is not on the screenshot";
  EXPECT_GT(green_pixels(shot.img), 2000L) << "the PNG plot is not on the screenshot";
  // The control page (same folder without the red plot) has no such red: the check can fail.
  const Screenshot ctl = screenshot(work, control);
  EXPECT_TRUE(ctl.console.empty());
  EXPECT_LT(red_pixels(ctl.img), 50L);
  EXPECT_GT(green_pixels(ctl.img), 2000L);
}

TEST(ReportBrowser, FitPageOpensInChromiumWithItsRenders) {
  ASSERT_FALSE(chromium_path().empty())
      << "headless Chromium is needed for this test: apt-get install chromium "
         "(scripts/install-deps.sh installs it, as CI does)";
  TempDir tmp;
  const FitFolder ff = make_fit_folder(tmp.path());
  ReportOptions o;
  o.dir = ff.dir;
  o.scans_dir = tmp.path();  // where the scans are
  o.render_width = 120;
  o.render_height = 200;
  const fs::path page = write_report(o).out;
  const fs::path work = tmp / "browser";
  fs::create_directories(work);
  const Screenshot shot = screenshot(work, page);
  EXPECT_TRUE(shot.console.empty()) << shot.console.front();
  // 3 renders and the distance chart.
  EXPECT_EQ(probe_images(work, page).substr(0, 4), "4 0 ");
}

}  // namespace
}  // namespace bodyshape
