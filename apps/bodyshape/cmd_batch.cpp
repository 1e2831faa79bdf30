// `bodyshape batch MANIFEST --out DIR`: many fits, one after another, each into DIR/ID exactly as
// `bodyshape fit --out DIR/ID` writes it (the same run_fit, fit_command.h). A finished fit
// (DIR/ID/result.json) is skipped and an interrupted one resumed, so a re-run continues where a
// killed batch stopped; a bad entry or a failed fit is recorded and the batch goes on. Ends with
// DIR/summary.csv and DIR/summary.json (docs/BATCH.md). With --slurm it runs no fit but writes
// (and with --submit, submits) a Slurm job array of them and a summary job (batch_slurm.h); the
// array's tasks run --only-index K, the summary job --summary-only.
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>

#include "batch_manifest.h"
#include "batch_slurm.h"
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

// A failed entry's row: our errors as they are, anything else as an internal error.
void mark_failed(SummaryRow& row, const std::exception& err) {
  const bool ours = dynamic_cast<const Error*>(&err) != nullptr;
  row.status = "failed";
  row.error = (ours ? "" : "internal error: ") + std::string(err.what());
  row.measurements = row.flags = nullptr;
}

// Runs one entry as the batch does: a finished fit is skipped, an interrupted one resumed, a bad
// entry or a failed fit recorded in the row. `tag` starts the progress lines.
SummaryRow run_entry(const BatchEntry& e, const fs::path& out, const std::string& tag, bool quiet,
                     std::ostream& fit_report) {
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
                  << r.frames.size() << (r.frames.size() == 1 ? " scan (" : " scans (") << r.mode
                  << ", method " << r.method << ")\n";
      run_fit(r, fit_report);
      read_result(folder / "result.json", row);
      row.status = "done";
    }
  } catch (const std::exception& err) {
    mark_failed(row, err);
  }
  row.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  if (row.status == "failed")
    std::cerr << tag << "FAILED: " << row.error << "\n";  // errors show even with --quiet
  else if (row.status == "done" && !quiet)
    std::cerr << tag << "done in " << seconds_text(row.seconds) << " s\n";
  return row;
}

std::string entry_tag(const std::vector<BatchEntry>& entries, size_t k) {
  const BatchEntry& e = entries[k];
  return "batch: [" + std::to_string(k + 1) + "/" + std::to_string(entries.size()) + "] " +
         (e.id.empty() ? e.where : e.id) + ": ";
}

// The summary's row of an entry from what the Slurm array left: the fit folder's result.json and
// the task's record (batch_slurm.h). No fit is run.
SummaryRow row_from_folder(const BatchEntry& e, const fs::path& out) {
  SummaryRow row;
  row.id = e.id;
  row.line = e.line;
  try {
    if (!e.error.empty()) throw InvalidInput(e.where + ": " + e.error);
    const std::optional<TaskRecord> record = read_task_record(out, e.id);
    if (record) row.seconds = record->seconds;
    const fs::path result = out / e.id / "result.json";
    if (fs::exists(result)) {
      read_result(result, row);
      // Without a record of this array's task (or with an odd one), the fit was there before.
      const bool task_fitted =
          record && (record->status == "done" || record->status == "skipped-finished");
      row.status = task_fitted ? record->status : "skipped-finished";
    } else if (record && record->status == "failed") {
      throw Error(record->error);
    } else {
      throw Error("not fitted: " + result.string() +
                  " is missing and no task recorded a failure (a Slurm task that did not run to "
                  "the end, e.g. cancelled or out of time; see " +
                  slurm_files(out).logs.string() + "/)");
    }
  } catch (const std::exception& err) {
    mark_failed(row, err);
  }
  return row;
}

// Writes both summaries and prints the counts; Error if any entry failed.
void finish_batch(const fs::path& out, const std::string& manifest,
                  const std::vector<SummaryRow>& rows) {
  int failed = 0, done = 0, skipped = 0;
  for (const SummaryRow& r : rows)
    ++(r.status == "failed" ? failed : r.status == "done" ? done : skipped);
  write_summaries(out, fs::absolute(manifest).lexically_normal(), rows);
  const size_t n = rows.size();
  std::cout << "batch: " << n << " fits: " << done << " done, " << skipped
            << " finished before (skipped), " << failed << " failed\nsummary in "
            << (out / "summary.csv").string() << "\n";
  if (failed > 0)
    throw Error("batch: " + std::to_string(failed) + " of " + std::to_string(n) +
                " fits failed (see " + (out / "summary.csv").string() + ")");
}

struct Args {
  std::string manifest, out;
  bool slurm = false, submit = false, summary_only = false;
  int concurrency = 0, cpus = 1;
  std::vector<std::string> sbatch_options;
  long only_index = -1;  // -1: every entry
};

// --only-index K: the entry K alone, as the batch would run it, its outcome recorded for the
// summary job; no summary is written.
void run_one_entry(const Args& a, const std::vector<BatchEntry>& entries, const fs::path& out) {
  const size_t k = size_t(a.only_index);
  if (k >= entries.size())
    throw InvalidInput("--only-index " + std::to_string(k) + ": " + a.manifest + " has " +
                       std::to_string(entries.size()) + " entries (indices 0 to " +
                       std::to_string(long(entries.size()) - 1) + ")");
  const BatchEntry& e = entries[k];
  if (!e.error.empty())
    throw InvalidInput(e.where + ": " + e.error + " (entry " + std::to_string(k) + ", not run)");
  const bool quiet = global_flags().quiet;
  std::ostream fit_report(quiet ? nullptr : std::cerr.rdbuf());
  remove_task_record(out, e.id);  // a killed task must not leave an older outcome behind
  const SummaryRow row = run_entry(e, out, entry_tag(entries, k), quiet, fit_report);
  write_task_record(out, e.id, {row.status, row.error, row.seconds});
  if (row.status == "failed")
    throw Error("batch: entry " + std::to_string(k) + " (" + e.id + ") failed; recorded in " +
                slurm_files(out).tasks.string() + "/" + e.id + ".json");
}

// sbatch for --submit, looked up before anything is written; Error if it is not on PATH.
fs::path sbatch_for_submit() {
  const char* path = std::getenv("PATH");
  const std::optional<fs::path> sbatch = find_program("sbatch", path ? path : "");
  if (!sbatch)
    throw Error("--submit: sbatch is not on PATH (" + std::string(path ? path : "PATH is not set") +
                "); nothing was written or submitted. Run this on a machine with the Slurm "
                "client commands, or leave --submit out to write the scripts and submit them "
                "elsewhere");
  return *sbatch;
}

// --slurm: the array and summary scripts for the entries that are left to fit; with --submit,
// submitted. Bad entries are reported and left out, as are finished fits.
void write_slurm_batch(const Args& a, const std::vector<BatchEntry>& entries, const fs::path& out,
                       const std::optional<fs::path>& sbatch) {
  SlurmJobs jobs;
  jobs.binary = current_executable();
  jobs.manifest = fs::absolute(a.manifest).lexically_normal();
  jobs.out = fs::absolute(out).lexically_normal();
  jobs.concurrency = a.concurrency;
  jobs.cpus_per_task = a.cpus;
  jobs.sbatch_options = a.sbatch_options;
  int bad = 0, finished = 0;
  for (size_t k = 0; k < entries.size(); ++k) {
    const BatchEntry& e = entries[k];
    if (!e.error.empty()) {
      ++bad;
      std::cerr << "batch: " << e.where << ": " << e.error << " (left out of the array)\n";
    } else if (fs::exists(out / e.id / "result.json")) {
      ++finished;
    } else {
      jobs.tasks.push_back(k);
    }
  }
  // A new array starts without records: an older array's outcomes would be taken for its own.
  clear_task_records(out);
  const std::string left_out = std::to_string(finished) + " finished before, " +
                               std::to_string(bad) + " bad (left out of the array)";
  if (jobs.tasks.empty()) {
    std::cout << "batch: nothing to submit: " << left_out << "\n";
    std::vector<SummaryRow> rows;
    for (const BatchEntry& e : entries) rows.push_back(row_from_folder(e, out));
    finish_batch(out, a.manifest, rows);
    return;
  }
  const SlurmFiles files = write_slurm_scripts(jobs);
  if (jobs.tasks.back() > 1000)
    std::cerr << "batch: note: the array's task ids reach " << jobs.tasks.back()
              << "; Slurm refuses ids of MaxArraySize (1001 unless the cluster sets more) and "
                 "above: split the manifest if sbatch refuses the array\n";
  std::cout << "batch: " << jobs.tasks.size() << " fits in a Slurm job array (--array="
            << slurm_array_spec(jobs.tasks, jobs.concurrency) << "), " << left_out << "\n"
            << "  array job:   " << files.array_script.string() << " (logs " << files.logs.string()
            << "/fit-ARRAYJOB_TASK.out)\n"
            << "  summary job: " << files.summary_script.string() << " (after the array; writes "
            << (out / "summary.csv").string() << " and summary.json)\n";
  if (!sbatch) {
    std::cout << "submit with:\n  sh " << shell_quote(files.submit_script.string())
              << "\nwhich runs sbatch --parsable " << shell_quote(files.array_script.string())
              << " and then sbatch --dependency=afterany:ARRAYJOB "
              << shell_quote(files.summary_script.string()) << "\n";
    return;
  }
  const SlurmSubmission s = submit_slurm_jobs(*sbatch, files);
  std::cout << "slurm: array job " << s.array_job << ", summary job " << s.summary_job << "\n"
            << "  follow with squeue -j " << s.array_job << "," << s.summary_job
            << "; the summary is written when job " << s.summary_job << " ends\n";
}

const CommandRegistrar kBatch(305, [](CLI::App& app) {
  auto a = std::make_shared<Args>();
  auto* cmd = app.add_subcommand(
      "batch",
      "Run many fits one after another from a manifest (CSV or JSON, one fit per line or "
      "element), each into OUT/ID as `bodyshape fit --out OUT/ID`; finished fits are skipped, "
      "interrupted ones resumed; or, with --slurm, as a Slurm job array (docs/BATCH.md)");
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
  auto* slurm =
      cmd->add_flag("--slurm", a->slurm,
                    "Run no fit here: write a Slurm job array, one task per fit still to do "
                    "(bad entries and finished fits are left out), to OUT/slurm/array.sbatch, "
                    "a summary job that runs after it to OUT/slurm/summary.sbatch, and "
                    "OUT/slurm/submit.sh that submits both; task logs go to OUT/logs/. Re-running "
                    "it after an interrupted array submits what is left")
          ->group("Slurm");
  cmd->add_option("--slurm-concurrency", a->concurrency,
                  "At most this many array tasks (fits) run at once (sbatch --array=...%N); 0: as "
                  "many as the cluster gives")
      ->capture_default_str()
      ->check(CLI::Range(0, kMaxSlurmConcurrency))
      ->needs(slurm)
      ->group("Slurm");
  cmd->add_option("--slurm-cpus", a->cpus,
                  "CPUs per array task (sbatch --cpus-per-task), 1-" +
                      std::to_string(kMaxSlurmCpus) + "; each fit runs that many OpenMP threads")
      ->capture_default_str()
      ->check(CLI::Range(1, kMaxSlurmCpus))
      ->needs(slurm)
      ->group("Slurm");
  cmd->add_option("--slurm-option", a->sbatch_options,
                  "An sbatch option for both jobs, written as an #SBATCH line; repeatable. "
                  "Without leading dashes or with the '=' form: --slurm-option time=02:00:00, "
                  "--slurm-option=--partition=short, --slurm-option mem=4G. Not --array, "
                  "--output, --error, --dependency, --cpus-per-task, --parsable or --wrap (set "
                  "by bodyshape)")
      ->allow_extra_args(false)  // one value per occurrence: the manifest stays positional
      ->needs(slurm)
      ->group("Slurm");
  cmd->add_flag("--submit", a->submit,
                "Submit the two jobs with sbatch (the summary with --dependency=afterany:ARRAY) "
                "and print their job ids; without it, print how to submit them")
      ->needs(slurm)
      ->group("Slurm");
  auto* only = cmd->add_option("--only-index", a->only_index,
                               "Run only the manifest's entry K (0-based, counting bad entries "
                               "too; what an array task runs with K = SLURM_ARRAY_TASK_ID) and "
                               "record its outcome in OUT/slurm/tasks/ID.json; writes no summary")
                   ->check(CLI::Range(0L, 100000000L))
                   ->excludes(slurm)
                   ->group("Slurm");
  cmd->add_flag("--summary-only", a->summary_only,
                "Run no fit: write OUT/summary.csv and OUT/summary.json from the fit folders and "
                "the array tasks' records (what the summary job runs); an entry without "
                "OUT/ID/result.json is failed")
      ->excludes(slurm)
      ->excludes(only)
      ->group("Slurm");
  cmd->footer(
      "Exit status: 0 if every fit is done or was finished before, 1 if any entry is bad or any "
      "fit failed (the others still run), or if the manifest cannot be read at all. With "
      "--slurm: 0 once the scripts are written (and submitted); bad entries are listed and left "
      "out, and the summary job's exit status is the batch's.");
  cmd->callback([a] {
    const bool quiet = global_flags().quiet;
    const fs::path out = a->out;
    // Every refusal before anything is written.
    for (std::string& o : a->sbatch_options) o = normalise_sbatch_option(o);
    std::vector<BatchEntry> entries = read_batch_manifest(a->manifest);
    std::optional<fs::path> sbatch;
    if (a->submit) sbatch = sbatch_for_submit();
    const bool slurm_mode = a->slurm || a->summary_only || a->only_index >= 0;
    if (slurm_mode)
      for (BatchEntry& e : entries)
        if (e.error.empty()) e.error = slurm_reserved_id_error(e.id);
    std::error_code ec;
    if (fs::exists(out, ec) && !fs::is_directory(out, ec))
      throw IOError(out.string(), "exists and is not a folder; choose another --out");
    fs::create_directories(out, ec);
    if (ec) throw IOError(out.string(), "cannot create the output folder (" + ec.message() + ")");

    if (a->slurm) return write_slurm_batch(*a, entries, out, sbatch);
    if (a->only_index >= 0) return run_one_entry(*a, entries, out);
    std::vector<SummaryRow> rows;
    if (a->summary_only) {
      for (const BatchEntry& e : entries) rows.push_back(row_from_folder(e, out));
    } else {
      // The closing line of each fit goes with the progress, to stderr; stdout gets the summary.
      std::ostream fit_report(quiet ? nullptr : std::cerr.rdbuf());
      for (size_t k = 0; k < entries.size(); ++k)
        rows.push_back(run_entry(entries[k], out, entry_tag(entries, k), quiet, fit_report));
    }
    finish_batch(out, a->manifest, rows);
  });
});

}  // namespace
}  // namespace bodyshape::cli
