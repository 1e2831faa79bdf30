// Charts as SVG documents, drawn here without any external program: line plots (optionally with
// point marks and ± error bars) and bar charts with one cluster of bars per category (optionally
// with error bars). write_plot leaves, for a plot NAME, the picture NAME.svg and its data
// NAME.plot.csv (a plain CSV table; the ".plot" keeps it apart from a table NAME.csv of the same
// folder). The output is deterministic: numbers are written with a fixed format, so the same
// plot always gives the same bytes.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

namespace bodyshape {

/// One curve (line plot) or one group of bars (bar chart).
struct PlotSeries {
  std::string title;      ///< legend entry
  std::vector<double> x;  ///< line plot: abscissae (ignored by bar charts)
  std::vector<double> y;  ///< ordinates; bar chart: one per category
  /// Optional ± error (standard deviation) per point, drawn as error bars; empty = none.
  std::vector<double> error;
};

enum class LegendPosition {
  kBottomRight,  ///< inside the plot area, in its bottom right corner
  kBelow,        ///< under the plot (for many series, or when curves fill the plot area)
};

struct Plot {
  std::string title;   ///< shown above the plot
  std::string xlabel;  ///< with the unit, e.g. "distance to the ground truth (mm)"
  std::string ylabel;  ///< with the unit
  /// Bar chart when non-empty: one cluster of bars per category, one bar per series in each
  /// (series[i].y[j] is series i's bar in category j). Line plot otherwise.
  std::vector<std::string> categories;
  std::vector<PlotSeries> series;
  bool points = false;  ///< line plot: mark the points too
  /// Axis ranges; equal bounds (the default) choose the range from the data (with the error
  /// bars; bar charts include 0), widened to the nearest ticks.
  double xmin = 0, xmax = 0, ymin = 0, ymax = 0;
  double xtics = 0;  ///< line plot: spacing of the x ticks (e.g. 1 for counts); 0 = nice_ticks
  LegendPosition legend = LegendPosition::kBottomRight;
  int width = 900, height = 560;  ///< picture size, pixels
};

/// The two files of a plot.
struct PlotFiles {
  std::filesystem::path svg, data;
};

/// The ticks of an axis over [lo, hi]: the multiples of a step of 1, 2 or 5 × 10^k within it,
/// the step chosen as the smallest of those giving at most `intervals` intervals over the range.
/// Empty unless lo < hi (both finite) and intervals >= 1.
std::vector<double> nice_ticks(double lo, double hi, int intervals = 6);

/// InvalidInput "plot NAME: ..." for an empty plot, a series whose sizes disagree, a line series
/// without points, non-finite values or ranges, negative x tic spacing or errors, or a size
/// outside 100..10000 pixels.
void check_plot(const Plot& plot, const std::string& name);

/// The SVG document of `plot` (checked as by check_plot, named by its title).
std::string plot_svg(const Plot& plot);

/// The data of `plot` as CSV with a header row. Line plots: one row per point, columns x, y,
/// error (only if some series has errors; empty for a series without) and series (the title);
/// the numeric columns come first so that numpy.loadtxt(usecols=...) reads them whatever the
/// titles hold. Bar charts: one row per category, columns category, then each series' value
/// (headed by its title) and, if it has errors, its error ("TITLE error"). Text fields are
/// quoted as RFC 4180 says when they hold a comma, quote or line break; numbers are written in
/// the shortest form that reads back as the same double.
std::string plot_csv(const Plot& plot);

/// Writes DIR/NAME.svg and DIR/NAME.plot.csv, each atomically (io/atomic_file.h). InvalidInput
/// naming the plot for a bad plot (check_plot) or a name that is not a plain file stem (empty,
/// a slash, a quote, a backslash, a space or a leading dot), before anything is written.
PlotFiles write_plot(const Plot& plot, const std::filesystem::path& dir, const std::string& name);

}  // namespace bodyshape
