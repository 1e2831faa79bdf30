#include "bodyshape/report/report.h"

#include <algorithm>
#include <sstream>
#include <system_error>

#include "bodyshape/core/enum_names.h"
#include "bodyshape/core/error.h"
#include "bodyshape/io/atomic_file.h"
#include "bodyshape/io/folder_path.h"
#include "page.h"

namespace bodyshape {

using namespace report_detail;

const char* to_string(ReportKind k) {
  constexpr EnumNames<ReportKind, 2> names{
      {{ReportKind::kEvaluation, "evaluation"}, {ReportKind::kFit, "fit"}}};
  return enum_name(names, k);
}

std::string ReportResult::summary() const {
  std::ostringstream s;
  s << to_string(kind) << " report " << out.string() << ": " << tables << " tables, " << plots
    << " plots, " << renders << " renders, " << bytes / 1024 << " KiB";
  if (!warnings.empty()) s << ", " << warnings.size() << " warnings";
  return s.str();
}

namespace {

// The files of the folder and of its direct sub-folders (relative paths, sorted), without
// hidden files (atomic writes' temporaries start with a dot) and without the report itself.
std::vector<fs::path> folder_files(const fs::path& dir, const fs::path& out) {
  std::vector<fs::path> files;
  std::error_code ec;
  for (auto it = fs::recursive_directory_iterator(dir, ec); !ec && it != fs::end(it);
       it.increment(ec)) {
    const fs::path rel = fs::relative(it->path(), dir);
    if (rel.filename().string().starts_with(".")) {
      if (it->is_directory()) it.disable_recursion_pending();
      continue;
    }
    if (it->is_directory()) {
      if (it.depth() >= 1) it.disable_recursion_pending();
      continue;
    }
    if (!it->is_regular_file()) continue;
    if (!is_inside(it->path(), dir)) continue;  // a symbolic link out of the folder
    if (fs::weakly_canonical(it->path()) == fs::weakly_canonical(out)) continue;
    files.push_back(rel);
  }
  if (ec) throw IOError(dir.string(), "cannot list the folder: " + ec.message());
  std::sort(files.begin(), files.end());
  return files;
}

std::string eval_title(const ojson& metrics, const fs::path& dir) {
  for (const char* key : {"experiment", "name", "title"}) {
    if (metrics.contains(key) && metrics[key].is_string() &&
        !metrics[key].get<std::string>().empty())
      return "Evaluation report: " + metrics[key].get<std::string>();
  }
  return "Evaluation report: " + folder_path(dir).filename().string();
}

std::string eval_page(const ReportOptions& o, const fs::path& out, ReportResult& r) {
  const fs::path metrics_file = o.dir / "metrics.json";
  const ojson metrics = read_json_file(metrics_file);
  if (!metrics.is_object())
    throw IOError(metrics_file.string(), "expected a JSON object at the top level");
  r.title = o.title.empty() ? eval_title(metrics, o.dir) : o.title;

  Page p{{}, &r, &o};
  const std::vector<fs::path> files = folder_files(o.dir, out);
  std::vector<fs::path> csvs, others;
  // Plot stems in file order: stem -> (svg, png).
  std::vector<std::pair<fs::path, std::pair<fs::path, fs::path>>> plots;
  for (const fs::path& f : files) {
    const std::string e = lower_ext(f);
    if (e == ".csv") {
      csvs.push_back(f);
    } else if (e == ".svg" || e == ".png") {
      fs::path stem = f;
      stem.replace_extension();
      auto it =
          std::find_if(plots.begin(), plots.end(), [&](const auto& s) { return s.first == stem; });
      if (it == plots.end()) {
        plots.push_back({stem, {}});
        it = plots.end() - 1;
      }
      (e == ".svg" ? it->second.first : it->second.second) = f;
    } else if (f != "metrics.json") {
      others.push_back(f);
    }
  }

  // A plot's data (NAME.plot.csv beside NAME.svg, io/plot.h) is named in its caption rather
  // than shown as a table: the figure shows it.
  const std::string data_suffix = ".plot.csv";
  std::vector<fs::path> plot_data;
  std::erase_if(csvs, [&](const fs::path& f) {
    const std::string n = f.filename().string();
    if (!n.ends_with(data_suffix)) return false;
    const fs::path stem = f.parent_path() / n.substr(0, n.size() - data_suffix.size());
    const bool is_plot =
        std::any_of(plots.begin(), plots.end(), [&](const auto& s) { return s.first == stem; });
    if (is_plot) plot_data.push_back(f);
    return is_plot;
  });

  p.paragraph("Folder: " + folder_path(o.dir).string() + " — " + std::to_string(plots.size()) +
                  " plots, " + std::to_string(csvs.size()) + " tables.",
              "note");
  if (!plots.empty()) {
    p.heading(2, "Plots");
    p.open_gallery();
    for (const auto& [stem, pair] : plots) {
      const auto& [svg, png] = pair;
      std::string caption = svg.empty() ? png.string() : svg.string();
      if (!svg.empty() && !png.empty()) caption += " (also as " + png.string() + ")";
      fs::path data = stem;
      data += data_suffix;
      if (std::find(plot_data.begin(), plot_data.end(), data) != plot_data.end())
        caption += "; data: " + data.string();
      if (!svg.empty()) {
        p.figure(svg_uri(o.dir / svg), stem.string(), caption, "plot svg");
      } else {
        p.figure(png_uri(o.dir / png), stem.string(), caption, "plot png");
      }
      ++r.plots;
    }
    p.close_gallery();
  }
  p.heading(2, "Metrics (metrics.json)");
  emit_json(p, metrics, "", 2);
  if (!csvs.empty()) {
    p.heading(2, "Tables");
    for (const fs::path& f : csvs) emit_csv(p, o.dir / f, f.string());
  }
  if (!others.empty()) {
    p.heading(2, "Other files");
    Rows rows{{"file", "bytes"}};
    for (const fs::path& f : others) {
      std::error_code ec;
      const auto size = fs::file_size(o.dir / f, ec);
      rows.push_back({f.string(), ec ? "?" : std::to_string(size)});
    }
    p.table(rows, true);
  }
  return p.body;
}

void check_options(const ReportOptions& o) {
  if (o.dir.empty()) throw InvalidInput("report: no folder given");
  if (o.max_table_rows < 1) throw InvalidInput("report: max_table_rows must be at least 1");
  if (o.max_array_items < 1) throw InvalidInput("report: max_array_items must be at least 1");
  if (o.render_frames < 0) throw InvalidInput("report: render_frames must be >= 0");
  if (o.render_width < 16 || o.render_width > 4096 || o.render_height < 16 ||
      o.render_height > 4096)
    throw InvalidInput("report: render width and height must be in [16, 4096] pixels");
  if (!(o.scan_opacity >= 0 && o.scan_opacity <= 1))
    throw InvalidInput("report: scan_opacity must be in [0, 1]");
}

}  // namespace

ReportKind detect_report_kind(const fs::path& dir) {
  std::error_code ec;
  if (!fs::exists(dir, ec)) throw IOError(dir.string(), "no such folder");
  if (!fs::is_directory(dir, ec)) throw IOError(dir.string(), "not a folder");
  if (fs::is_regular_file(dir / "metrics.json", ec)) return ReportKind::kEvaluation;
  if (fs::is_regular_file(dir / "result.json", ec)) return ReportKind::kFit;
  throw InvalidInput(dir.string() +
                     ": neither an evaluation folder (no metrics.json, written by `bodyshape "
                     "eval`) nor a fit folder (no result.json, written by `bodyshape fit`)");
}

ReportResult write_report(const ReportOptions& options) {
  check_options(options);
  ReportResult r;
  r.kind = detect_report_kind(options.dir);
  r.out = options.out.empty() ? options.dir / "report.html" : options.out;
  std::string body;
  if (r.kind == ReportKind::kEvaluation) {
    body = eval_page(options, r.out, r);
  } else {
    const fs::path result_file = options.dir / "result.json";
    const ojson res = read_json_file(result_file);
    if (!res.is_object() || str(res, "format") != "bodyshape-fit")
      throw IOError(result_file.string(),
                    "not a bodyshape fit result (expected \"format\": \"bodyshape-fit\")");
    r.title = options.title.empty() ? "Fit report: " + folder_path(options.dir).filename().string()
                                    : options.title;
    try {
      body = fit_page(options, res, r);
    } catch (const nlohmann::json::exception& e) {
      throw IOError(result_file.string(), std::string("malformed: ") + e.what());
    }
  }
  if (!r.warnings.empty()) {
    // Said once more at the top, so a reader sees at once that something is missing.
    std::string list = "<div class=\"warning\"><b>Incomplete:</b><ul>";
    for (const auto& w : r.warnings) list += "<li>" + escape(w) + "</li>";
    body = list + "</ul></div>\n" + body;
  }
  const std::string html = page_html(r.title, body, folder_path(options.dir));
  write_text_atomic(r.out, html);
  r.bytes = html.size();
  return r;
}

}  // namespace bodyshape
