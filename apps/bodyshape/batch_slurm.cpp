// The Slurm mode of `bodyshape batch` (batch_slurm.h, docs/BATCH.md "Slurm"): the job scripts,
// their submission through sbatch, and the records the array tasks leave for the summary job.
#include "batch_slurm.h"

#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <nlohmann/json.hpp>
#include <sstream>

#include "bodyshape/core/error.h"
#include "bodyshape/io/atomic_file.h"
#include "text_util.h"

extern char** environ;

namespace bodyshape::cli {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

// A script line cannot hold a line break, so neither can a path written into one.
const std::string& one_line(const std::string& s, const std::string& what) {
  if (s.find_first_of("\r\n") != std::string::npos)
    throw InvalidInput(what + " '" + s +
                       "': a path with a line break cannot go into a Slurm script");
  return s;
}

// The command line of a job: BINARY batch MANIFEST --out OUT, shell-quoted.
std::string batch_command(const SlurmJobs& jobs) {
  return shell_quote(one_line(jobs.binary.string(), "the bodyshape executable")) + " batch " +
         shell_quote(one_line(jobs.manifest.string(), "the manifest")) + " --out " +
         shell_quote(one_line(jobs.out.string(), "--out"));
}

// sbatch --output=PATTERN for a log named `name` (with Slurm's replacements) in OUT/logs.
std::string log_option(const SlurmJobs& jobs, const std::string& name) {
  const std::string folder = one_line(slurm_files(jobs.out).logs.string(), "--out");
  return "#SBATCH --output=" + sbatch_quote(sbatch_literal(folder) + "/" + name) + "\n";
}

std::string user_options(const SlurmJobs& jobs) {
  std::string lines;
  for (const std::string& o : jobs.sbatch_options) lines += "#SBATCH " + o + "\n";
  return lines;
}

// The number before ';' in what `sbatch --parsable` prints ("123" or "123;cluster").
std::string parse_job_id(const std::string& printed, const fs::path& script) {
  const std::string text = trim(printed);
  const std::string id = text.substr(0, text.find(';'));
  if (id.empty() ||
      !std::all_of(id.begin(), id.end(), [](unsigned char c) { return std::isdigit(c) != 0; }))
    throw Error("sbatch " + script.string() + ": printed '" + text + "', not a job id");
  return id;
}

// Runs `program args...` without a shell and returns what it printed on stdout; its stderr goes
// to ours. `status` gets its exit code (-1 if it did not exit normally).
std::string run_program(const fs::path& program, const std::vector<std::string>& args,
                        int& status) {
  int fds[2];
  if (pipe(fds) != 0) throw Error(std::string("cannot create a pipe: ") + std::strerror(errno));
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_adddup2(&actions, fds[1], STDOUT_FILENO);
  posix_spawn_file_actions_addclose(&actions, fds[0]);
  posix_spawn_file_actions_addclose(&actions, fds[1]);
  std::vector<std::string> argv_text = {program.string()};
  argv_text.insert(argv_text.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (std::string& a : argv_text) argv.push_back(a.data());
  argv.push_back(nullptr);
  pid_t pid = 0;
  const int rc = posix_spawn(&pid, program.c_str(), &actions, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  close(fds[1]);
  if (rc != 0) {
    close(fds[0]);
    throw Error(program.string() + ": cannot run it (" + std::strerror(rc) + ")");
  }
  std::string out;
  char buf[4096];
  for (;;) {
    const ssize_t n = read(fds[0], buf, sizeof buf);
    if (n > 0) {
      out.append(buf, size_t(n));
    } else if (n == 0 || errno != EINTR) {
      break;
    }
  }
  close(fds[0]);
  int wstatus = 0;
  while (waitpid(pid, &wstatus, 0) < 0 && errno == EINTR) {
  }
  status = WIFEXITED(wstatus) ? WEXITSTATUS(wstatus) : -1;
  return out;
}

fs::path record_path(const fs::path& out, const std::string& id) {
  return slurm_files(out).tasks / (id + ".json");
}

}  // namespace

std::string slurm_reserved_id_error(const std::string& id) {
  if (id == kSlurmFolder)
    return "id: '" + id + "' is the folder of the Slurm scripts (--slurm); rename the entry";
  if (id == kSlurmLogFolder)
    return "id: '" + id + "' is the folder of the Slurm logs (--slurm); rename the entry";
  return {};
}

SlurmFiles slurm_files(const fs::path& out) {
  const fs::path slurm = out / kSlurmFolder;
  return {slurm / "array.sbatch", slurm / "summary.sbatch", slurm / "submit.sh",
          out / kSlurmLogFolder, slurm / "tasks"};
}

std::string slurm_array_spec(const std::vector<size_t>& tasks, int concurrency) {
  if (tasks.empty()) throw InvalidInput("a Slurm job array needs at least one task");
  std::vector<size_t> ids = tasks;
  std::sort(ids.begin(), ids.end());
  ids.erase(std::unique(ids.begin(), ids.end()), ids.end());
  std::ostringstream spec;
  for (size_t i = 0; i < ids.size();) {
    size_t j = i;
    while (j + 1 < ids.size() && ids[j + 1] == ids[j] + 1) ++j;
    spec << (i > 0 ? "," : "") << ids[i];
    if (j > i) spec << "-" << ids[j];
    i = j + 1;
  }
  if (concurrency > 0) spec << "%" << concurrency;
  return spec.str();
}

std::string normalise_sbatch_option(const std::string& option) {
  std::string o = trim(option);
  if (o.empty()) throw InvalidInput("--slurm-option: empty; give e.g. time=02:00:00");
  if (o.find_first_of("\r\n") != std::string::npos)
    throw InvalidInput("--slurm-option '" + option + "': holds a line break");
  if (o[0] != '-') o = "--" + o;
  // The option's name: a long one up to '=' or a blank, a short one its first two characters.
  const std::string name =
      o.starts_with("--") ? o.substr(0, o.find_first_of("= \t")) : o.substr(0, 2);
  static const std::vector<std::string> kSet = {"--array",         "-a", "--output",     "-o",
                                                "--error",         "-e", "--dependency", "-d",
                                                "--cpus-per-task", "-c", "--parsable",   "--wrap"};
  if (std::find(kSet.begin(), kSet.end(), name) != kSet.end())
    throw InvalidInput("--slurm-option '" + option + "': " + name +
                       " is set by bodyshape (the array from the manifest and "
                       "--slurm-concurrency, the logs in OUT/logs/, the CPUs from --slurm-cpus, "
                       "the summary's dependency on the array)");
  return o;
}

std::string shell_quote(const std::string& s) {
  const bool safe = !s.empty() && std::all_of(s.begin(), s.end(), [](unsigned char c) {
    return std::isalnum(c) || std::strchr("_./:=@%+,-", c) != nullptr;
  });
  if (safe) return s;
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

std::string sbatch_quote(const std::string& s) {
  if (!s.empty() && s.find_first_of(" \t'\"\\#") == std::string::npos) return s;
  // sbatch's reader of #SBATCH lines: double quotes group, a backslash escapes the next
  // character (inside quotes too), an unquoted '#' starts a comment.
  std::string q = "\"";
  for (char c : s) {
    if (c == '\\' || c == '"') q += '\\';
    q += c;
  }
  return q + "\"";
}

std::string sbatch_literal(const std::string& s) {
  std::string out;
  for (char c : s) out += c == '%' ? std::string("%%") : std::string(1, c);
  return out;
}

std::string slurm_array_script(const SlurmJobs& jobs) {
  std::ostringstream s;
  s << "#!/bin/bash\n"
       "# One Slurm array task per fit of the manifest, written by `bodyshape batch --slurm`\n"
       "# (docs/BATCH.md, \"Slurm\"). Task K fits the manifest's entry K (0-based) into OUT/ID as\n"
       "# `bodyshape batch` does (a finished fit is skipped, an interrupted one resumed) and\n"
       "# records the outcome for the summary job. Submit with submit.sh beside this file.\n"
       "#SBATCH --job-name=bodyshape-fit\n"
    << "#SBATCH --array=" << slurm_array_spec(jobs.tasks, jobs.concurrency) << "\n"
    << "#SBATCH --cpus-per-task=" << jobs.cpus_per_task << "\n"
    << log_option(jobs, "fit-%A_%a.out") << user_options(jobs)
    << "# The fit's OpenMP threads: one per CPU of the task, waiting passively.\n"
       "export OMP_NUM_THREADS=\"${SLURM_CPUS_PER_TASK:-"
    << jobs.cpus_per_task
    << "}\"\n"
       "export OMP_WAIT_POLICY=\"${OMP_WAIT_POLICY:-passive}\"\n"
       "exec "
    << batch_command(jobs)
    << " --only-index \"${SLURM_ARRAY_TASK_ID:?is not set: submit this script with sbatch}\"\n";
  return s.str();
}

std::string slurm_summary_script(const SlurmJobs& jobs) {
  std::ostringstream s;
  s << "#!/bin/bash\n"
       "# The summary of the Slurm batch, written by `bodyshape batch --slurm` (docs/BATCH.md,\n"
       "# \"Slurm\"). Runs after every task of the array (submit.sh gives it\n"
       "# --dependency=afterany:ARRAY) and writes OUT/summary.csv and OUT/summary.json from the "
       "fit\n"
       "# folders and the tasks' records; no fit is run.\n"
       "#SBATCH --job-name=bodyshape-summary\n"
       "#SBATCH --cpus-per-task=1\n"
    << log_option(jobs, "summary-%j.out") << user_options(jobs)
    << "export OMP_NUM_THREADS=1\n"
       "exec "
    << batch_command(jobs) << " --summary-only\n";
  return s.str();
}

std::string slurm_submit_script(const SlurmJobs& jobs) {
  const SlurmFiles f = slurm_files(jobs.out);
  std::ostringstream s;
  s << "#!/bin/sh\n"
       "# Submits the Slurm batch written by `bodyshape batch --slurm` (docs/BATCH.md, "
       "\"Slurm\"):\n"
       "# the array of fits, then the summary job after it. `--submit` does the same.\n"
       "set -eu\n"
       "array=$(sbatch --parsable "
    << shell_quote(one_line(f.array_script.string(), "--out"))
    << ")\n"
       "array=${array%%;*}\n"
       "summary=$(sbatch --parsable --dependency=afterany:\"$array\" "
    << shell_quote(f.summary_script.string())
    << ")\n"
       "echo \"slurm: array job $array, summary job ${summary%%;*}\"\n";
  return s.str();
}

SlurmFiles write_slurm_scripts(const SlurmJobs& jobs) {
  const SlurmFiles f = slurm_files(jobs.out);
  // Every text first, so that a path that cannot go into a script leaves no file behind.
  const std::string array = slurm_array_script(jobs), summary = slurm_summary_script(jobs),
                    submit = slurm_submit_script(jobs);
  std::error_code ec;
  fs::create_directories(f.logs, ec);
  if (ec) throw IOError(f.logs.string(), "cannot create the log folder (" + ec.message() + ")");
  const auto executable = fs::perms::owner_all | fs::perms::group_read | fs::perms::group_exec |
                          fs::perms::others_read | fs::perms::others_exec;
  for (const auto& [path, text] :
       {std::pair{f.array_script, array}, std::pair{f.summary_script, summary},
        std::pair{f.submit_script, submit}}) {
    write_text_atomic(path, text);
    fs::permissions(path, executable, ec);
    if (ec) throw IOError(path.string(), "cannot make it executable (" + ec.message() + ")");
  }
  return f;
}

std::optional<fs::path> find_program(const std::string& name, const std::string& path) {
  const auto runnable = [](const fs::path& p) {
    std::error_code ec;
    return fs::is_regular_file(p, ec) && access(p.c_str(), X_OK) == 0;
  };
  if (name.find('/') != std::string::npos)
    return runnable(name) ? std::optional<fs::path>(name) : std::nullopt;
  size_t start = 0;
  for (;;) {
    const size_t end = path.find(':', start);
    const std::string dir = path.substr(start, end == std::string::npos ? end : end - start);
    const fs::path candidate = (dir.empty() ? fs::path(".") : fs::path(dir)) / name;
    if (runnable(candidate)) return candidate;
    if (end == std::string::npos) return std::nullopt;
    start = end + 1;
  }
}

SlurmSubmission submit_slurm_jobs(const fs::path& sbatch, const SlurmFiles& files) {
  SlurmSubmission s;
  int status = 0;
  std::string printed = run_program(sbatch, {"--parsable", files.array_script.string()}, status);
  if (status != 0)
    throw Error("sbatch " + files.array_script.string() + " failed (exit status " +
                std::to_string(status) + "; its message is above); nothing was submitted");
  s.array_job = parse_job_id(printed, files.array_script);
  const std::string dependency = "--dependency=afterany:" + s.array_job;
  const std::string by_hand = "; the array job " + s.array_job +
                              " is queued: submit the summary by hand with sbatch " + dependency +
                              " " + shell_quote(files.summary_script.string());
  printed = run_program(sbatch, {"--parsable", dependency, files.summary_script.string()}, status);
  if (status != 0)
    throw Error("sbatch " + files.summary_script.string() + " failed (exit status " +
                std::to_string(status) + ")" + by_hand);
  try {
    s.summary_job = parse_job_id(printed, files.summary_script);
  } catch (const Error& e) {
    throw Error(e.what() + by_hand);
  }
  return s;
}

void write_task_record(const fs::path& out, const std::string& id, const TaskRecord& record) {
  const char* job = std::getenv("SLURM_JOB_ID");
  const nlohmann::ordered_json r = {
      {"format", "bodyshape-batch-task"},
      {"version", 1},
      {"id", id},
      {"status", record.status},
      {"error", record.error.empty() ? nlohmann::ordered_json(nullptr)
                                     : nlohmann::ordered_json(record.error)},
      {"seconds", record.seconds},
      {"slurm_job_id", job ? nlohmann::ordered_json(job) : nlohmann::ordered_json(nullptr)}};
  write_text_atomic(record_path(out, id), r.dump(2) + "\n");
}

std::optional<TaskRecord> read_task_record(const fs::path& out, const std::string& id) {
  const fs::path file = record_path(out, id);
  std::error_code ec;
  if (!fs::exists(file, ec)) return std::nullopt;
  json r;
  try {
    r = json::parse(read_text_file(file));
  } catch (const json::exception& e) {
    throw IOError(file.string(), std::string("not valid JSON (") + e.what() + ")");
  }
  if (!r.is_object() || r.value("format", "") != "bodyshape-batch-task" || !r.contains("status") ||
      !r["status"].is_string())
    throw IOError(file.string(), "not a task record of `bodyshape batch --only-index`");
  TaskRecord t;
  t.status = r["status"].get<std::string>();
  if (r.contains("error") && r["error"].is_string()) t.error = r["error"].get<std::string>();
  if (r.contains("seconds") && r["seconds"].is_number()) t.seconds = r["seconds"].get<double>();
  return t;
}

void remove_task_record(const fs::path& out, const std::string& id) {
  std::error_code ec;
  fs::remove(record_path(out, id), ec);
  if (ec) throw IOError(record_path(out, id).string(), "cannot remove it (" + ec.message() + ")");
}

void clear_task_records(const fs::path& out) {
  const fs::path dir = slurm_files(out).tasks;
  std::error_code ec;
  if (!fs::exists(dir, ec)) return;
  for (const fs::directory_entry& e : fs::directory_iterator(dir, ec))
    if (e.path().extension() == ".json" && !fs::remove(e.path(), ec) && ec) break;
  if (ec) throw IOError(dir.string(), "cannot clear the task records (" + ec.message() + ")");
}

fs::path current_executable() {
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (ec)
    throw IOError("/proc/self/exe", "cannot find the bodyshape executable (" + ec.message() + ")");
  return exe;
}

}  // namespace bodyshape::cli
