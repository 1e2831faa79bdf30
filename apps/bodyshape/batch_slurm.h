// `bodyshape batch --slurm` (docs/BATCH.md, "Slurm"): the batch as a Slurm job array, one array
// task per fit, plus a summary job that runs after the array. Slurm does the scheduling; this
// only writes its scripts, submits them with sbatch and keeps what each task did, so that the
// summary job can tell a fitted entry from one whose task failed or never ran.
//
// Under --out DIR: DIR/slurm/array.sbatch (the array: task K runs `bodyshape batch MANIFEST
// --out DIR --only-index K`, K the entry's 0-based index in the manifest), DIR/slurm/summary.sbatch
// (`--summary-only`), DIR/slurm/submit.sh (both, the summary depending on the array), the task
// records DIR/slurm/tasks/ID.json and the logs DIR/logs/. Plain data and free functions, no
// CLI11: the tests compile this file on its own.
#pragma once

#include <cstddef>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace bodyshape::cli {

/// The folders under --out of the Slurm mode: no manifest entry may use them as its id.
inline constexpr const char* kSlurmFolder = "slurm";
inline constexpr const char* kSlurmLogFolder = "logs";
/// Why `id` cannot be a fit folder in the Slurm mode; empty if it can.
std::string slurm_reserved_id_error(const std::string& id);

/// Upper bounds of the options (checked by CLI11 in cmd_batch.cpp).
inline constexpr int kMaxSlurmConcurrency = 100000;
inline constexpr int kMaxSlurmCpus = 1024;

/// What the scripts run. Paths are absolute.
struct SlurmJobs {
  std::filesystem::path binary;    ///< the bodyshape executable the jobs run
  std::filesystem::path manifest;  ///< the manifest, read again by every task
  std::filesystem::path out;       ///< the batch's --out
  std::vector<std::size_t> tasks;  ///< the array task ids: manifest entry indices, ascending
  int concurrency = 0;             ///< at most this many tasks at once (the array's %N); 0: any
  int cpus_per_task = 1;           ///< CPUs of each task, and its OpenMP threads
  std::vector<std::string> sbatch_options;  ///< extra options of both jobs (normalised)
};

/// The files of the Slurm mode under `out`.
struct SlurmFiles {
  std::filesystem::path array_script, summary_script, submit_script, logs, tasks;
};
SlurmFiles slurm_files(const std::filesystem::path& out);

/// sbatch's --array value: the ids, consecutive ones as ranges, then "%N" if concurrency > 0
/// ("0-2,5,7-9%4"). InvalidInput if `tasks` is empty.
std::string slurm_array_spec(const std::vector<std::size_t>& tasks, int concurrency);

/// An option for both jobs as `--slurm-option` gives it: "time=02:00:00" (a leading "--" is
/// added) or "--time=02:00:00", "-p short". InvalidInput naming --slurm-option if it is empty,
/// holds a line break, or is one the scripts set themselves (--array, --output, --error,
/// --dependency, --cpus-per-task, --parsable, --wrap).
std::string normalise_sbatch_option(const std::string& option);

/// `s` for a POSIX shell: as is if it holds only safe characters, else in single quotes.
std::string shell_quote(const std::string& s);
/// `s` as one argument of an `#SBATCH` line, which sbatch splits itself: as is if it holds no
/// blank, quote, backslash or '#'; else in double quotes, with '\' and '"' escaped.
std::string sbatch_quote(const std::string& s);
/// Literal text in a file name pattern of sbatch --output ('%' starts a replacement): '%' doubled.
std::string sbatch_literal(const std::string& s);

/// The scripts' text. InvalidInput if a path holds a line break (no script line can hold one).
std::string slurm_array_script(const SlurmJobs& jobs);
std::string slurm_summary_script(const SlurmJobs& jobs);
std::string slurm_submit_script(const SlurmJobs& jobs);

/// Writes the three scripts (executable) and creates the log folder; returns their paths.
SlurmFiles write_slurm_scripts(const SlurmJobs& jobs);

/// `name` found on `path` (a PATH value, ':'-separated) as an executable file; nullopt if none.
std::optional<std::filesystem::path> find_program(const std::string& name, const std::string& path);

/// The job ids sbatch reported.
struct SlurmSubmission {
  std::string array_job, summary_job;
};

/// Submits the array, then the summary with --dependency=afterany:ARRAY, by running `sbatch`
/// (no shell in between). Error if a submission fails (naming the script and, after the array
/// went in, its job id and how to submit the summary by hand).
SlurmSubmission submit_slurm_jobs(const std::filesystem::path& sbatch, const SlurmFiles& files);

/// What one array task did with its entry, for the summary job (DIR/slurm/tasks/ID.json).
struct TaskRecord {
  std::string status;  ///< done | skipped-finished | failed
  std::string error;
  double seconds = 0;
};
void write_task_record(const std::filesystem::path& out, const std::string& id,
                       const TaskRecord& record);
/// The record of `id`, nullopt if there is none. IOError naming the file if it is unreadable.
std::optional<TaskRecord> read_task_record(const std::filesystem::path& out, const std::string& id);
void remove_task_record(const std::filesystem::path& out, const std::string& id);
/// Removes every task record (a new array starts with none).
void clear_task_records(const std::filesystem::path& out);

/// The absolute path of the running executable (/proc/self/exe).
std::filesystem::path current_executable();

}  // namespace bodyshape::cli
