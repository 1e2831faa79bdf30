// The SVG chart writer: where data points, ticks, error bars and bars land (against the frame
// the picture draws, by the linear map the axes define), that the ticks are nice and cover the
// range, that text is escaped (the document parses as XML with Python's parser), that bad plots
// are errors naming them, and that the CSV reads back as the same numbers.
#include "bodyshape/io/plot.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <map>
#include <random>
#include <regex>
#include <sstream>

#include "bodyshape/core/error.h"
#include "bodyshape/io/atomic_file.h"
#include "test_util.h"

namespace bodyshape {
namespace {

namespace fs = std::filesystem;
using Attrs = std::map<std::string, std::string>;

// The attributes of every element of class `cls`, in document order.
std::vector<Attrs> elements(const std::string& svg, const std::string& cls) {
  std::vector<Attrs> r;
  const std::regex el("<[a-z]+ class=\"" + cls + "\"([^>]*)>");
  const std::regex attr("([a-z0-9-]+)=\"([^\"]*)\"");
  for (auto it = std::sregex_iterator(svg.begin(), svg.end(), el); it != std::sregex_iterator();
       ++it) {
    Attrs a;
    const std::string body = (*it)[1];
    for (auto jt = std::sregex_iterator(body.begin(), body.end(), attr);
         jt != std::sregex_iterator(); ++jt)
      a[(*jt)[1]] = (*jt)[2];
    r.push_back(a);
  }
  return r;
}

// The text content of every <text> element of class `cls`.
std::vector<std::string> texts(const std::string& svg, const std::string& cls) {
  std::vector<std::string> r;
  const std::regex el("<text class=\"" + cls + "\"[^>]*>([^<]*)</text>");
  for (auto it = std::sregex_iterator(svg.begin(), svg.end(), el); it != std::sregex_iterator();
       ++it)
    r.push_back((*it)[1]);
  return r;
}

double num(const Attrs& a, const std::string& k) {
  EXPECT_TRUE(a.count(k)) << k;
  return a.count(k) ? std::stod(a.at(k)) : std::nan("");
}

// The plot area as the picture draws it.
struct Frame {
  double x, y, w, h;
};
Frame frame_of(const std::string& svg) {
  const auto f = elements(svg, "frame");
  EXPECT_EQ(f.size(), 1u);
  if (f.empty()) return {};
  return {num(f[0], "x"), num(f[0], "y"), num(f[0], "width"), num(f[0], "height")};
}

// Pixel coordinates are written with two decimals (a sum of two: twice the rounding).
constexpr double kPx = 0.006;

// Runs Python's XML parser on `svg`; returns its output (the title's text, then every text
// element's text, one a line) and whether it parsed.
bool parse_xml(const std::string& svg, std::string* out = nullptr) {
  const testing::TempDir tmp;
  const fs::path f = tmp / "p.svg";
  write_text_atomic(f, svg);
  const std::string cmd =
      "python3 -c \"import sys, xml.etree.ElementTree as E\n"
      "r = E.parse(sys.argv[1]).getroot()\n"
      "ns = '{http://www.w3.org/2000/svg}'\n"
      "assert r.tag == ns + 'svg', r.tag\n"
      "print(r.find(ns + 'title').text)\n"
      "[print(t.text) for t in r.iter(ns + 'text')]\" '" +
      f.string() + "' 2>&1";
  FILE* p = popen(cmd.c_str(), "r");
  if (!p) return false;
  std::string o;
  char buf[4096];
  size_t n;
  while ((n = fread(buf, 1, sizeof buf, p)) > 0) o.append(buf, n);
  const int status = pclose(p);
  if (out) *out = o;
  if (status != 0) ADD_FAILURE() << o;
  return status == 0;
}

Plot line_plot() {
  Plot p;
  p.title = "Known title";
  p.xlabel = "x (mm)";
  p.ylabel = "y (%)";
  p.series = {{"alpha", {0, 1, 2}, {0, 50, 100}, {}}, {"beta", {0, 1, 2}, {10, 20, 30}, {1, 2, 3}}};
  return p;
}

TEST(Plot, PointsLandAtTheirDataCoordinatesOnGivenAxes) {
  Plot p;
  p.xmin = 0;
  p.xmax = 10;
  p.ymin = 0;
  p.ymax = 100;
  p.points = true;
  p.series = {{"s", {2.5, 10, 0}, {40, 0, 100}, {}}};
  const std::string svg = plot_svg(p);
  const Frame f = frame_of(svg);
  const auto c = elements(svg, "point");
  ASSERT_EQ(c.size(), 3u);
  for (size_t k = 0; k < 3; ++k) {
    const double x = p.series[0].x[k], y = p.series[0].y[k];
    EXPECT_NEAR(num(c[k], "cx"), f.x + x / 10 * f.w, kPx) << k;
    EXPECT_NEAR(num(c[k], "cy"), f.y + (1 - y / 100) * f.h, kPx) << k;
  }
  // The line goes through the same points.
  const auto l = elements(svg, "line");
  ASSERT_EQ(l.size(), 1u);
  std::istringstream pts(l[0].at("points"));
  for (size_t k = 0; k < 3; ++k) {
    double x = 0, y = 0;
    char comma = 0;
    ASSERT_TRUE(pts >> x >> comma >> y);
    EXPECT_NEAR(x, num(c[k], "cx"), kPx);
    EXPECT_NEAR(y, num(c[k], "cy"), kPx);
  }
  // The ticks of the given range: 0, 2, …, 10 at their positions.
  const auto xt = elements(svg, "xtick");
  const auto xl = texts(svg, "xtick");
  ASSERT_EQ(xt.size(), xl.size());
  ASSERT_GE(xt.size(), 2u);
  for (size_t i = 0; i < xt.size(); ++i)
    EXPECT_NEAR(num(xt[i], "x"), f.x + std::stod(xl[i]) / 10 * f.w, kPx) << xl[i];
  EXPECT_EQ(xl.front(), "0");
  EXPECT_EQ(xl.back(), "10");
}

TEST(Plot, AutomaticAxesEndOnTicksThatCoverTheData) {
  Plot p = line_plot();
  p.series[0].x = {1.3, 4, 8.7};
  p.series[0].y = {-3.2, 17, 46.5};
  const std::string svg = plot_svg(p);
  const Frame f = frame_of(svg);
  for (const char* axis : {"xtick", "ytick"}) {
    const auto at = elements(svg, axis);
    const auto label = texts(svg, axis);
    ASSERT_GE(label.size(), 3u) << axis;
    std::vector<double> v;
    for (const auto& s : label) v.push_back(std::stod(s));
    const bool x = std::string(axis) == "xtick";
    // The first and last ticks sit on the frame's edges: the range ends on ticks.
    EXPECT_NEAR(num(at.front(), x ? "x" : "y"), x ? f.x : f.y + f.h + 4, kPx) << axis;
    EXPECT_NEAR(num(at.back(), x ? "x" : "y"), x ? f.x + f.w : f.y + 4, kPx) << axis;
    // Data (with its error bars) inside.
    const double lo = x ? 0 : -3.2, hi = x ? 8.7 : 46.5;
    EXPECT_LE(v.front(), lo) << axis;
    EXPECT_GE(v.back(), hi) << axis;
    // Evenly spaced by a nice step.
    const double step = v[1] - v[0];
    for (size_t i = 1; i < v.size(); ++i) EXPECT_NEAR(v[i] - v[i - 1], step, 1e-9) << axis;
    const double m = step / std::pow(10.0, std::floor(std::log10(step) + 1e-12));
    EXPECT_TRUE(std::abs(m - 1) < 1e-9 || std::abs(m - 2) < 1e-9 || std::abs(m - 5) < 1e-9)
        << axis << " step " << step;
    // A point lands where the linear map of the ticks puts it.
    if (x) {
      const auto c = elements(svg, "point");  // the second series' (it has error bars)
      ASSERT_EQ(c.size(), 3u);
      EXPECT_NEAR(num(c[2], "cx"), f.x + (2 - v.front()) / (v.back() - v.front()) * f.w, kPx);
    }
  }
}

TEST(Plot, NiceTicksAreMultiplesOfAOneTwoFiveStepCoveringTheRange) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> exponent(-4, 5), unit(-1, 1);
  for (int trial = 0; trial < 2000; ++trial) {
    const double scale = std::pow(10.0, exponent(rng));
    double lo = unit(rng) * scale, hi = unit(rng) * scale;
    if (lo > hi) std::swap(lo, hi);
    if (!(hi > lo)) continue;
    const int n = 2 + trial % 9;
    const std::vector<double> t = nice_ticks(lo, hi, n);
    // A step of at most 2.5 (hi - lo) / n: two ticks at least from 5 intervals on.
    if (n >= 5) ASSERT_GE(t.size(), 2u) << lo << " " << hi << " " << n;
    // The step nice_ticks chose: the smallest 1/2/5 × 10^k with at most n intervals.
    const double raw = (hi - lo) / n;
    double step = 0;
    for (double p = std::pow(10.0, std::floor(std::log10(raw)) - 1); step == 0; p *= 10)
      for (double m : {1.0, 2.0, 5.0})
        if (step == 0 && m * p >= raw * (1 - 1e-9)) step = m * p;
    ASSERT_LE((hi - lo) / step, n * (1 + 1e-9));
    for (size_t i = 0; i < t.size(); ++i) {
      EXPECT_NEAR(t[i] / step, std::round(t[i] / step), 1e-6) << t[i] << " step " << step;
      EXPECT_GE(t[i], lo - 1e-9 * step);
      EXPECT_LE(t[i], hi + 1e-9 * step);
      if (i) EXPECT_NEAR(t[i] - t[i - 1], step, 1e-6 * step);
    }
    // Covering: no multiple of the step left out at either end.
    if (t.empty()) {
      EXPECT_GT(std::ceil(lo / step), std::floor(hi / step));
    } else {
      EXPECT_LT(t.front() - lo, step * (1 + 1e-9));
      EXPECT_LT(hi - t.back(), step * (1 + 1e-9));
    }
  }
  EXPECT_TRUE(nice_ticks(1, 1).empty());
  EXPECT_TRUE(nice_ticks(2, 1).empty());
  EXPECT_TRUE(nice_ticks(0, std::nan("")).empty());
  EXPECT_EQ(nice_ticks(0, 10, 5), (std::vector<double>{0, 2, 4, 6, 8, 10}));
  EXPECT_EQ(nice_ticks(0.5, 2.3, 4), (std::vector<double>{0.5, 1, 1.5, 2}));
}

TEST(Plot, ErrorBarsSpanExactlyPlusMinusTheError) {
  Plot p = line_plot();
  p.ymin = -10;
  p.ymax = 110;
  p.xmin = -1;
  p.xmax = 3;
  const std::string svg = plot_svg(p);
  const Frame f = frame_of(svg);
  auto Y = [&](double y) { return f.y + (110 - y) / 120 * f.h; };
  auto X = [&](double x) { return f.x + (x + 1) / 4 * f.w; };
  const auto e = elements(svg, "error");
  ASSERT_EQ(e.size(), 3u);  // only the second series has errors
  for (size_t k = 0; k < 3; ++k) {
    const double x = p.series[1].x[k], y = p.series[1].y[k], err = p.series[1].error[k];
    EXPECT_NEAR(num(e[k], "x1"), X(x), kPx);
    EXPECT_NEAR(num(e[k], "x2"), X(x), kPx);
    EXPECT_NEAR(num(e[k], "y1"), Y(y - err), kPx);
    EXPECT_NEAR(num(e[k], "y2"), Y(y + err), kPx);
  }
  // Caps at both ends, centred on the bar.
  const auto caps = elements(svg, "cap");
  ASSERT_EQ(caps.size(), 6u);
  for (size_t k = 0; k < 6; ++k) {
    const auto& bar = e[k / 2];
    EXPECT_NEAR(num(caps[k], "y1"), num(bar, k % 2 ? "y2" : "y1"), kPx);
    EXPECT_NEAR((num(caps[k], "x1") + num(caps[k], "x2")) / 2, num(bar, "x1"), kPx);
  }
}

TEST(Plot, BarsOfACategoryAreSideBySideInSeriesOrder) {
  Plot p;
  p.title = "Bars";
  p.xlabel = "measurement";
  p.ylabel = "error (mm)";
  p.categories = {"height", "waist"};
  p.series = {
      {"one", {}, {1, -2}, {0.5, 0.5}}, {"two", {}, {3, 4}, {1, 1}}, {"three", {}, {2, 1}, {}}};
  p.ymin = -5;
  p.ymax = 5;
  const std::string svg = plot_svg(p);
  const Frame f = frame_of(svg);
  auto Y = [&](double y) { return f.y + (5 - y) / 10 * f.h; };
  const auto bars = elements(svg, "bar");
  ASSERT_EQ(bars.size(), 6u);  // series-major: series i's bar of category j is 2 i + j
  const auto labels = texts(svg, "xtick");
  ASSERT_EQ(labels, p.categories);
  const auto label_at = elements(svg, "xtick");
  for (size_t j = 0; j < 2; ++j) {
    const double slot_lo = f.x + double(j) * f.w / 2, slot_hi = slot_lo + f.w / 2;
    double prev_right = slot_lo;
    for (size_t i = 0; i < 3; ++i) {
      const Attrs& b = bars[2 * i + j];
      const double x = num(b, "x"), w = num(b, "width"), y = num(b, "y"), h = num(b, "height");
      EXPECT_GT(w, 0);
      EXPECT_GE(x, prev_right - 2 * kPx) << "series " << i << " category " << j;
      prev_right = x + w;
      EXPECT_LE(prev_right, slot_hi + 2 * kPx);
      // From 0 to the value, up or down.
      const double v = p.series[i].y[j];
      EXPECT_NEAR(std::min(y, y + h), Y(std::max(0.0, v)), kPx);
      EXPECT_NEAR(std::max(y, y + h), Y(std::min(0.0, v)), kPx);
    }
    // The category's label under the middle of its cluster.
    const double first = num(bars[j], "x"),
                 last = num(bars[4 + j], "x") + num(bars[4 + j], "width");
    EXPECT_NEAR(num(label_at[j], "x"), (first + last) / 2, 2 * kPx);
  }
  // Error bars at the bars' centres, ± the error.
  const auto e = elements(svg, "error");
  ASSERT_EQ(e.size(), 4u);  // series one and two
  for (size_t k = 0; k < 4; ++k) {
    const size_t i = k / 2, j = k % 2;
    const Attrs& b = bars[2 * i + j];
    EXPECT_NEAR(num(e[k], "x1"), num(b, "x") + num(b, "width") / 2, 2 * kPx);
    EXPECT_NEAR(num(e[k], "y1"), Y(p.series[i].y[j] - p.series[i].error[j]), kPx);
    EXPECT_NEAR(num(e[k], "y2"), Y(p.series[i].y[j] + p.series[i].error[j]), kPx);
  }
  EXPECT_TRUE(parse_xml(svg));
}

TEST(Plot, AutomaticBarAxisIncludesZeroAndTheErrorBars) {
  Plot p;
  p.categories = {"a"};
  p.series = {{"s", {}, {12}, {3}}};
  const auto v = texts(plot_svg(p), "ytick");
  ASSERT_GE(v.size(), 2u);
  EXPECT_LE(std::stod(v.front()), 0);
  EXPECT_GE(std::stod(v.back()), 15);
}

TEST(Plot, XmlSpecialCharactersAreEscapedAndTheDocumentParses) {
  Plot p = line_plot();
  p.title = "a < b & \"c\" 'd' > e ± 2 × 3";
  p.xlabel = "<x>";
  p.ylabel = "y & z";
  p.series[0].title = "ours, <joint> & \"fit\"";
  p.legend = LegendPosition::kBelow;
  const std::string svg = plot_svg(p);
  EXPECT_EQ(svg.find("a < b"), std::string::npos);
  EXPECT_EQ(svg.find("<x>"), std::string::npos);
  EXPECT_NE(svg.find("a &lt; b &amp; &quot;c&quot; &apos;d&apos; &gt; e"), std::string::npos);
  std::string out;
  ASSERT_TRUE(parse_xml(svg, &out));
  // The parser reads the texts back as written: <title>, then the title text, …
  std::istringstream lines(out);
  std::string line;
  ASSERT_TRUE(std::getline(lines, line));
  EXPECT_EQ(line, p.title);
  std::vector<std::string> all;
  while (std::getline(lines, line)) all.push_back(line);
  for (const std::string& s : {p.title, p.xlabel, p.ylabel, p.series[0].title})
    EXPECT_NE(std::find(all.begin(), all.end(), s), all.end()) << s << "\n" << out;
}

TEST(Plot, EveryKindOfPlotIsWellFormedXml) {
  Plot a = line_plot();
  Plot b = a;
  b.points = true;
  b.legend = LegendPosition::kBelow;
  b.xtics = 1;
  Plot c;
  c.categories = {"x", "y", "z"};
  c.series = {{"one", {}, {1, 2, 3}, {}}, {"two", {}, {-1, 0, 1}, {0.1, 0.2, 0.3}}};
  c.legend = LegendPosition::kBelow;
  Plot d;  // one point, no labels
  d.series = {{"", {5}, {5}, {}}};
  for (const Plot* p : {&a, &b, &c, &d}) EXPECT_TRUE(parse_xml(plot_svg(*p)));
}

TEST(Plot, LegendBelowIsUnderTheAxisLabelAndLegendInsideIsInTheFrame) {
  Plot p = line_plot();
  p.legend = LegendPosition::kBelow;
  std::string svg = plot_svg(p);
  Frame f = frame_of(svg);
  const double xlabel_y = num(elements(svg, "xlabel").at(0), "y");
  const std::regex legend_text("<g class=\"legend\">[\\s\\S]*?<text x=\"[^\"]*\" y=\"([^\"]*)\"");
  std::smatch m;
  ASSERT_TRUE(std::regex_search(svg, m, legend_text));
  EXPECT_GT(std::stod(m[1]), xlabel_y + 8);
  EXPECT_LT(std::stod(m[1]), p.height);

  p.legend = LegendPosition::kBottomRight;
  svg = plot_svg(p);
  f = frame_of(svg);
  const std::regex legend_box(
      "<g class=\"legend\">\\s*<rect x=\"([^\"]*)\" y=\"([^\"]*)\" width=\"([^\"]*)\" "
      "height=\"([^\"]*)\"");
  ASSERT_TRUE(std::regex_search(svg, m, legend_box));
  const double x = std::stod(m[1]), y = std::stod(m[2]), w = std::stod(m[3]), h = std::stod(m[4]);
  EXPECT_GT(x, f.x + f.w / 2);  // the right half
  EXPECT_GT(y, f.y + f.h / 2);  // the lower half
  EXPECT_LE(x + w, f.x + f.w);
  EXPECT_LE(y + h, f.y + f.h);
}

TEST(Plot, SameInputGivesTheSameBytes) {
  EXPECT_EQ(plot_svg(line_plot()), plot_svg(line_plot()));
  EXPECT_EQ(plot_csv(line_plot()), plot_csv(line_plot()));
}

// A minimal RFC 4180 reader: rows of fields.
std::vector<std::vector<std::string>> read_csv(const std::string& text) {
  std::vector<std::vector<std::string>> rows;
  std::vector<std::string> row;
  std::string field;
  bool quoted = false, any = false;
  for (size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if (quoted) {
      if (c == '"' && i + 1 < text.size() && text[i + 1] == '"') {
        field += '"';
        ++i;
      } else if (c == '"') {
        quoted = false;
      } else {
        field += c;
      }
    } else if (c == '"') {
      quoted = true;
    } else if (c == ',') {
      row.push_back(field);
      field.clear();
    } else if (c == '\n') {
      row.push_back(field);
      rows.push_back(row);
      row.clear();
      field.clear();
    } else {
      field += c;
    }
    any = true;
  }
  EXPECT_TRUE(!any || text.back() == '\n');
  return rows;
}

TEST(Plot, CsvReadsBackAsTheSameData) {
  Plot p = line_plot();
  p.series[0].title = "ours, \"joint\"";
  p.series[0].x = {0.1, 1.0 / 3, 2e-7};
  p.series[1].y = {-1234.5678901234567, 20, 3e10};
  const auto rows = read_csv(plot_csv(p));
  ASSERT_EQ(rows.size(), 7u);
  EXPECT_EQ(rows[0], (std::vector<std::string>{"x", "y", "error", "series"}));
  size_t r = 1;
  for (const PlotSeries& s : p.series)
    for (size_t k = 0; k < s.x.size(); ++k, ++r) {
      ASSERT_EQ(rows[r].size(), 4u);
      EXPECT_EQ(std::stod(rows[r][0]), s.x[k]);  // exactly: the shortest exact form
      EXPECT_EQ(std::stod(rows[r][1]), s.y[k]);
      if (s.error.empty())
        EXPECT_EQ(rows[r][2], "");
      else
        EXPECT_EQ(std::stod(rows[r][2]), s.error[k]);
      EXPECT_EQ(rows[r][3], s.title);
    }
  // Without errors there is no error column.
  Plot q = line_plot();
  q.series.pop_back();
  EXPECT_EQ(read_csv(plot_csv(q))[0], (std::vector<std::string>{"x", "y", "series"}));

  Plot b;
  b.categories = {"height", "a,b"};
  b.series = {{"one", {}, {1.5, -2}, {0.25, 0.5}}, {"two, too", {}, {3, 4}, {}}};
  const auto br = read_csv(plot_csv(b));
  ASSERT_EQ(br.size(), 3u);
  EXPECT_EQ(br[0], (std::vector<std::string>{"category", "one", "one error", "two, too"}));
  for (size_t j = 0; j < 2; ++j) {
    ASSERT_EQ(br[j + 1].size(), 4u);
    EXPECT_EQ(br[j + 1][0], b.categories[j]);
    EXPECT_EQ(std::stod(br[j + 1][1]), b.series[0].y[j]);
    EXPECT_EQ(std::stod(br[j + 1][2]), b.series[0].error[j]);
    EXPECT_EQ(std::stod(br[j + 1][3]), b.series[1].y[j]);
  }
}

TEST(Plot, WritePlotWritesTheSvgAndTheCsvAndNothingElse) {
  const testing::TempDir tmp;
  const PlotFiles f = write_plot(line_plot(), tmp / "sub", "known");
  EXPECT_EQ(f.svg, tmp / "sub" / "known.svg");
  EXPECT_EQ(f.data, tmp / "sub" / "known.plot.csv");
  EXPECT_EQ(read_text_file(f.svg), plot_svg(line_plot()));
  EXPECT_EQ(read_text_file(f.data), plot_csv(line_plot()));
  size_t n = 0;
  for (const auto& e : fs::directory_iterator(tmp / "sub")) {
    EXPECT_NE(e.path().filename().string()[0], '.') << e.path();
    ++n;
  }
  EXPECT_EQ(n, 2u);
}

TEST(Plot, BadPlotsAreInvalidInputNamingThePlotAndWriteNothing) {
  const testing::TempDir tmp;
  auto expect_bad = [&](const Plot& p, const std::string& name, const std::string& what) {
    try {
      write_plot(p, tmp.path(), name);
      ADD_FAILURE() << "no error for " << what;
    } catch (const InvalidInput& e) {
      EXPECT_NE(std::string(e.what()).find(name), std::string::npos) << e.what();
    }
  };
  Plot p = line_plot();
  p.series[0].y.pop_back();
  expect_bad(p, "mismatched_sizes", "x and y sizes");
  p = line_plot();
  p.series[1].error.pop_back();
  expect_bad(p, "mismatched_errors", "error sizes");
  p = line_plot();
  p.series[1].y[0] = std::nan("");
  expect_bad(p, "nan_value", "NaN");
  p = line_plot();
  p.series[0].x[1] = INFINITY;
  expect_bad(p, "inf_value", "inf");
  p = line_plot();
  p.ymax = -INFINITY;
  expect_bad(p, "inf_range", "infinite range");
  p = line_plot();
  p.series[0].x.clear();
  p.series[0].y.clear();
  expect_bad(p, "no_points", "a series without points");
  expect_bad(Plot{}, "empty_plot", "no series");
  Plot b;
  b.categories = {"a", "b"};
  b.series = {{"s", {}, {1}, {}}};
  expect_bad(b, "bars_short", "a bar series short of a value");
  p = line_plot();
  p.width = 10;
  expect_bad(p, "tiny", "a tiny picture");
  for (const std::string name : {"../escape", "", ".hidden", "a b", "q\"uote"})
    EXPECT_THROW(write_plot(line_plot(), tmp.path(), name), InvalidInput) << name;
  EXPECT_TRUE(fs::is_empty(tmp.path()));
  // plot_svg names the plot by its title.
  p = line_plot();
  p.title = "the named one";
  p.series[0].y[0] = NAN;
  try {
    plot_svg(p);
    ADD_FAILURE() << "no error";
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("the named one"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace bodyshape
