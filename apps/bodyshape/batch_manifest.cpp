// Reading the manifest of `bodyshape batch` (batch_manifest.h, docs/BATCH.md). Both formats are
// turned into one JSON object per entry (a CSV line's non-empty cells as strings), which one
// function checks field by field, so both accept the same fields with the same checks.
#include "batch_manifest.h"

#include <fnmatch.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <set>

#include "bodyshape/core/error.h"
#include "bodyshape/io/atomic_file.h"
#include "text_util.h"

namespace bodyshape::cli {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

const std::vector<std::string> kRequired = {"id", "mode", "scans", "landmarks", "model"};
// The options of `bodyshape fit` that an entry may set (docs/BATCH.md).
const std::vector<std::string> kOptional = {"method",  "preset",         "clothing",
                                            "weights", "scan_smoothing", "max_landmark_distance",
                                            "no_shape"};

std::string join(const std::vector<std::string>& items) {
  std::string out;
  for (const std::string& s : items) out += (out.empty() ? "" : ", ") + s;
  return out;
}

// One record of a CSV file: the line it starts on and its fields (unquoted ones trimmed).
struct CsvRecord {
  long line = 0;
  std::vector<std::string> fields;
  bool blank = false;  // no cell holds anything
};

// RFC 4180: fields separated by commas, a field in double quotes may hold commas, line breaks
// and doubled quotes. A quote that is not closed, or one in the middle of an unquoted field,
// makes the rest of the file ambiguous, so it refuses the whole file.
std::vector<CsvRecord> parse_csv(const std::string& text, const std::string& name) {
  std::vector<CsvRecord> records;
  size_t i = text.starts_with("\xEF\xBB\xBF") ? 3 : 0;  // a byte order mark, as some editors write
  long line = 1;
  while (i < text.size()) {
    CsvRecord rec;
    rec.line = line;
    std::string field;
    bool in_quotes = false, quoted = false, any_quoted = false;
    const auto end_field = [&] {
      rec.fields.push_back(quoted ? field : trim(field));
      field.clear();
      quoted = false;
    };
    for (;;) {
      if (i == text.size()) {
        if (in_quotes) throw IOError(name, rec.line, "a quoted field is not closed");
        end_field();
        break;
      }
      const char c = text[i++];
      if (in_quotes) {
        if (c == '"' && i < text.size() && text[i] == '"') {
          field += '"';
          ++i;
        } else if (c == '"') {
          in_quotes = false;
        } else {
          if (c == '\n') ++line;
          field += c;
        }
      } else if (c == ',') {
        end_field();
      } else if (c == '\n') {
        ++line;
        end_field();
        break;
      } else if (c == '\r' && i < text.size() && text[i] == '\n') {
        continue;
      } else if (quoted) {
        if (c != ' ' && c != '\t')
          throw IOError(name, line, "text after the closing quote of a field");
      } else if (c == '"') {
        if (!trim(field).empty())
          throw IOError(name, line,
                        "a quote inside an unquoted field (quote the whole field and double "
                        "the quotes in it)");
        field.clear();
        in_quotes = quoted = any_quoted = true;
      } else {
        field += c;
      }
    }
    // An empty line, or one of empty cells only (as spreadsheets write below a table).
    rec.blank = !any_quoted && std::all_of(rec.fields.begin(), rec.fields.end(),
                                           [](const std::string& f) { return f.empty(); });
    records.push_back(std::move(rec));
  }
  return records;
}

bool has_glob_chars(const std::string& s) {
  return s.find_first_of("*?[") != std::string::npos;
}

fs::path resolve(const fs::path& base, const std::string& item) {
  const fs::path p(item);
  return (p.is_absolute() ? p : base / p).lexically_normal();
}

const json* field(const json& entry, const std::string& key) {
  const auto it = entry.find(key);
  return it == entry.end() || it->is_null() ? nullptr : &*it;
}

// Whether the entry sets `key`: present, not null and not an empty string.
bool given(const json& entry, const std::string& key) {
  const json* v = field(entry, key);
  return v != nullptr && !(v->is_string() && trim(v->get<std::string>()).empty());
}

std::string string_field(const json& entry, const std::string& key) {
  const json* v = field(entry, key);
  if (v == nullptr) return {};
  if (!v->is_string()) throw InvalidInput(key + ": must be a string, not " + v->dump());
  return trim(v->get<std::string>());
}

std::string required_string(const json& entry, const std::string& key) {
  const std::string s = string_field(entry, key);
  if (s.empty()) throw InvalidInput(key + ": missing (required: " + join(kRequired) + ")");
  return s;
}

std::string choice(const json& entry, const std::string& key, const std::string& fallback,
                   const std::set<std::string>& allowed) {
  std::string s = string_field(entry, key);
  if (s.empty()) return fallback;
  if (!allowed.contains(s)) {
    std::vector<std::string> names(allowed.begin(), allowed.end());
    throw InvalidInput(key + ": '" + s + "' is not one of " + join(names));
  }
  return s;
}

// A file named by the entry: it must exist and be a file.
std::string existing_file(const fs::path& base, const std::string& key, const std::string& item) {
  const fs::path p = resolve(base, item);
  std::error_code ec;
  if (!fs::exists(p, ec)) throw InvalidInput(key + ": " + p.string() + ": no such file");
  if (!fs::is_regular_file(p, ec)) throw InvalidInput(key + ": " + p.string() + ": not a file");
  return p.string();
}

std::vector<std::string> scan_files(const json& entry, bool csv, const fs::path& base) {
  const json* v = field(entry, "scans");
  std::vector<std::string> items;
  if (v != nullptr && v->is_string() && csv) {
    const std::string text = v->get<std::string>();
    size_t start = 0;
    for (size_t end; (end = text.find(';', start)) != std::string::npos; start = end + 1)
      items.push_back(trim(text.substr(start, end - start)));
    items.push_back(trim(text.substr(start)));
  } else if (v != nullptr && v->is_string()) {
    items.push_back(trim(v->get<std::string>()));
  } else if (v != nullptr && v->is_array()) {
    for (const json& item : *v) {
      if (!item.is_string())
        throw InvalidInput("scans: every element must be a string, not " + item.dump());
      items.push_back(trim(item.get<std::string>()));
    }
  } else if (v != nullptr) {
    throw InvalidInput("scans: must be a list of files or a glob pattern, not " + v->dump());
  }
  items.erase(std::remove(items.begin(), items.end(), std::string()), items.end());
  if (items.empty()) throw InvalidInput("scans: missing (required: " + join(kRequired) + ")");
  std::vector<std::string> files;
  for (const std::string& item : items) {
    if (!has_glob_chars(item)) {
      files.push_back(existing_file(base, "scans", item));
      continue;
    }
    std::vector<fs::path> matches = expand_glob(resolve(base, item));
    std::erase_if(matches, [](const fs::path& p) { return !fs::is_regular_file(p); });
    if (matches.empty())
      throw InvalidInput("scans: no file matches " + resolve(base, item).string());
    for (const fs::path& p : matches) files.push_back(p.string());
  }
  return files;
}

std::vector<double> weights_field(const json& entry, bool csv) {
  if (!given(entry, "weights")) return {};
  const json* v = field(entry, "weights");
  if (v->is_string()) {
    std::string text = trim(v->get<std::string>());
    if (csv) std::replace(text.begin(), text.end(), ';', ',');
    return parse_weights(text, "weights");
  }
  if (!v->is_array() || v->empty())
    throw InvalidInput("weights: must be a list of numbers, not " + v->dump());
  std::vector<double> w;
  for (const json& x : *v) {
    if (!x.is_number()) throw InvalidInput("weights: '" + x.dump() + "' is not a number");
    w.push_back(x.get<double>());
  }
  std::string text;
  for (const json& x : *v) text += (text.empty() ? "" : ",") + x.dump();
  return parse_weights(text, "weights");  // the same checks as `fit --weights`
}

std::optional<int> smoothing_field(const json& entry) {
  if (!given(entry, "scan_smoothing")) return std::nullopt;
  const json* v = field(entry, "scan_smoothing");
  long long n = -1;
  bool ok = false;
  if (v->is_number_integer()) {
    n = v->get<long long>();
    ok = true;
  } else if (v->is_string()) {
    const std::string s = trim(v->get<std::string>());
    size_t used = 0;
    try {
      n = std::stoll(s, &used);
      ok = used == s.size();
    } catch (const std::exception&) {
      ok = false;
    }
  }
  if (!ok || n < 0 || n > kMaxScanSmoothing)
    throw InvalidInput("scan_smoothing: " + v->dump() + " is not an integer in [0, " +
                       std::to_string(kMaxScanSmoothing) + "]");
  return static_cast<int>(n);
}

double distance_field(const json& entry) {
  if (!given(entry, "max_landmark_distance")) return default_max_landmark_distance();
  const json* v = field(entry, "max_landmark_distance");
  double d = NAN;
  if (v->is_number()) {
    d = v->get<double>();
  } else if (v->is_string()) {
    const std::string s = trim(v->get<std::string>());
    size_t used = 0;
    try {
      d = std::stod(s, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used != s.size()) d = NAN;
  }
  if (!std::isfinite(d) || d < kMinLandmarkDistance || d > kMaxLandmarkDistance)
    throw InvalidInput("max_landmark_distance: " + v->dump() + " is not a number of metres in [" +
                       json(kMinLandmarkDistance).dump() + ", " +
                       json(kMaxLandmarkDistance).dump() + "]");
  return d;
}

bool flag_field(const json& entry, const std::string& key) {
  if (!given(entry, key)) return false;
  const json* v = field(entry, key);
  if (v->is_boolean()) return v->get<bool>();
  if (v->is_string()) {
    std::string s = trim(v->get<std::string>());
    std::transform(s.begin(), s.end(), s.begin(),
                   [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
    if (s == "true" || s == "yes" || s == "1") return true;
    if (s == "false" || s == "no" || s == "0") return false;
  }
  throw InvalidInput(key + ": " + v->dump() + " is not true or false");
}

void check_id(const std::string& id) {
  const bool ok = !id.empty() && id.size() <= 200 &&
                  std::isalnum(static_cast<unsigned char>(id[0])) &&
                  std::all_of(id.begin(), id.end(), [](unsigned char c) {
                    return std::isalnum(c) || c == '.' || c == '_' || c == '-';
                  });
  if (!ok)
    throw InvalidInput("id: '" + id +
                       "' is not a folder name: letters, digits, '.', '_' and '-', starting "
                       "with a letter or digit");
  if (id == "summary.csv" || id == "summary.json")
    throw InvalidInput("id: '" + id + "' is the name of the batch's summary");
}

// The fit of one entry; InvalidInput naming the field otherwise.
FitRequest entry_request(const json& entry, bool csv, const fs::path& base) {
  const std::vector<std::string>& known = batch_manifest_fields();
  for (const auto& [key, value] : entry.items())
    if (std::find(known.begin(), known.end(), key) == known.end())
      throw InvalidInput((csv ? "unknown column '" : "unknown field '") + key +
                         "' (known: " + join(known) + ")");
  FitRequest r;
  r.mode = choice(entry, "mode", "", {"sequence", "postures"});
  if (r.mode.empty()) required_string(entry, "mode");
  r.method = choice(entry, "method", "ours", {"ours", "sscape"});
  r.frames = scan_files(entry, csv, base);
  r.landmarks = existing_file(base, "landmarks", required_string(entry, "landmarks"));
  r.model = existing_file(base, "model", required_string(entry, "model"));
  r.preset = choice(entry, "preset", "default", {"default", "paper"});
  r.clothing = choice(entry, "clothing", "dressed", {"dressed", "minimal"});
  r.clothing_given = given(entry, "clothing");
  r.weights = weights_field(entry, csv);
  if (!r.weights.empty() && r.weights.size() != r.frames.size())
    throw InvalidInput("weights: " + std::to_string(r.weights.size()) + " weights for " +
                       std::to_string(r.frames.size()) + " scans");
  r.scan_smoothing = smoothing_field(entry);
  r.max_landmark_distance = distance_field(entry);
  r.no_shape = flag_field(entry, "no_shape");
  if (r.method == "sscape") {
    for (const char* key : {"preset", "clothing", "weights", "no_shape"})
      if (given(entry, key))
        throw InvalidInput(std::string(key) + ": applies to method ours only, not sscape");
  }
  return r;
}

}  // namespace

const std::vector<std::string>& batch_manifest_fields() {
  static const std::vector<std::string> fields = [] {
    std::vector<std::string> f = kRequired;
    f.insert(f.end(), kOptional.begin(), kOptional.end());
    return f;
  }();
  return fields;
}

std::vector<fs::path> expand_glob(const fs::path& pattern) {
  if (!has_glob_chars(pattern.string())) return {pattern};
  std::vector<fs::path> current = {pattern.root_path()};
  for (const fs::path& part : pattern.relative_path()) {
    const std::string name = part.string();
    std::vector<fs::path> next;
    for (const fs::path& dir : current) {
      if (!has_glob_chars(name)) {
        next.push_back(dir / part);
        continue;
      }
      std::error_code ec;
      if (!fs::is_directory(dir, ec)) continue;
      for (const fs::directory_entry& e : fs::directory_iterator(dir, ec)) {
        const std::string leaf = e.path().filename().string();
        // FNM_PERIOD: like a shell, '*' does not match hidden files.
        if (fnmatch(name.c_str(), leaf.c_str(), FNM_PERIOD) == 0) next.push_back(e.path());
      }
    }
    current = std::move(next);
  }
  std::erase_if(current, [](const fs::path& p) { return !fs::exists(p); });
  std::sort(current.begin(), current.end());
  return current;
}

std::vector<BatchEntry> read_batch_manifest(const fs::path& file) {
  const std::string name = file.string();
  const std::string text = read_text_file(file);
  const fs::path base = fs::absolute(file).lexically_normal().parent_path();
  const size_t first = text.find_first_not_of(" \t\r\n");
  const bool is_json =
      file.extension() == ".json" || (file.extension() != ".csv" && first != std::string::npos &&
                                      (text[first] == '[' || text[first] == '{'));

  // Each entry as a JSON object, with where it came from.
  std::vector<BatchEntry> entries;
  std::vector<json> objects;
  std::vector<std::string> shape_errors;  // an entry that is not an object / has extra cells
  if (is_json) {
    json doc;
    try {
      doc = json::parse(text);
    } catch (const json::exception& e) {
      throw IOError(name, std::string("not valid JSON (") + e.what() + ")");
    }
    if (!doc.is_array())
      throw IOError(name, "must hold a JSON array of objects, one per fit (docs/BATCH.md)");
    for (size_t k = 0; k < doc.size(); ++k) {
      BatchEntry e;
      e.line = long(k);
      e.where = name + "[" + std::to_string(k) + "]";
      entries.push_back(std::move(e));
      const bool object = doc[k].is_object();
      objects.push_back(object ? doc[k] : json::object());
      shape_errors.push_back(object ? "" : "not a JSON object but " + doc[k].dump());
    }
  } else {
    std::vector<CsvRecord> records = parse_csv(text, name);
    std::erase_if(records, [](const CsvRecord& r) { return r.blank; });
    if (records.empty()) throw IOError(name, "is empty: it needs a header line and one per fit");
    const CsvRecord& header = records.front();
    std::set<std::string> seen;
    for (size_t c = 0; c < header.fields.size(); ++c) {
      const std::string& col = header.fields[c];
      if (col.empty())
        throw IOError(name, header.line, "column " + std::to_string(c + 1) + " has no name");
      if (!seen.insert(col).second)
        throw IOError(name, header.line, "column '" + col + "' appears twice");
    }
    for (const std::string& col : kRequired)
      if (!seen.contains(col))
        throw IOError(name, header.line,
                      "the header has no column '" + col + "' (required: " + join(kRequired) +
                          "; optional: " + join(kOptional) + ")");
    for (size_t k = 1; k < records.size(); ++k) {
      const CsvRecord& rec = records[k];
      BatchEntry e;
      e.line = rec.line;
      e.where = name + ":" + std::to_string(rec.line);
      entries.push_back(std::move(e));
      json object = json::object();
      for (size_t c = 0; c < rec.fields.size() && c < header.fields.size(); ++c)
        if (!rec.fields[c].empty()) object[header.fields[c]] = rec.fields[c];
      objects.push_back(std::move(object));
      // Fewer cells than columns: the missing ones are empty. More: the line is misaligned.
      shape_errors.push_back(rec.fields.size() > header.fields.size()
                                 ? std::to_string(rec.fields.size()) +
                                       " cells, but the header has " +
                                       std::to_string(header.fields.size()) + " columns"
                                 : "");
    }
  }

  std::map<std::string, std::string> first_use;  // id -> where it was first used
  for (size_t k = 0; k < entries.size(); ++k) {
    BatchEntry& e = entries[k];
    const json& object = objects[k];
    try {
      if (!shape_errors[k].empty()) throw InvalidInput(shape_errors[k]);
      e.id = required_string(object, "id");
      check_id(e.id);
    } catch (const Error& err) {
      e.error = err.what();
    }
    if (!e.id.empty() && e.error.empty()) {
      const auto [it, fresh] = first_use.emplace(e.id, e.where);
      if (!fresh) e.error = "id: '" + e.id + "' is already used at " + it->second;
    }
    if (!e.error.empty()) continue;
    try {
      e.request = entry_request(object, !is_json, base);
    } catch (const Error& err) {
      e.error = err.what();
    }
  }
  return entries;
}

}  // namespace bodyshape::cli
