// Plots of the evaluation: line plots (optionally with error bars) and bar
// charts with error bars, drawn by gnuplot (Debian package gnuplot-nox). For every plot NAME the
// writer leaves, in the output folder, the data (NAME.dat), the gnuplot script that draws it
// (NAME.gp: `cd DIR && gnuplot NAME.gp` redraws both pictures) and the pictures NAME.svg and
// NAME.png. gnuplot runs in a private temporary folder and the four files are renamed into place
// only once it has succeeded, so a failed plot never leaves a half-written picture.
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

struct Plot {
  std::string title;   ///< shown above the plot
  std::string xlabel;  ///< with the unit, e.g. "distance to the ground truth (mm)"
  std::string ylabel;  ///< with the unit
  /// Bar chart when non-empty: one cluster of bars per category, one bar per series in each
  /// (series[i].y[j] is series i's bar in category j). Line plot otherwise.
  std::vector<std::string> categories;
  std::vector<PlotSeries> series;
  bool points = false;  ///< line plot: mark the points too (linespoints)
  /// Axis ranges; equal bounds (the default) let gnuplot choose.
  double xmin = 0, xmax = 0, ymin = 0, ymax = 0;
  double xtics = 0;  ///< spacing of the x tics (e.g. 1 for counts); 0 lets gnuplot choose
  /// gnuplot `set key` position, e.g. "bottom right", or "below" (under the plot, for many
  /// series or when curves fill the plot area).
  std::string legend_position = "bottom right";
};

struct PlotOptions {
  /// The gnuplot program: a name looked up on PATH or a path.
  std::string gnuplot = "gnuplot";
  /// gnuplot terminal of the PNG picture. gnuplot-nox offers "pngcairo" (anti-aliased; default)
  /// and "png" (libgd).
  std::string png_terminal = "pngcairo";
  int width = 900, height = 560;  ///< picture size, pixels (SVG: the same in its units)
};

/// The four files of a plot.
struct PlotFiles {
  std::filesystem::path data, script, svg, png;
};

/// The gnuplot script of `plot` reading its data from `data_file` (a bare file name, relative to
/// the folder gnuplot runs in) and writing `name`.svg and `name`.png there.
std::string gnuplot_script(const Plot& plot, const std::string& name, const std::string& data_file,
                           const PlotOptions& options = {});

/// The data file of `plot` as gnuplot_script reads it: line plots one block per series (x y
/// [error]) separated by two blank lines; bar charts one row per category (quoted name, then
/// value and error of every series).
std::string plot_data(const Plot& plot);

/// Writes DIR/NAME.{dat,gp,svg,png} (see above). InvalidInput for an empty plot, a series whose
/// sizes disagree, non-finite values or a name that is not a plain file stem; IOError naming
/// the plot for a gnuplot that cannot be started (not installed: install gnuplot-nox, or set
/// PlotOptions::gnuplot), that fails (with its error output), or that leaves no picture.
PlotFiles write_plot(const Plot& plot, const std::filesystem::path& dir, const std::string& name,
                     const PlotOptions& options = {});

}  // namespace bodyshape
