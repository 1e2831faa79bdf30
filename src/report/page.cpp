#include "page.h"

#include <openssl/evp.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <limits>
#include <system_error>

#include "bodyshape/core/error.h"
#include "bodyshape/io/atomic_file.h"

// CSV (RFC 4180: quoted fields, doubled quotes, line breaks inside quotes) is parsed by
// Debian's libcsv; PNG headers are checked with stb_image (Debian's libstb, as in render.cpp).
#include <csv.h>
#include <stb/stb_image.h>

namespace bodyshape::report_detail {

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

static std::string base64(std::string_view bytes) {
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

constexpr const char* kStyle = R"(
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

static bool is_primitive(const ojson& v) {
  return v.is_primitive();
}

// A value shown in one cell: a primitive or an array of primitives.
static bool is_leaf(const ojson& v) {
  if (is_primitive(v)) return true;
  if (!v.is_array()) return false;
  return std::all_of(v.begin(), v.end(), [](const ojson& e) { return is_primitive(e); });
}

static bool is_flat_object(const ojson& v) {
  if (!v.is_object() || v.empty()) return false;
  return std::all_of(v.begin(), v.end(), [](const ojson& e) { return is_leaf(e); });
}

// {"ours": {"mean": 1, "std": 2}, "sscape": {...}}: a row per key, a column per inner key.
static bool is_matrix(const ojson& v) {
  if (!v.is_object() || v.empty()) return false;
  return std::all_of(v.begin(), v.end(), [](const ojson& e) { return is_flat_object(e); });
}

// [{"frame": 0, "mean": ...}, ...]: a row per element.
static bool is_record_array(const ojson& v) {
  if (!v.is_array() || v.empty()) return false;
  return std::all_of(v.begin(), v.end(), [](const ojson& e) { return is_flat_object(e); });
}

static std::string leaf_text(const ojson& v, int max_items) {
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

static void emit_matrix(Page& p, const ojson& v, const std::string& corner) {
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

static void emit_records(Page& p, const ojson& v) {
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

// CSV tables longer than this start folded.
constexpr size_t kFoldRows = 20;

static Rows read_csv(const fs::path& path) {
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

}  // namespace bodyshape::report_detail
