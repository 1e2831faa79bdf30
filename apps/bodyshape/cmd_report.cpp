// `bodyshape report DIR`: one self-contained HTML page of an evaluation or a fit folder
// (docs/REPORT.md).
#include <iostream>
#include <memory>

#include "bodyshape/report/report.h"
#include "commands.h"
#include "progress.h"

namespace bodyshape::cli {
namespace {

const CommandRegistrar kReport(650, [](CLI::App& app) {
  auto o = std::make_shared<ReportOptions>();
  auto dir = std::make_shared<std::string>();
  auto out = std::make_shared<std::string>();
  auto* cmd = app.add_subcommand(
      "report",
      "One self-contained HTML page (plots, tables, renders; opens offline) of a folder written "
      "by `bodyshape eval` (metrics.json, *.csv, *.svg/*.png) or `bodyshape fit` (result.json, "
      "body_standard.ply, frames/)");
  cmd->add_option("dir", *dir, "The evaluation or fit folder")->required();
  cmd->add_option("--out,-o", *out, "Output HTML file (default: DIR/report.html)");
  cmd->add_option("--title", o->title, "Page title (default: from metrics.json or the folder)");
  cmd->add_option("--max-rows", o->max_table_rows,
                  "CSV tables longer than this show their first rows and a note")
      ->check(CLI::Range(1, 1000000))
      ->capture_default_str();
  cmd->add_option("--frames", o->render_frames,
                  "Fit folders: frames rendered with their scan overlaid (evenly spaced; 0: only "
                  "the standard posture)")
      ->check(CLI::Range(0, 1000))
      ->capture_default_str();
  cmd->add_option("--width", o->render_width, "Fit folders: render pixels per view")
      ->check(CLI::Range(16, 4096))
      ->capture_default_str();
  cmd->add_option("--height", o->render_height, "Fit folders: render pixels per view")
      ->check(CLI::Range(16, 4096))
      ->capture_default_str();
  cmd->add_option("--scan-opacity", o->scan_opacity, "Fit folders: opacity of the scans")
      ->check(finite_range(0.0, 1.0))
      ->capture_default_str();
  cmd->add_option("--scans", o->scans_dir,
                  "Fit folders: the folder the scan paths of result.json are relative to (where "
                  "`bodyshape fit` ran; default: the current folder); scans outside it and the "
                  "fit folder are not read")
      ->check(CLI::ExistingDirectory);
  cmd->callback([o, dir, out] {
    ReportOptions opt = *o;
    opt.dir = *dir;
    opt.out = *out;
    std::unique_ptr<Progress> bar;
    opt.progress = [&bar](int done, int total, const std::string& note) {
      if (!bar) bar = std::make_unique<Progress>("report: rendering", total);
      bar->update(done, note);
    };
    const ReportResult r = write_report(opt);
    if (bar) bar->finish();
    for (const auto& w : r.warnings) std::cerr << "report: warning: " << w << "\n";
    std::cout << r.summary() << "\n";
  });
});

}  // namespace
}  // namespace bodyshape::cli
