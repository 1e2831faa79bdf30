// `bodyshape batch MANIFEST --out DIR`: many fits, one after another, each into DIR/ID exactly as
// `bodyshape fit --out DIR/ID` writes it (the same run_fit, fit_command.h). A finished fit
// (DIR/ID/result.json) is skipped and an interrupted one resumed, so a re-run continues where a
// killed batch stopped; a bad entry or a failed fit is recorded and the batch goes on. Ends with
// DIR/summary.csv and DIR/summary.json (docs/BATCH.md).
#include <chrono>
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <sstream>

#include "batch_manifest.h"
#include "bodyshape/core/error.h"
#include "bodyshape/io/atomic_file.h"
#include "commands.h"
#include "fit_command.h"

namespace bodyshape::cli {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using nlohmann::ordered_json;

const char* const kMeasurements[] = {"height", "chest", "waist", "hip"};

// One line of the summary.
struct SummaryRow {
  std::string id;
  long line = 0;
  std::string status;  // done | skipped-finished | failed
  std::string error;
  json measurements = nullptr;  // {"height": ..., ...} from result.json
  json flags = nullptr;         // the names of the raised quality flags; null: no quality section
  double seconds = 0;
};

// o[key] if o is an object that has it, else null.
json member(const json& o, const char* key) {
  return o.is_object() && o.contains(key) ? o.at(key) : json();
}

// What the summary takes from a finished fit's result.json.
void read_result(const fs::path& file, SummaryRow& row) {
  json r;
  try {
    r = json::parse(read_text_file(file));
  } catch (const json::exception& e) {
    throw IOError(file.string(), std::string("not valid JSON (") + e.what() + ")");
  }
  if (!r.is_object()) throw IOError(file.string(), "not a result.json of `bodyshape fit`");
  row.measurements = json::object();
  const json m = member(r, "measurements");
  for (const char* k : kMeasurements) row.measurements[k] = member(m, k);
  const json flags = member(member(r, "quality"), "flags");
  row.flags = nullptr;
  if (flags.is_object()) {
    row.flags = json::array();
    for (const auto& [name, raised] : flags.items())
      if (raised.is_boolean() && raised.get<bool>()) row.flags.push_back(json(name));
  }
}

// A CSV cell, quoted when it holds a separator, a quote, a line break or outer spaces.
std::string csv_cell(const std::string& s) {
  const bool quote = s.find_first_of(",\"\r\n") != std::string::npos ||
                     (!s.empty() && (s.front() == ' ' || s.back() == ' '));
  if (!quote) return s;
  std::string out = "\"";
  for (char c : s) out += c == '"' ? std::string("\"\"") : std::string(1, c);
  return out + "\"";
}

// A number as JSON writes it (the shortest text that reads back to the same double); empty for
// null.
std::string csv_number(const json& v) {
  return v.is_number() ? v.dump() : std::string();
}

void write_summaries(const fs::path& dir, const fs::path& manifest,
                     const std::vector<SummaryRow>& rows) {
  std::ostringstream csv;
  csv << "id,line,status,error,height,chest,waist,hip,quality_flags,seconds\n";
  // Ordered: the fields in the order of docs/BATCH.md's table, as in summary.csv.
  ordered_json fits = ordered_json::array();
  ordered_json counts = {{"done", 0}, {"skipped-finished", 0}, {"failed", 0}};
  for (const SummaryRow& r : rows) {
    std::string flags;
    if (r.flags.is_array())
      for (const json& f : r.flags) flags += (flags.empty() ? "" : ";") + f.get<std::string>();
    csv << csv_cell(r.id) << "," << r.line << "," << r.status << "," << csv_cell(r.error);
    for (const char* k : kMeasurements) csv << "," << csv_number(member(r.measurements, k));
    csv << "," << csv_cell(flags) << "," << csv_number(json(r.seconds)) << "\n";
    ordered_json f = {{"id", r.id},
                      {"line", r.line},
                      {"status", r.status},
                      {"error", r.error.empty() ? ordered_json(nullptr) : ordered_json(r.error)}};
    for (const char* k : kMeasurements) f[k] = ordered_json(member(r.measurements, k));
    f["quality_flags"] = ordered_json(r.flags);
    f["seconds"] = r.seconds;
    fits.push_back(std::move(f));
    counts[r.status] = counts[r.status].get<int>() + 1;
  }
  const ordered_json summary = {
      {"format", "bodyshape-batch-summary"}, {"version", 1},     {"units", "m"},
      {"manifest", manifest.string()},       {"counts", counts}, {"fits", fits}};
  write_text_atomic(dir / "summary.csv", csv.str());
  write_text_atomic(dir / "summary.json", summary.dump(2) + "\n");
}

std::string seconds_text(double s) {
  std::ostringstream o;
  o << std::fixed << std::setprecision(1) << s;
  return o.str();
}

// The frames an interrupted fit saved (DIR/ID/state/NNN.json).
int saved_frames(const fs::path& folder) {
  std::error_code ec;
  int n = 0;
  for (const fs::directory_entry& e : fs::directory_iterator(folder / "state", ec))
    if (e.path().extension() == ".json") ++n;
  return n;
}

const CommandRegistrar kBatch(305, [](CLI::App& app) {
  struct Args {
    std::string manifest, out;
  };
  auto a = std::make_shared<Args>();
  auto* cmd = app.add_subcommand(
      "batch",
      "Run many fits one after another from a manifest (CSV or JSON, one fit per line or "
      "element), each into OUT/ID as `bodyshape fit --out OUT/ID`; finished fits are skipped, "
      "interrupted ones resumed (docs/BATCH.md)");
  cmd->add_option("manifest", a->manifest,
                  "Manifest: .csv with a header line, or .json with an array of objects. Fields: "
                  "id, mode (sequence|postures), scans (files separated by ';' in CSV, a list in "
                  "JSON, or glob patterns such as scans/*.ply), landmarks, model; optional: "
                  "method (ours|sscape), preset, clothing, weights, scan_smoothing, "
                  "max_landmark_distance, no_shape, as the `fit` options of the same names. "
                  "Paths are relative to the manifest's folder")
      ->required()
      ->check(CLI::ExistingFile);
  cmd->add_option("--out,-o", a->out,
                  "Output folder: OUT/ID/ per fit, and OUT/summary.csv, OUT/summary.json (per "
                  "fit: status done|skipped-finished|failed, error, height, chest, waist, hip, "
                  "raised quality flags, seconds)")
      ->required();
  cmd->footer(
      "Exit status: 0 if every fit is done or was finished before, 1 if any entry is bad or any "
      "fit failed (the others still run), or if the manifest cannot be read at all.");
  cmd->callback([a] {
    const bool quiet = global_flags().quiet;
    const fs::path out = a->out;
    const std::vector<BatchEntry> entries = read_batch_manifest(a->manifest);
    std::error_code ec;
    if (fs::exists(out, ec) && !fs::is_directory(out, ec))
      throw IOError(out.string(), "exists and is not a folder; choose another --out");
    fs::create_directories(out, ec);
    if (ec) throw IOError(out.string(), "cannot create the output folder (" + ec.message() + ")");

    // The closing line of each fit goes with the progress, to stderr; stdout gets the summary.
    std::ostream fit_report(quiet ? nullptr : std::cerr.rdbuf());
    std::vector<SummaryRow> rows;
    const size_t n = entries.size();
    int failed = 0, done = 0, skipped = 0;
    for (size_t k = 0; k < n; ++k) {
      const BatchEntry& e = entries[k];
      const std::string tag = "batch: [" + std::to_string(k + 1) + "/" + std::to_string(n) + "] " +
                              (e.id.empty() ? e.where : e.id) + ": ";
      SummaryRow row;
      row.id = e.id;
      row.line = e.line;
      const auto start = std::chrono::steady_clock::now();
      try {
        if (!e.error.empty()) throw InvalidInput(e.where + ": " + e.error);
        const fs::path folder = out / e.id;
        if (fs::exists(folder / "result.json")) {
          read_result(folder / "result.json", row);
          row.status = "skipped-finished";
          if (!quiet) std::cerr << tag << "finished before, skipped\n";
        } else {
          FitRequest r = e.request;
          r.out = folder.string();
          // The main method resumes from the saved frames (none in a new folder); S-SCAPE fits
          // all frames jointly and keeps no state, so its unfinished folder is cleared.
          if (r.method == "sscape")
            r.force = true;
          else
            r.resume = true;
          const int saved = r.resume ? saved_frames(folder) : 0;
          if (!quiet)
            std::cerr << tag
                      << (saved > 0 ? "resuming, " + std::to_string(saved) + " of "
                                    : std::string("fitting "))
                      << r.frames.size() << (r.frames.size() == 1 ? " scan (" : " scans (")
                      << r.mode << ", method " << r.method << ")\n";
          run_fit(r, fit_report);
          read_result(folder / "result.json", row);
          row.status = "done";
        }
      } catch (const std::exception& err) {
        const bool ours = dynamic_cast<const Error*>(&err) != nullptr;
        row.status = "failed";
        row.error = (ours ? "" : "internal error: ") + std::string(err.what());
        row.measurements = row.flags = nullptr;
      }
      row.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      if (row.status == "failed") {
        ++failed;
        std::cerr << tag << "FAILED: " << row.error << "\n";  // errors show even with --quiet
      } else if (row.status == "done") {
        ++done;
        if (!quiet) std::cerr << tag << "done in " << seconds_text(row.seconds) << " s\n";
      } else {
        ++skipped;
      }
      rows.push_back(std::move(row));
    }
    write_summaries(out, fs::absolute(a->manifest).lexically_normal(), rows);
    std::cout << "batch: " << n << " fits: " << done << " done, " << skipped
              << " finished before (skipped), " << failed << " failed\nsummary in "
              << (out / "summary.csv").string() << "\n";
    if (failed > 0)
      throw Error("batch: " + std::to_string(failed) + " of " + std::to_string(n) +
                  " fits failed (see " + (out / "summary.csv").string() + ")");
  });
});

}  // namespace
}  // namespace bodyshape::cli
