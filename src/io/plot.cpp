#include "bodyshape/io/plot.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <limits>
#include <sstream>

#include "bodyshape/core/error.h"
#include "bodyshape/io/atomic_file.h"

namespace bodyshape {

namespace fs = std::filesystem;

namespace {

// Font sizes (pixels) and the width of a character as a fraction of the font size: an estimate
// for a sans-serif font, used to make room for labels and legend entries.
constexpr double kFont = 13, kTitleFont = 15, kCharWidth = 0.6;
constexpr double kLegendRow = 20;  // height of a legend entry
constexpr const char* kColors[] = {"#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd",
                                   "#8c564b", "#e377c2", "#7f7f7f", "#bcbd22", "#17becf"};
constexpr size_t kNumColors = sizeof(kColors) / sizeof(kColors[0]);

std::string xml_escape(const std::string& s) {
  std::string r;
  r.reserve(s.size());
  for (char c : s) {
    switch (c) {
      case '&':
        r += "&amp;";
        break;
      case '<':
        r += "&lt;";
        break;
      case '>':
        r += "&gt;";
        break;
      case '"':
        r += "&quot;";
        break;
      case '\'':
        r += "&apos;";
        break;
      case '\n':
        r += ' ';
        break;
      default:
        // Control characters are not allowed in XML 1.0 text.
        if (static_cast<unsigned char>(c) < 0x20 && c != '\t') {
          r += ' ';
        } else {
          r += c;
        }
    }
  }
  return r;
}

// Estimated width in pixels of `s` (UTF-8) at font size `font`.
double text_width(const std::string& s, double font = kFont) {
  size_t n = 0;
  for (char c : s)
    if ((static_cast<unsigned char>(c) & 0xC0) != 0x80) ++n;
  return double(n) * font * kCharWidth;
}

// A pixel coordinate: at most two decimals, trailing zeros dropped, never "-0".
std::string px(double v) {
  if (std::abs(v) < 0.005) v = 0;
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.2f", v);
  std::string s = buf;
  if (s.find('.') != std::string::npos) {
    while (s.back() == '0') s.pop_back();
    if (s.back() == '.') s.pop_back();
  }
  return s;
}

// The fewest decimals (up to 9) that write `step` exactly.
int decimals_of(double step) {
  for (int d = 0; d < 9; ++d) {
    const double scaled = step * std::pow(10.0, d);
    if (std::abs(scaled - std::round(scaled)) <= 1e-6 * std::max(1.0, std::abs(scaled))) return d;
  }
  return 9;
}

std::string tick_label(double v, int decimals) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", decimals, v);
  std::string s = buf;
  if (s.starts_with('-') && s.find_first_not_of("-0.") == std::string::npos) s.erase(0, 1);
  return s;
}

// The shortest text that reads back as the same double.
std::string exact_number(double v) {
  char buf[64];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, r.ptr);
}

std::string csv_field(const std::string& s) {
  if (s.find_first_of(",\"\r\n") == std::string::npos) return s;
  std::string r = "\"";
  for (char c : s) {
    if (c == '"') r += '"';
    r += c;
  }
  return r + "\"";
}

// Smallest step of 1, 2 or 5 × 10^k that divides `span` into at most `intervals` intervals.
double nice_step(double span, int intervals) {
  const double raw = span / intervals;
  const double p = std::pow(10.0, std::floor(std::log10(raw)));
  for (const double m : {1.0, 2.0, 5.0, 10.0})
    if (m * p >= raw * (1 - 1e-9)) return m * p;
  return 10 * p;
}

// The multiples of `step` within [lo, hi] (a little tolerance for rounding at the ends).
std::vector<double> multiples(double lo, double hi, double step) {
  std::vector<double> t;
  const double k0 = std::ceil(lo / step - 1e-9), k1 = std::floor(hi / step + 1e-9);
  for (double k = k0; k <= k1; ++k) t.push_back(k == 0 ? 0.0 : k * step);
  return t;
}

// A plot axis: its data range [lo, hi] and ticks.
struct Axis {
  double lo = 0, hi = 1;
  std::vector<double> ticks;
  int decimals = 0;
};

// The axis over the data range [dlo, dhi]: the given bounds if they differ, else the data's
// range widened to multiples of the tick step. `tics` > 0 is the step, 0 lets nice_ticks choose.
Axis make_axis(double dlo, double dhi, double bmin, double bmax, double tics) {
  Axis a;
  if (bmin != bmax) {
    a.lo = std::min(bmin, bmax);
    a.hi = std::max(bmin, bmax);
  } else {
    if (!(dhi > dlo)) {
      const double pad = dlo == 0 ? 1 : 0.1 * std::abs(dlo);
      dlo -= pad;
      dhi += pad;
    }
    const double step = tics > 0 ? tics : nice_step(dhi - dlo, 6);
    a.lo = std::floor(dlo / step + 1e-9) * step;
    a.hi = std::ceil(dhi / step - 1e-9) * step;
    if (!(a.hi > a.lo)) a.hi = a.lo + step;
  }
  double step = tics;
  if (!(step > 0) || (a.hi - a.lo) / step > 50) step = nice_step(a.hi - a.lo, 6);
  a.ticks = multiples(a.lo, a.hi, step);
  a.decimals = decimals_of(step);
  return a;
}

void check_name(const std::string& name) {
  if (name.empty() || name[0] == '.' || name.find_first_of("/'\"\\ ") != std::string::npos)
    throw InvalidInput("plot name \"" + name +
                       "\" is not a plain file stem (no slashes, quotes, spaces or leading dot)");
}

bool has_errors(const Plot& plot) {
  for (const PlotSeries& s : plot.series)
    if (!s.error.empty()) return true;
  return false;
}

// Legend below the plot: columns of equal width, as many as fit across the picture.
struct LegendGrid {
  int cols = 1, rows = 0;
  double col_width = 0;
};

LegendGrid legend_grid(const Plot& plot) {
  LegendGrid g;
  double widest = 0;
  for (const PlotSeries& s : plot.series) widest = std::max(widest, text_width(s.title));
  g.col_width = 34 + widest + 18;
  g.cols = std::max(1, int((plot.width - 20) / g.col_width));
  g.cols = std::min<int>(g.cols, int(plot.series.size()));
  g.rows = int((plot.series.size() + size_t(g.cols) - 1) / size_t(g.cols));
  return g;
}

// A small picture of series `i` for its legend entry, centred vertically on `y`, from x to x+24.
void legend_sample(std::ostringstream& o, const Plot& plot, size_t i, double x, double y) {
  const char* c = kColors[i % kNumColors];
  if (!plot.categories.empty()) {
    o << "<rect x=\"" << px(x + 4) << "\" y=\"" << px(y - 6) << "\" width=\"16\" height=\"12\" "
      << "fill=\"" << c << "\" stroke=\"#333\" stroke-width=\"0.5\"/>";
    return;
  }
  o << "<line x1=\"" << px(x) << "\" y1=\"" << px(y) << "\" x2=\"" << px(x + 24) << "\" y2=\""
    << px(y) << "\" stroke=\"" << c << "\" stroke-width=\"2\"/>";
  if (plot.points || !plot.series[i].error.empty())
    o << "<circle cx=\"" << px(x + 12) << "\" cy=\"" << px(y) << "\" r=\"3\" fill=\"" << c
      << "\"/>";
}

}  // namespace

std::vector<double> nice_ticks(double lo, double hi, int intervals) {
  if (!std::isfinite(lo) || !std::isfinite(hi) || !(hi > lo) || intervals < 1) return {};
  return multiples(lo, hi, nice_step(hi - lo, intervals));
}

void check_plot(const Plot& plot, const std::string& name) {
  const std::string where = "plot " + name + ": ";
  if (plot.series.empty()) throw InvalidInput(where + "no series");
  const bool bars = !plot.categories.empty();
  for (const PlotSeries& s : plot.series) {
    const std::string ws = where + "series \"" + s.title + "\": ";
    if (bars) {
      if (s.y.size() != plot.categories.size())
        throw InvalidInput(ws + std::to_string(s.y.size()) + " values for " +
                           std::to_string(plot.categories.size()) + " categories");
    } else {
      if (s.x.size() != s.y.size())
        throw InvalidInput(ws + std::to_string(s.x.size()) + " x but " +
                           std::to_string(s.y.size()) + " y values");
      if (s.x.empty()) throw InvalidInput(ws + "no points");
    }
    if (!s.error.empty() && s.error.size() != s.y.size())
      throw InvalidInput(ws + std::to_string(s.error.size()) + " errors for " +
                         std::to_string(s.y.size()) + " values");
    auto finite = [&](const std::vector<double>& v, const char* what) {
      for (double d : v)
        if (!std::isfinite(d)) throw InvalidInput(ws + "non-finite " + what + " value");
    };
    if (!bars) finite(s.x, "x");
    finite(s.y, "y");
    finite(s.error, "error");
    for (double e : s.error)
      if (e < 0) throw InvalidInput(ws + "negative error");
  }
  for (double b : {plot.xmin, plot.xmax, plot.ymin, plot.ymax, plot.xtics})
    if (!std::isfinite(b)) throw InvalidInput(where + "non-finite axis range or x tic spacing");
  if (plot.xtics < 0) throw InvalidInput(where + "negative x tic spacing");
  if (plot.width < 100 || plot.width > 10000 || plot.height < 100 || plot.height > 10000)
    throw InvalidInput(where + "size " + std::to_string(plot.width) + "x" +
                       std::to_string(plot.height) + " outside 100..10000 pixels");
}

std::string plot_svg(const Plot& plot) {
  check_plot(plot, "\"" + plot.title + "\"");
  const bool bars = !plot.categories.empty();
  const double W = plot.width, H = plot.height;

  // Data ranges (with the error bars; bar charts from 0).
  double xlo = std::numeric_limits<double>::infinity(), xhi = -xlo, ylo = xlo, yhi = -xlo;
  if (bars) ylo = yhi = 0;
  for (const PlotSeries& s : plot.series)
    for (size_t k = 0; k < s.y.size(); ++k) {
      const double e = s.error.empty() ? 0 : s.error[k];
      ylo = std::min(ylo, s.y[k] - e);
      yhi = std::max(yhi, s.y[k] + e);
      if (!bars) {
        xlo = std::min(xlo, s.x[k]);
        xhi = std::max(xhi, s.x[k]);
      }
    }
  const Axis ya = make_axis(ylo, yhi, plot.ymin, plot.ymax, 0);
  const Axis xa = bars ? Axis{} : make_axis(xlo, xhi, plot.xmin, plot.xmax, plot.xtics);

  // Margins: room for the title, tick labels, axis labels and a legend below.
  double ytick_width = 0;
  for (double t : ya.ticks)
    ytick_width = std::max(ytick_width, text_width(tick_label(t, ya.decimals)));
  const double left = (plot.ylabel.empty() ? 8 : 30) + ytick_width + 10;
  double right = 24;
  if (!bars && !xa.ticks.empty())
    right = std::max(right, text_width(tick_label(xa.ticks.back(), xa.decimals)) / 2 + 6);
  const double top = plot.title.empty() ? 16 : 42;
  const bool below = plot.legend == LegendPosition::kBelow;
  const LegendGrid grid = legend_grid(plot);
  const double legend_top = 28 + (plot.xlabel.empty() ? 0 : 24);  // below the frame
  const double bottom = legend_top + (below ? grid.rows * kLegendRow + 8 : 0);
  const double fx = left, fy = top, fw = std::max(10.0, W - left - right),
               fh = std::max(10.0, H - top - bottom);
  auto X = [&](double x) { return fx + (x - xa.lo) / (xa.hi - xa.lo) * fw; };
  auto Y = [&](double y) { return fy + (ya.hi - y) / (ya.hi - ya.lo) * fh; };

  std::ostringstream o;
  o << "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"
    << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << plot.width << "\" height=\""
    << plot.height << "\" viewBox=\"0 0 " << plot.width << " " << plot.height
    << "\" font-family=\"sans-serif\" font-size=\"" << kFont << "\">\n"
    << "<title>" << xml_escape(plot.title) << "</title>\n"
    << "<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n";
  if (!plot.title.empty())
    o << "<text class=\"title\" x=\"" << px(W / 2) << "\" y=\"26\" text-anchor=\"middle\" "
      << "font-size=\"" << kTitleFont << "\" font-weight=\"bold\">" << xml_escape(plot.title)
      << "</text>\n";

  // Grid, ticks and their labels.
  for (double t : ya.ticks) {
    const std::string y = px(Y(t));
    o << "<line class=\"grid\" x1=\"" << px(fx) << "\" y1=\"" << y << "\" x2=\"" << px(fx + fw)
      << "\" y2=\"" << y << "\" stroke=\"#e0e0e0\"/>"
      << "<text class=\"ytick\" x=\"" << px(fx - 6) << "\" y=\"" << px(Y(t) + 4)
      << "\" text-anchor=\"end\">" << tick_label(t, ya.decimals) << "</text>\n";
  }
  if (bars) {
    const double slot = fw / double(plot.categories.size());
    for (size_t j = 0; j < plot.categories.size(); ++j)
      o << "<text class=\"xtick\" x=\"" << px(fx + (double(j) + 0.5) * slot) << "\" y=\""
        << px(fy + fh + 18) << "\" text-anchor=\"middle\">" << xml_escape(plot.categories[j])
        << "</text>\n";
  } else {
    for (double t : xa.ticks) {
      const std::string x = px(X(t));
      o << "<line class=\"grid\" x1=\"" << x << "\" y1=\"" << px(fy) << "\" x2=\"" << x
        << "\" y2=\"" << px(fy + fh) << "\" stroke=\"#e0e0e0\"/>"
        << "<text class=\"xtick\" x=\"" << x << "\" y=\"" << px(fy + fh + 18)
        << "\" text-anchor=\"middle\">" << tick_label(t, xa.decimals) << "</text>\n";
    }
  }
  o << "<rect class=\"frame\" x=\"" << px(fx) << "\" y=\"" << px(fy) << "\" width=\"" << px(fw)
    << "\" height=\"" << px(fh) << "\" fill=\"none\" stroke=\"black\"/>\n";
  if (!plot.xlabel.empty())
    o << "<text class=\"xlabel\" x=\"" << px(fx + fw / 2) << "\" y=\"" << px(fy + fh + 42)
      << "\" text-anchor=\"middle\">" << xml_escape(plot.xlabel) << "</text>\n";
  if (!plot.ylabel.empty())
    o << "<text class=\"ylabel\" transform=\"translate(18," << px(fy + fh / 2)
      << ") rotate(-90)\" text-anchor=\"middle\">" << xml_escape(plot.ylabel) << "</text>\n";

  // The data, clipped to the frame (with room for the marks of points on its edges).
  o << "<clipPath id=\"plot-area\"><rect x=\"" << px(fx - 5) << "\" y=\"" << px(fy - 5)
    << "\" width=\"" << px(fw + 10) << "\" height=\"" << px(fh + 10) << "\"/></clipPath>\n"
    << "<g clip-path=\"url(#plot-area)\">\n";
  auto error_bar = [&](double x, double y, double e, double cap) {
    o << "<line class=\"error\" x1=\"" << px(x) << "\" y1=\"" << px(Y(y - e)) << "\" x2=\"" << px(x)
      << "\" y2=\"" << px(Y(y + e)) << "\"/>";
    for (double v : {y - e, y + e})
      o << "<line class=\"cap\" x1=\"" << px(x - cap) << "\" y1=\"" << px(Y(v)) << "\" x2=\""
        << px(x + cap) << "\" y2=\"" << px(Y(v)) << "\"/>";
  };
  if (bars) {
    if (ya.lo < 0 && ya.hi > 0)
      o << "<line class=\"zero\" x1=\"" << px(fx) << "\" y1=\"" << px(Y(0)) << "\" x2=\""
        << px(fx + fw) << "\" y2=\"" << px(Y(0)) << "\" stroke=\"black\"/>\n";
    // Each category's slot: its bars side by side in series order over the middle 80 %.
    const double slot = fw / double(plot.categories.size());
    const double bw = 0.8 * slot / double(plot.series.size());
    for (size_t i = 0; i < plot.series.size(); ++i) {
      const PlotSeries& s = plot.series[i];
      o << "<g class=\"series\" fill=\"" << kColors[i % kNumColors]
        << "\" stroke=\"#333\" stroke-width=\"0.5\">\n";
      for (size_t j = 0; j < s.y.size(); ++j) {
        const double x = fx + double(j) * slot + 0.1 * slot + double(i) * bw;
        const double y0 = Y(std::max(0.0, s.y[j])), y1 = Y(std::min(0.0, s.y[j]));
        o << "<rect class=\"bar\" x=\"" << px(x) << "\" y=\"" << px(y0) << "\" width=\"" << px(bw)
          << "\" height=\"" << px(y1 - y0) << "\"/>\n";
      }
      if (!s.error.empty()) {
        o << "<g stroke=\"black\" stroke-width=\"1.5\">";
        for (size_t j = 0; j < s.y.size(); ++j)
          error_bar(fx + double(j) * slot + 0.1 * slot + (double(i) + 0.5) * bw, s.y[j], s.error[j],
                    std::min(6.0, bw / 4));
        o << "</g>\n";
      }
      o << "</g>\n";
    }
  } else {
    for (size_t i = 0; i < plot.series.size(); ++i) {
      const PlotSeries& s = plot.series[i];
      const char* c = kColors[i % kNumColors];
      o << "<g class=\"series\" stroke=\"" << c << "\" fill=\"" << c << "\">\n"
        << "<polyline class=\"line\" fill=\"none\" stroke-width=\"2\" stroke-linejoin=\"round\" "
           "points=\"";
      for (size_t k = 0; k < s.x.size(); ++k)
        o << (k ? " " : "") << px(X(s.x[k])) << "," << px(Y(s.y[k]));
      o << "\"/>\n";
      if (!s.error.empty()) {
        o << "<g stroke-width=\"1.2\">";
        for (size_t k = 0; k < s.x.size(); ++k) error_bar(X(s.x[k]), s.y[k], s.error[k], 4);
        o << "</g>\n";
      }
      if (plot.points || !s.error.empty() || s.x.size() == 1) {
        for (size_t k = 0; k < s.x.size(); ++k)
          o << "<circle class=\"point\" cx=\"" << px(X(s.x[k])) << "\" cy=\"" << px(Y(s.y[k]))
            << "\" r=\"3\" stroke=\"none\"/>";
        o << "\n";
      }
      o << "</g>\n";
    }
  }
  o << "</g>\n";

  // The legend.
  o << "<g class=\"legend\">\n";
  if (below) {
    const double x0 = (W - grid.cols * grid.col_width) / 2 + 9;
    for (size_t i = 0; i < plot.series.size(); ++i) {
      const double x = x0 + double(int(i) % grid.cols) * grid.col_width;
      const double y = fy + fh + legend_top + (double(int(i) / grid.cols) + 0.5) * kLegendRow;
      legend_sample(o, plot, i, x, y);
      o << "<text x=\"" << px(x + 32) << "\" y=\"" << px(y + 4) << "\">"
        << xml_escape(plot.series[i].title) << "</text>\n";
    }
  } else {
    double widest = 0;
    for (const PlotSeries& s : plot.series) widest = std::max(widest, text_width(s.title));
    const double bw = 8 + 24 + 8 + widest + 10, bh = double(plot.series.size()) * kLegendRow + 8;
    const double bx = fx + fw - 10 - bw, by = fy + fh - 10 - bh;
    o << "<rect x=\"" << px(bx) << "\" y=\"" << px(by) << "\" width=\"" << px(bw) << "\" height=\""
      << px(bh) << "\" fill=\"white\" fill-opacity=\"0.9\" stroke=\"#999\"/>\n";
    for (size_t i = 0; i < plot.series.size(); ++i) {
      const double y = by + 4 + (double(i) + 0.5) * kLegendRow;
      legend_sample(o, plot, i, bx + 8, y);
      o << "<text x=\"" << px(bx + 40) << "\" y=\"" << px(y + 4) << "\">"
        << xml_escape(plot.series[i].title) << "</text>\n";
    }
  }
  o << "</g>\n</svg>\n";
  return o.str();
}

std::string plot_csv(const Plot& plot) {
  std::ostringstream o;
  if (!plot.categories.empty()) {
    o << "category";
    for (const PlotSeries& s : plot.series) {
      o << ',' << csv_field(s.title);
      if (!s.error.empty()) o << ',' << csv_field(s.title + " error");
    }
    o << "\n";
    for (size_t j = 0; j < plot.categories.size(); ++j) {
      o << csv_field(plot.categories[j]);
      for (const PlotSeries& s : plot.series) {
        o << ',' << exact_number(s.y[j]);
        if (!s.error.empty()) o << ',' << exact_number(s.error[j]);
      }
      o << "\n";
    }
    return o.str();
  }
  const bool errors = has_errors(plot);
  o << "x,y," << (errors ? "error," : "") << "series\n";
  for (const PlotSeries& s : plot.series)
    for (size_t k = 0; k < s.x.size(); ++k) {
      o << exact_number(s.x[k]) << ',' << exact_number(s.y[k]) << ',';
      if (errors) o << (s.error.empty() ? "" : exact_number(s.error[k])) << ',';
      o << csv_field(s.title) << "\n";
    }
  return o.str();
}

PlotFiles write_plot(const Plot& plot, const fs::path& dir, const std::string& name) {
  check_name(name);
  check_plot(plot, name);
  const PlotFiles files{dir / (name + ".svg"), dir / (name + ".plot.csv")};
  write_text_atomic(files.svg, plot_svg(plot));
  write_text_atomic(files.data, plot_csv(plot));
  return files;
}

}  // namespace bodyshape
