#include "bodyshape/eval/plot.h"

#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstring>
#include <iomanip>
#include <random>
#include <sstream>

#include "bodyshape/core/error.h"
#include "bodyshape/io/atomic_file.h"

extern char** environ;

namespace bodyshape {

namespace fs = std::filesystem;

namespace {

// A string for the gnuplot script: single-quoted, where gnuplot interprets nothing (no backquote
// command substitution, no escapes); a quote is doubled and a line break becomes a space.
// `noenhanced` is set wherever it is used, so underscores and carets print as written.
std::string script_string(const std::string& s) {
  std::string r = "'";
  for (char c : s) {
    if (c == '\'') r += '\'';
    r += c == '\n' ? ' ' : c;
  }
  return r + "'";
}

// A string column of the data file: double-quoted (a data file runs no commands), quote and
// backslash escaped.
std::string data_string(const std::string& s) {
  std::string r = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\') r += '\\';
    r += c == '\n' ? ' ' : c;
  }
  return r + "\"";
}

void validate_plot(const Plot& plot, const std::string& name) {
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
    finite(s.x, "x");
    finite(s.y, "y");
    finite(s.error, "error");
  }
}

void validate_name(const std::string& name) {
  if (name.empty() || name.find('/') != std::string::npos || name[0] == '.' ||
      name.find_first_of("'\"\\ ") != std::string::npos)
    throw InvalidInput("plot name \"" + name +
                       "\" is not a plain file stem (no slashes, quotes, spaces or leading dot)");
}

// Runs `program script` in folder `cwd`, stdout and stderr into cwd/log. Returns the exit status
// (or throws IOError naming the plot when the program cannot be started).
int run_in(const std::string& program, const fs::path& cwd, const std::string& script,
           const std::string& log, const std::string& plot_name) {
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addchdir_np(&fa, cwd.c_str());
  posix_spawn_file_actions_addopen(&fa, 0, "/dev/null", O_RDONLY, 0);
  posix_spawn_file_actions_addopen(&fa, 1, log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_adddup2(&fa, 1, 2);
  std::vector<std::string> args = {program, script};
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  pid_t pid = 0;
  const int rc = posix_spawnp(&pid, program.c_str(), &fa, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&fa);
  if (rc != 0) {
    throw IOError(plot_name, "cannot run gnuplot \"" + program + "\": " + std::strerror(rc) +
                                 (rc == ENOENT ? " (install the Debian package gnuplot-nox, or "
                                                 "give the gnuplot program's path)"
                                               : ""));
  }
  int status = 0;
  while (waitpid(pid, &status, 0) < 0) {
    if (errno != EINTR) throw IOError(plot_name, std::string("waitpid: ") + std::strerror(errno));
  }
  if (WIFEXITED(status)) return WEXITSTATUS(status);
  return 128 + (WIFSIGNALED(status) ? WTERMSIG(status) : 0);
}

}  // namespace

std::string plot_data(const Plot& plot) {
  std::ostringstream o;
  o << std::setprecision(9);
  if (!plot.categories.empty()) {
    o << "# category";
    for (const PlotSeries& s : plot.series) o << " | " << s.title << ": value error";
    o << "\n";
    for (size_t j = 0; j < plot.categories.size(); ++j) {
      o << data_string(plot.categories[j]);
      for (const PlotSeries& s : plot.series)
        o << ' ' << s.y[j] << ' ' << (s.error.empty() ? 0.0 : s.error[j]);
      o << "\n";
    }
    return o.str();
  }
  for (size_t i = 0; i < plot.series.size(); ++i) {
    const PlotSeries& s = plot.series[i];
    if (i > 0) o << "\n\n";
    o << "# series " << i << ": " << s.title << " (x y" << (s.error.empty() ? "" : " error")
      << ")\n";
    for (size_t k = 0; k < s.x.size(); ++k) {
      o << s.x[k] << ' ' << s.y[k];
      if (!s.error.empty()) o << ' ' << s.error[k];
      o << "\n";
    }
  }
  return o.str();
}

std::string gnuplot_script(const Plot& plot, const std::string& name, const std::string& data_file,
                           const PlotOptions& options) {
  std::ostringstream o;
  o << "# Drawn by bodyshape eval. Redraw in this folder: gnuplot " << name << ".gp\n"
    << "set encoding utf8\n"
    << "set title " << script_string(plot.title) << " noenhanced\n"
    << "set xlabel " << script_string(plot.xlabel) << " noenhanced\n"
    << "set ylabel " << script_string(plot.ylabel)
    << " noenhanced\n"
    // A key below the plot without a box: gnuplot's box there overlaps the x label.
    << "set key " << plot.legend_position << " noenhanced "
    << (plot.legend_position.find("below") != std::string::npos ? "nobox" : "box opaque") << "\n"
    << "set grid\n";
  if (plot.xtics > 0) o << "set xtics " << plot.xtics << "\n";
  if (plot.xmin != plot.xmax) o << "set xrange [" << plot.xmin << ":" << plot.xmax << "]\n";
  if (plot.ymin != plot.ymax) o << "set yrange [" << plot.ymin << ":" << plot.ymax << "]\n";
  const std::string data = "'" + data_file + "'";
  std::ostringstream p;
  p << "plot ";
  if (!plot.categories.empty()) {
    bool errors = false;
    for (const PlotSeries& s : plot.series) errors = errors || !s.error.empty();
    o << "set style data histogram\n"
      << (errors ? "set style histogram errorbars gap 2 lw 1.5\n"
                 : "set style histogram clustered gap 2\n")
      << "set style fill solid 0.75 border -1\n"
      << "set boxwidth 0.9\n"
      << "set xzeroaxis lt -1\n";
    for (size_t i = 0; i < plot.series.size(); ++i) {
      const int col = 2 + 2 * static_cast<int>(i);
      p << (i ? ", \\\n     " : "") << (i ? "''" : data) << " using " << col;
      if (errors) p << ":" << col + 1;
      if (i == 0) p << ":xtic(1)";
      p << " title " << script_string(plot.series[i].title);
    }
  } else {
    for (size_t i = 0; i < plot.series.size(); ++i) {
      const PlotSeries& s = plot.series[i];
      p << (i ? ", \\\n     " : "") << data << " index " << i;
      if (!s.error.empty())
        p << " using 1:2:3 with yerrorlines";
      else
        p << " using 1:2 with " << (plot.points ? "linespoints" : "lines");
      p << " lw 2 title " << script_string(s.title);
    }
  }
  p << "\n";
  o << "set terminal svg size " << options.width << "," << options.height
    << " dynamic background rgb 'white' font 'Sans,13'\n"
    << "set output '" << name << ".svg'\n"
    << p.str() << "set terminal " << options.png_terminal << " size " << options.width << ","
    << options.height << " font 'Sans,11'\n"
    << "set output '" << name << ".png'\n"
    << "replot\n"
    << "set output\n";
  return o.str();
}

PlotFiles write_plot(const Plot& plot, const fs::path& dir, const std::string& name,
                     const PlotOptions& options) {
  validate_name(name);
  validate_plot(plot, name);
  const std::string label = (dir / name).string();
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) throw IOError(dir.string(), "cannot create folder: " + ec.message());
  // gnuplot writes into a private temporary folder beside the outputs (same file system, so
  // the final renames are atomic); the script refers to bare file names so that it also runs
  // unchanged in `dir` afterwards.
  std::random_device rd;
  const fs::path tmp =
      dir / ("." + name + ".plot" + std::to_string(getpid()) + "-" + std::to_string(rd()));
  fs::create_directories(tmp, ec);
  if (ec) throw IOError(tmp.string(), "cannot create folder: " + ec.message());
  struct Cleanup {
    fs::path p;
    ~Cleanup() {
      std::error_code e;
      fs::remove_all(p, e);
    }
  } cleanup{tmp};

  const std::string dat = name + ".dat", gp = name + ".gp";
  write_text_atomic(tmp / dat, plot_data(plot));
  write_text_atomic(tmp / gp, gnuplot_script(plot, name, dat, options));
  // A program given as a relative path must not be resolved in the temporary folder.
  std::string program = options.gnuplot;
  if (program.find('/') != std::string::npos) program = fs::absolute(program).string();
  const int status = run_in(program, tmp, gp, "gnuplot.log", label);
  std::string log;
  try {
    log = read_text_file(tmp / "gnuplot.log");
  } catch (const IOError&) {
  }
  if (status != 0)
    throw IOError(label, "gnuplot \"" + program + "\" failed (exit status " +
                             std::to_string(status) + "): " + log);
  for (const char* ext : {".svg", ".png"}) {
    const fs::path f = tmp / (name + ext);
    if (!fs::exists(f) || fs::file_size(f) == 0)
      throw IOError(label, std::string("gnuplot wrote no ") + ext + " picture: " + log);
  }
  PlotFiles files{dir / dat, dir / gp, dir / (name + ".svg"), dir / (name + ".png")};
  for (const auto& [from, to] :
       {std::pair{tmp / dat, files.data}, std::pair{tmp / gp, files.script},
        std::pair{tmp / (name + ".svg"), files.svg}, std::pair{tmp / (name + ".png"), files.png}}) {
    fs::rename(from, to, ec);
    if (ec) throw IOError(to.string(), "cannot move the plot into place: " + ec.message());
  }
  return files;
}

}  // namespace bodyshape
