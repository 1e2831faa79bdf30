#include "bodyshape/report/report.h"

#include <openssl/evp.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <limits>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
#include <system_error>

#include "bodyshape/core/error.h"
#include "bodyshape/fit/scan_input.h"
#include "bodyshape/io/atomic_file.h"
#include "bodyshape/io/mesh_io.h"
#include "bodyshape/render/render.h"

// CSV (RFC 4180: quoted fields, doubled quotes, line breaks inside quotes) is parsed by
// Debian's libcsv; PNG headers are checked with stb_image and renders encoded with
// stb_image_write (both from Debian's libstb, as in render.cpp).
#include <csv.h>
#include <stb/stb_image.h>
extern "C" {
int stbi_write_png_to_func(void (*func)(void*, void*, int), void* context, int w, int h, int comp,
                           const void* data, int stride_in_bytes);
}

namespace bodyshape {

namespace fs = std::filesystem;
// ordered_json keeps the keys in the file's order (the writer's order is the reading order).
using ojson = nlohmann::ordered_json;

const char* to_string(ReportKind k) {
  switch (k) {
    case ReportKind::kEvaluation:
      return "evaluation";
    case ReportKind::kFit:
      return "fit";
  }
  return "unknown";
}

std::string ReportResult::summary() const {
  std::ostringstream s;
  s << to_string(kind) << " report " << out.string() << ": " << tables << " tables, " << plots
    << " plots, " << renders << " renders, " << bytes / 1024 << " KiB";
  if (!warnings.empty()) s << ", " << warnings.size() << " warnings";
  return s.str();
}

namespace {

// ---------------------------------------------------------------------------------------------
// HTML building blocks.

std::string escape(std::string_view s) {
  std::string out;
  out.reserve(s.size());
  for (const char c : s) {
    switch (c) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      case '\'':
        out += "&#39;";
        break;
      default:
        out += c;
    }
  }
  return out;
}

std::string base64(std::string_view bytes) {
  std::string out(4 * ((bytes.size() + 2) / 3) + 1, '\0');
  const int n = EVP_EncodeBlock(reinterpret_cast<unsigned char*>(out.data()),
                                reinterpret_cast<const unsigned char*>(bytes.data()),
                                static_cast<int>(bytes.size()));
  out.resize(size_t(n));
  return out;
}

std::string data_uri(const char* mime, std::string_view bytes) {
  return std::string("data:") + mime + ";base64," + base64(bytes);
}

// Six significant digits: enough for metres to the micrometre and for seconds; integers as such.
std::string number_text(double v) {
  if (!std::isfinite(v)) return std::isnan(v) ? "NaN" : (v > 0 ? "inf" : "-inf");
  if (v == std::round(v) && std::abs(v) < 1e15) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.0f", v);
    return buf;
  }
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.6g", v);
  return buf;
}

std::string fixed(double v, int digits) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", digits, v);
  return buf;
}

bool looks_numeric(const std::string& s) {
  if (s.empty()) return false;
  char* end = nullptr;
  std::strtod(s.c_str(), &end);
  return end == s.c_str() + s.size();
}

// The page under construction and what it counts.
struct Page {
  std::string body;
  ReportResult* result = nullptr;
  const ReportOptions* options = nullptr;

  void heading(int level, const std::string& text) {
    const std::string h = "h" + std::to_string(std::clamp(level, 1, 6));
    body += "<" + h + ">" + escape(text) + "</" + h + ">\n";
  }
  void paragraph(const std::string& text, const char* cls = nullptr) {
    body += cls ? std::string("<p class=\"") + cls + "\">" : std::string("<p>");
    body += escape(text) + "</p>\n";
  }
  void warn(const std::string& text) {
    result->warnings.push_back(text);
    paragraph(text, "warning");
  }
  // rows[0] is the header when `header`; cells are plain text (escaped here).
  void table(const std::vector<std::vector<std::string>>& rows, bool header,
             const std::string& caption = {}) {
    ++result->tables;
    body += "<div class=\"scroll\"><table>\n";
    if (!caption.empty()) body += "<caption>" + escape(caption) + "</caption>\n";
    size_t columns = 0;
    for (const auto& r : rows) columns = std::max(columns, r.size());
    for (size_t i = 0; i < rows.size(); ++i) {
      const bool th = header && i == 0;
      body += th ? "<thead><tr>" : "<tr>";
      for (size_t c = 0; c < columns; ++c) {
        const std::string cell = c < rows[i].size() ? rows[i][c] : std::string();
        if (th) {
          body += "<th>" + escape(cell) + "</th>";
        } else {
          body += looks_numeric(cell) ? "<td class=\"num\">" : "<td>";
          body += escape(cell) + "</td>";
        }
      }
      body += th ? "</tr></thead>\n" : "</tr>\n";
    }
    body += "</table></div>\n";
  }
  void open_gallery() { body += "<div class=\"gallery\">\n"; }
  void close_gallery() { body += "</div>\n"; }
  void figure(const std::string& uri, const std::string& alt, const std::string& caption,
              const char* cls) {
    body += std::string("<figure><img class=\"") + cls + "\" src=\"" + uri + "\" alt=\"" +
            escape(alt) + "\"><figcaption>" + escape(caption) + "</figcaption></figure>\n";
  }
};

const char* kStyle = R"(
body { font-family: sans-serif; margin: 1.5em auto; max-width: 1100px; padding: 0 1em;
       color: #222; background: #fff; }
h1 { font-size: 1.6em; border-bottom: 2px solid #ccc; padding-bottom: .2em; }
h2 { font-size: 1.3em; margin-top: 1.6em; border-bottom: 1px solid #ddd; }
h3, h4, h5, h6 { font-size: 1.05em; margin-top: 1.2em; }
.scroll { overflow-x: auto; margin: .5em 0 1em; }
table { border-collapse: collapse; font-size: .9em; }
caption { text-align: left; font-weight: bold; padding: .3em 0; }
th, td { border: 1px solid #ccc; padding: .2em .5em; text-align: left; vertical-align: top; }
th { background: #eee; }
tr:nth-child(even) td { background: #f7f7f7; }
td.num { text-align: right; font-variant-numeric: tabular-nums; }
.gallery { display: flex; flex-wrap: wrap; gap: 1em; align-items: flex-start; }
.gallery figure { flex: 1 1 480px; max-width: 100%; }
figure { margin: 1em 0; }
details > summary { cursor: pointer; color: #333; margin: .3em 0; }
figcaption { font-size: .9em; color: #555; }
img.plot { max-width: 100%; height: auto; border: 1px solid #eee; }
img.plot.svg { width: 100%; }
img.plot.chart { max-width: 640px; }
img.render { max-width: 100%; height: auto; border: 1px solid #eee; }
.warning { color: #8a4b00; background: #fff4e0; border-left: 4px solid #e0a030; padding: .3em .6em; }
.note { color: #555; font-size: .9em; }
footer { margin-top: 3em; font-size: .8em; color: #777; }
)";

// The folder as an absolute path without a trailing separator ("." and "DIR/" name it too).
fs::path folder_path(const fs::path& dir) {
  std::error_code ec;
  fs::path p = fs::weakly_canonical(fs::absolute(dir), ec);
  if (ec) p = fs::absolute(dir).lexically_normal();
  if (p.filename().empty() && p.has_parent_path()) p = p.parent_path();
  return p;
}

std::string page_html(const std::string& title, const std::string& body, const fs::path& source) {
  std::string h = "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n";
  h += "<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n";
  h += "<title>" + escape(title) + "</title>\n<style>" + kStyle + "</style>\n</head>\n<body>\n";
  h += "<h1>" + escape(title) + "</h1>\n" + body;
  h += "<footer>Written by bodyshape " BODYSHAPE_VERSION " (<code>bodyshape report</code>) from " +
       escape(source.string()) + ".</footer>\n</body>\n</html>\n";
  return h;
}

// ---------------------------------------------------------------------------------------------
// JSON as tables.

bool is_primitive(const ojson& v) {
  return v.is_primitive();
}

// A value shown in one cell: a primitive or an array of primitives.
bool is_leaf(const ojson& v) {
  if (is_primitive(v)) return true;
  if (!v.is_array()) return false;
  return std::all_of(v.begin(), v.end(), [](const ojson& e) { return is_primitive(e); });
}

bool is_flat_object(const ojson& v) {
  if (!v.is_object() || v.empty()) return false;
  return std::all_of(v.begin(), v.end(), [](const ojson& e) { return is_leaf(e); });
}

// {"ours": {"mean": 1, "std": 2}, "sscape": {...}}: a row per key, a column per inner key.
bool is_matrix(const ojson& v) {
  if (!v.is_object() || v.empty()) return false;
  return std::all_of(v.begin(), v.end(), [](const ojson& e) { return is_flat_object(e); });
}

// [{"frame": 0, "mean": ...}, ...]: a row per element.
bool is_record_array(const ojson& v) {
  if (!v.is_array() || v.empty()) return false;
  return std::all_of(v.begin(), v.end(), [](const ojson& e) { return is_flat_object(e); });
}

std::string leaf_text(const ojson& v, int max_items) {
  if (v.is_null()) return "null";
  if (v.is_boolean()) return v.get<bool>() ? "true" : "false";
  if (v.is_number()) return number_text(v.get<double>());
  if (v.is_string()) return v.get<std::string>();
  // An array of primitives.
  const bool numeric =
      std::all_of(v.begin(), v.end(), [](const ojson& e) { return e.is_number(); });
  if (numeric && v.size() > size_t(max_items)) {
    double lo = std::numeric_limits<double>::infinity(), hi = -lo, sum = 0;
    for (const auto& e : v) {
      const double x = e.get<double>();
      lo = std::min(lo, x);
      hi = std::max(hi, x);
      sum += x;
    }
    return std::to_string(v.size()) + " numbers: min " + number_text(lo) + ", mean " +
           number_text(sum / double(v.size())) + ", max " + number_text(hi);
  }
  std::string s = "[";
  size_t shown = 0;
  for (const auto& e : v) {
    if (shown == size_t(max_items)) {
      s += ", … (" + std::to_string(v.size()) + " items)";
      break;
    }
    if (shown++) s += ", ";
    s += leaf_text(e, max_items);
  }
  return s + "]";
}

void emit_json(Page& p, const ojson& obj, const std::string& title, int level);

void emit_matrix(Page& p, const ojson& v, const std::string& corner) {
  std::vector<std::string> columns;
  for (const auto& [row, inner] : v.items()) {
    for (const auto& [col, x] : inner.items()) {
      if (std::find(columns.begin(), columns.end(), col) == columns.end()) columns.push_back(col);
    }
  }
  std::vector<std::vector<std::string>> rows;
  rows.push_back({corner});
  rows[0].insert(rows[0].end(), columns.begin(), columns.end());
  for (const auto& [row, inner] : v.items()) {
    std::vector<std::string> r{row};
    for (const auto& c : columns)
      r.push_back(inner.contains(c) ? leaf_text(inner[c], p.options->max_array_items) : "");
    rows.push_back(std::move(r));
  }
  p.table(rows, true);
}

void emit_records(Page& p, const ojson& v) {
  std::vector<std::string> columns;
  for (const auto& e : v) {
    for (const auto& [col, x] : e.items()) {
      if (std::find(columns.begin(), columns.end(), col) == columns.end()) columns.push_back(col);
    }
  }
  std::vector<std::vector<std::string>> rows{columns};
  const size_t limit = size_t(p.options->max_table_rows);
  for (size_t i = 0; i < v.size() && i < limit; ++i) {
    std::vector<std::string> r;
    for (const auto& c : columns)
      r.push_back(v[i].contains(c) ? leaf_text(v[i][c], p.options->max_array_items) : "");
    rows.push_back(std::move(r));
  }
  p.table(rows, true);
  if (v.size() > limit) {
    p.paragraph("Showing the first " + std::to_string(limit) + " of " + std::to_string(v.size()) +
                    " entries.",
                "note");
  }
}

// Scalars and short arrays first, as key/value rows; then each structured member as a
// sub-section (a table of its own where its shape allows one).
void emit_json(Page& p, const ojson& obj, const std::string& title, int level) {
  if (!title.empty()) p.heading(level, title);
  std::vector<std::vector<std::string>> rows;
  std::vector<std::string> nested;
  for (const auto& [k, v] : obj.items()) {
    if (is_leaf(v)) {
      rows.push_back({k, leaf_text(v, p.options->max_array_items)});
    } else {
      nested.push_back(k);
    }
  }
  if (!rows.empty()) p.table(rows, false);
  for (const auto& k : nested) {
    const ojson& v = obj[k];
    if (is_matrix(v)) {
      p.heading(level + 1, k);
      emit_matrix(p, v, "");
    } else if (is_record_array(v)) {
      p.heading(level + 1, k);
      emit_records(p, v);
    } else if (v.is_object()) {
      emit_json(p, v, k, level + 1);
    } else {
      // An array of objects of other shapes or of arrays: one sub-section per element.
      const size_t limit = size_t(p.options->max_table_rows);
      for (size_t i = 0; i < v.size() && i < limit; ++i) {
        const std::string name = k + "[" + std::to_string(i) + "]";
        if (v[i].is_object()) {
          emit_json(p, v[i], name, level + 1);
        } else {
          p.heading(level + 1, name);
          std::string text = v[i].dump();
          if (text.size() > 400) text = text.substr(0, 400) + " …";
          p.paragraph(text, "note");
        }
      }
      if (v.size() > limit)
        p.paragraph(k + ": " + std::to_string(v.size() - limit) + " more entries not shown.",
                    "note");
    }
  }
}

ojson read_json_file(const fs::path& path) {
  const std::string text = read_text_file(path);
  try {
    return ojson::parse(text);
  } catch (const nlohmann::json::parse_error& e) {
    throw IOError(path.string(), std::string("not valid JSON: ") + e.what());
  }
}

// ---------------------------------------------------------------------------------------------
// Evaluation folders.

using Rows = std::vector<std::vector<std::string>>;

// CSV tables longer than this start folded.
constexpr size_t kFoldRows = 20;

Rows read_csv(const fs::path& path) {
  const std::string text = read_text_file(path);
  struct State {
    Rows rows;
    std::vector<std::string> row;
  } st;
  csv_parser parser;
  if (csv_init(&parser, CSV_STRICT | CSV_STRICT_FINI) != 0) throw Error("libcsv: csv_init failed");
  auto on_field = [](void* s, size_t len, void* data) {
    static_cast<State*>(data)->row.emplace_back(static_cast<const char*>(s), len);
  };
  auto on_row = [](int, void* data) {
    auto* d = static_cast<State*>(data);
    d->rows.push_back(std::move(d->row));
    d->row.clear();
  };
  const size_t parsed = csv_parse(&parser, text.data(), text.size(), on_field, on_row, &st);
  const bool ok = parsed == text.size() && csv_fini(&parser, on_field, on_row, &st) == 0;
  const int err = csv_error(&parser);
  csv_free(&parser);
  if (!ok) {
    throw IOError(path.string(), long(st.rows.size() + 1),
                  std::string("malformed CSV: ") + csv_strerror(err));
  }
  return st.rows;
}

void emit_csv(Page& p, const fs::path& file, const std::string& name) {
  const Rows rows = read_csv(file);
  p.heading(3, name);
  if (rows.empty()) {
    p.paragraph("(empty file)", "note");
    return;
  }
  const size_t data_rows = rows.size() - 1;
  const size_t limit = size_t(p.options->max_table_rows);
  // Long tables (curves' sample points, per-vertex values) start folded: the page opens on the
  // plots and the summary tables, and a click shows the rows (<details>, no script).
  const bool fold = data_rows > kFoldRows;
  if (fold) {
    p.body += "<details><summary>" + escape(name) + ": " + std::to_string(data_rows) + " rows × " +
              std::to_string(rows[0].size()) + " columns (click to show)</summary>\n";
  }
  if (data_rows <= limit) {
    p.table(rows, true);
  } else {
    p.table(Rows(rows.begin(), rows.begin() + std::ptrdiff_t(limit + 1)), true);
    p.paragraph("Showing the first " + std::to_string(limit) + " of " + std::to_string(data_rows) +
                    " rows; the whole table is in " + name + ".",
                "note");
  }
  if (fold) p.body += "</details>\n";
}

std::string svg_uri(const fs::path& file) {
  const std::string text = read_text_file(file);
  if (text.find("<svg") == std::string::npos)
    throw IOError(file.string(), "not an SVG image (no <svg> element)");
  return data_uri("image/svg+xml", text);
}

std::string png_uri(const fs::path& file) {
  const std::string bytes = read_text_file(file);
  int w = 0, h = 0, comp = 0;
  const bool png = bytes.size() > 8 && bytes.compare(1, 3, "PNG") == 0 &&
                   stbi_info_from_memory(reinterpret_cast<const stbi_uc*>(bytes.data()),
                                         int(bytes.size()), &w, &h, &comp) != 0;
  if (!png) throw IOError(file.string(), "not a PNG image");
  return data_uri("image/png", bytes);
}

std::string lower_ext(const fs::path& p) {
  std::string e = p.extension().string();
  std::transform(e.begin(), e.end(), e.begin(),
                 [](unsigned char c) { return char(std::tolower(c)); });
  return e;
}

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

// ---------------------------------------------------------------------------------------------
// Fit folders.

// A tick step of 1, 2 or 5 × 10^k giving about `n` intervals over [0, hi].
double nice_step(double hi, int n) {
  const double raw = hi / n;
  const double p = std::pow(10.0, std::floor(std::log10(raw)));
  for (const double m : {1.0, 2.0, 5.0})
    if (m * p >= raw) return m * p;
  return 10 * p;
}

struct Series {
  std::string name, color;
  std::vector<std::pair<double, double>> points;  // (x, y)
};

// A small line chart as SVG (axes with ticks and labels, a legend, a title): the fit page's
// distance per frame. The y axis starts at 0.
std::string line_chart_svg(const std::string& title, const std::string& xlabel,
                           const std::string& ylabel, const std::vector<Series>& series) {
  const double W = 640, H = 360, L = 64, R = 16, T = 36, B = 48;
  double xmin = std::numeric_limits<double>::infinity(), xmax = -xmin, ymax = 0;
  for (const auto& s : series)
    for (const auto& [x, y] : s.points) {
      xmin = std::min(xmin, x);
      xmax = std::max(xmax, x);
      ymax = std::max(ymax, y);
    }
  if (!(xmax > xmin)) {
    xmin -= 0.5;
    xmax += 0.5;
  }
  if (!(ymax > 0)) ymax = 1;
  const double ystep = nice_step(ymax, 5);
  const double ytop = std::ceil(ymax / ystep) * ystep;
  auto px = [&](double x) { return L + (x - xmin) / (xmax - xmin) * (W - L - R); };
  auto py = [&](double y) { return H - B - y / ytop * (H - T - B); };
  std::ostringstream o;
  o << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << W << "\" height=\"" << H
    << "\" viewBox=\"0 0 " << W << " " << H << "\" font-family=\"sans-serif\" font-size=\"12\">\n"
    << "<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n"
    << "<text x=\"" << W / 2 << "\" y=\"22\" text-anchor=\"middle\" font-size=\"15\">"
    << escape(title) << "</text>\n";
  for (int i = 0; i * ystep <= ytop * (1 + 1e-9); ++i) {
    const double y = i * ystep;
    o << "<line x1=\"" << L << "\" x2=\"" << W - R << "\" y1=\"" << py(y) << "\" y2=\"" << py(y)
      << "\" stroke=\"#ddd\"/><text x=\"" << L - 6 << "\" y=\"" << py(y) + 4
      << "\" text-anchor=\"end\">" << number_text(y) << "</text>\n";
  }
  const double xstep = std::max(1.0, nice_step(xmax - xmin, 8));
  for (double x = std::ceil(xmin / xstep) * xstep; x <= xmax + 1e-9; x += xstep) {
    o << "<line x1=\"" << px(x) << "\" x2=\"" << px(x) << "\" y1=\"" << H - B << "\" y2=\""
      << H - B + 5 << "\" stroke=\"black\"/><text x=\"" << px(x) << "\" y=\"" << H - B + 18
      << "\" text-anchor=\"middle\">" << number_text(x) << "</text>\n";
  }
  o << "<polyline points=\"" << L << "," << T << " " << L << "," << H - B << " " << W - R << ","
    << H - B << "\" fill=\"none\" stroke=\"black\"/>\n"
    << "<text x=\"" << (L + W - R) / 2 << "\" y=\"" << H - 10 << "\" text-anchor=\"middle\">"
    << escape(xlabel) << "</text>\n"
    << "<text transform=\"translate(16," << (T + H - B) / 2
    << ") rotate(-90)\" text-anchor=\"middle\">" << escape(ylabel) << "</text>\n";
  for (size_t k = 0; k < series.size(); ++k) {
    const Series& s = series[k];
    o << "<polyline fill=\"none\" stroke-width=\"2\" stroke=\"" << s.color << "\" points=\"";
    for (const auto& [x, y] : s.points) o << px(x) << "," << py(y) << " ";
    o << "\"/>\n";
    for (const auto& [x, y] : s.points)
      o << "<circle r=\"3\" fill=\"" << s.color << "\" cx=\"" << px(x) << "\" cy=\"" << py(y)
        << "\"/>\n";
    const double ly = T + 8 + 18 * double(k);
    o << "<line x1=\"" << L + 12 << "\" x2=\"" << L + 36 << "\" y1=\"" << ly << "\" y2=\"" << ly
      << "\" stroke-width=\"2\" stroke=\"" << s.color << "\"/><text x=\"" << L + 42 << "\" y=\""
      << ly + 4 << "\">" << escape(s.name) << "</text>\n";
  }
  o << "</svg>\n";
  return o.str();
}

std::string png_bytes(const Image& img) {
  std::string out;
  auto sink = [](void* ctx, void* data, int size) {
    static_cast<std::string*>(ctx)->append(static_cast<const char*>(data), size_t(size));
  };
  if (!stbi_write_png_to_func(sink, &out, img.width, img.height, 3, img.rgb.data(), img.width * 3))
    throw Error("report: PNG encoding of a render failed");
  return out;
}

// A scan path of result.json is as given to `bodyshape fit` (relative to its working folder);
// try it as it is, then relative to the fit folder.
std::optional<fs::path> find_scan(const std::string& scan, const fs::path& dir) {
  const fs::path p(scan);
  std::error_code ec;
  if (fs::is_regular_file(p, ec)) return p;
  if (p.is_relative() && fs::is_regular_file(dir / p, ec)) return dir / p;
  return std::nullopt;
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

double num(const ojson& j, const char* key, double fallback = 0) {
  return j.contains(key) && j[key].is_number() ? j[key].get<double>() : fallback;
}
std::string str(const ojson& j, const char* key, const std::string& fallback = {}) {
  return j.contains(key) && j[key].is_string() ? j[key].get<std::string>() : fallback;
}
std::string mm(double metres) {
  return fixed(metres * 1000, 1);
}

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
    const fs::path body = o.dir / str(res, "body_standard", "body_standard.ply");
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
    const fs::path mesh = o.dir / str(f, "mesh", "frames/missing.ply");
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
    if (const auto found = find_scan(scan, o.dir)) {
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
    } else {
      frame_warnings.push_back("Frame " + std::to_string(index) + ": the scan \"" + scan +
                               "\" was not found (tried it as given and relative to " +
                               o.dir.string() + "); the body is drawn alone.");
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
    if (n_ok >= 2) {
      // Distance per frame: how the fit holds over the sequence (drift shows as a trend).
      Series mean{"mean", "#1f77b4", {}}, p95{"95th percentile", "#d62728", {}};
      for (const auto& f : frames) {
        if (str(f, "status") != "ok") continue;
        const double x = f["index"].get<double>();
        mean.points.push_back({x, num(f, "mean_distance") * 1000});
        p95.points.push_back({x, num(f, "p95_distance") * 1000});
      }
      const std::string svg = line_chart_svg("Distance of the estimated body to the scan", "frame",
                                             "distance (mm)", {mean, p95});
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
      s.push_back({std::to_string(f["index"].get<int>()), str(f, "posture_fit"),
                   str(f, "shape_fit"), str(f, "restriction")});
    p.table(s, true);
  }

  if (res.contains("shape") && res["shape"].is_object()) {
    p.heading(2, "Shape estimate");
    emit_json(p, res["shape"], "", 2);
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
