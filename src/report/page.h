// The HTML pages of `bodyshape report` (report.h): building blocks shared by the evaluation page
// (report.cpp) and the fit page (fit_page.cpp). Internal to the report module.
#pragma once

#include <algorithm>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>
#include <vector>

#include "bodyshape/report/report.h"

namespace bodyshape::report_detail {

namespace fs = std::filesystem;
// ordered_json keeps the keys in the file's order (the writer's order is the reading order).
using ojson = nlohmann::ordered_json;
using Rows = std::vector<std::vector<std::string>>;

std::string escape(std::string_view s);
std::string data_uri(const char* mime, std::string_view bytes);
/// Six significant digits: enough for metres to the micrometre and for seconds; integers as such.
std::string number_text(double v);
std::string fixed(double v, int digits);
bool looks_numeric(const std::string& s);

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

/// The folder as an absolute path without a trailing separator ("." and "DIR/" name it too).
fs::path folder_path(const fs::path& dir);
/// The whole HTML document around `body`.
std::string page_html(const std::string& title, const std::string& body, const fs::path& source);
/// A JSON value as headings and tables (objects nest as sections, arrays of records as tables).
void emit_json(Page& p, const ojson& obj, const std::string& title, int level);
ojson read_json_file(const fs::path& path);
/// A CSV file as a table, folded when long.
void emit_csv(Page& p, const fs::path& file, const std::string& name);
std::string svg_uri(const fs::path& file);
std::string png_uri(const fs::path& file);
std::string lower_ext(const fs::path& p);

inline double num(const ojson& j, const char* key, double fallback = 0) {
  return j.contains(key) && j[key].is_number() ? j[key].get<double>() : fallback;
}
inline std::string str(const ojson& j, const char* key, const std::string& fallback = {}) {
  return j.contains(key) && j[key].is_string() ? j[key].get<std::string>() : fallback;
}

/// The fit folder's page (fit_page.cpp).
std::string fit_page(const ReportOptions& o, const ojson& res, ReportResult& r);

}  // namespace bodyshape::report_detail
