// The Slurm scripts of `bodyshape batch --slurm` (apps/bodyshape/batch_slurm.h, docs/BATCH.md
// "Slurm"): the array range and its %N, the log paths, the quoting of paths for the shell and
// for sbatch's own reader of #SBATCH lines, the options refused, and the submission through an
// sbatch stand-in. tests/slurm/slurm_batch_test.sh runs the same scripts on a real cluster.
#include "batch_slurm.h"

#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "bodyshape/core/error.h"
#include "bodyshape/io/atomic_file.h"
#include "test_util.h"

namespace bodyshape {
namespace {

namespace fs = std::filesystem;
using namespace bodyshape::cli;
using testing::TempDir;

bool mentions(const std::string& text, const std::string& word) {
  return text.find(word) != std::string::npos;
}

// The #SBATCH lines of a script, each split into its arguments as sbatch splits them: blanks
// separate, double or single quotes group, a backslash takes the next character as it is, an
// unquoted '#' ends the line (Slurm's sbatch/opt.c, _get_argument).
std::vector<std::vector<std::string>> sbatch_lines(const std::string& script) {
  std::vector<std::vector<std::string>> lines;
  size_t start = 0;
  while (start < script.size()) {
    size_t end = script.find('\n', start);
    if (end == std::string::npos) end = script.size();
    const std::string line = script.substr(start, end - start);
    start = end + 1;
    if (!line.starts_with("#SBATCH")) continue;
    std::vector<std::string> args;
    std::string arg;
    bool in_arg = false, escaped = false;
    char quote = 0;
    for (size_t i = 7; i < line.size(); ++i) {
      const char c = line[i];
      if (escaped) {
        arg += c;
        escaped = false;
      } else if (c == '\\') {
        escaped = in_arg = true;
      } else if (quote) {
        if (c == quote)
          quote = 0;
        else
          arg += c;
      } else if (c == '"' || c == '\'') {
        quote = c;
        in_arg = true;
      } else if (c == '#') {
        break;
      } else if (c == ' ' || c == '\t') {
        if (in_arg) args.push_back(arg);
        arg.clear();
        in_arg = false;
      } else {
        arg += c;
        in_arg = true;
      }
    }
    if (in_arg) args.push_back(arg);
    lines.push_back(args);
  }
  return lines;
}

// The value of `--name=VALUE` among the #SBATCH lines; "" if there is none.
std::string sbatch_value(const std::string& script, const std::string& name) {
  for (const auto& args : sbatch_lines(script))
    for (const std::string& a : args)
      if (a.starts_with(name + "=")) return a.substr(name.size() + 1);
  return {};
}

// What /bin/sh makes of `words` (printed one per line).
std::vector<std::string> shell_words(const std::string& words) {
  FILE* pipe = popen(("printf '%s\\n' " + words).c_str(), "r");
  std::string out;
  char buf[512];
  size_t n;
  while ((n = fread(buf, 1, sizeof buf, pipe)) > 0) out.append(buf, n);
  pclose(pipe);
  std::vector<std::string> lines;
  size_t start = 0;
  for (size_t end; (end = out.find('\n', start)) != std::string::npos; start = end + 1)
    lines.push_back(out.substr(start, end - start));
  return lines;
}

SlurmJobs jobs_in(const fs::path& out) {
  SlurmJobs j;
  j.binary = "/opt/bodyshape/bin/bodyshape";
  j.manifest = "/data/fits.csv";
  j.out = out;
  j.tasks = {0, 1, 2};
  return j;
}

TEST(BatchSlurm, ArraySpecListsTheTasksAsRangesWithTheConcurrency) {
  EXPECT_EQ(slurm_array_spec({0, 1, 2}, 0), "0-2");
  EXPECT_EQ(slurm_array_spec({0, 1, 2}, 4), "0-2%4");
  EXPECT_EQ(slurm_array_spec({5}, 1), "5%1");
  // Bad entries and finished fits leave gaps; order and repeats do not matter.
  EXPECT_EQ(slurm_array_spec({7, 0, 2, 3, 4, 9, 10, 3}, 2), "0,2-4,7,9-10%2");
  EXPECT_THROW(slurm_array_spec({}, 2), InvalidInput);
}

TEST(BatchSlurm, ArrayScriptRunsOneEntryPerTaskWithItsLogInOutLogs) {
  SlurmJobs j = jobs_in("/scratch/run");
  j.tasks = {0, 2, 3};
  j.concurrency = 2;
  j.cpus_per_task = 4;
  j.sbatch_options = {"--time=02:00:00", "-p short"};
  const std::string s = slurm_array_script(j);
  EXPECT_TRUE(s.starts_with("#!/bin/bash\n")) << s;
  EXPECT_EQ(sbatch_value(s, "--array"), "0,2-3%2") << s;
  EXPECT_EQ(sbatch_value(s, "--cpus-per-task"), "4") << s;
  EXPECT_EQ(sbatch_value(s, "--output"), "/scratch/run/logs/fit-%A_%a.out") << s;
  EXPECT_EQ(sbatch_value(s, "--time"), "02:00:00") << s;
  bool partition = false;
  for (const auto& args : sbatch_lines(s))
    partition |= args == std::vector<std::string>{"-p", "short"};
  EXPECT_TRUE(partition) << s;
  EXPECT_TRUE(mentions(s, "export OMP_NUM_THREADS=\"${SLURM_CPUS_PER_TASK:-4}\"")) << s;
  EXPECT_TRUE(mentions(s,
                       "exec /opt/bodyshape/bin/bodyshape batch /data/fits.csv --out "
                       "/scratch/run --only-index \"${SLURM_ARRAY_TASK_ID:?"))
      << s;
  // Every #SBATCH line comes before the first command: sbatch reads no further.
  EXPECT_LT(s.rfind("#SBATCH"), s.find("\nexport ")) << s;

  const std::string summary = slurm_summary_script(j);
  EXPECT_EQ(sbatch_value(summary, "--output"), "/scratch/run/logs/summary-%j.out") << summary;
  EXPECT_EQ(sbatch_value(summary, "--array"), "") << summary;
  EXPECT_EQ(sbatch_value(summary, "--time"), "02:00:00") << summary;
  EXPECT_TRUE(mentions(summary, "--out /scratch/run --summary-only\n")) << summary;

  const std::string submit = slurm_submit_script(j);
  EXPECT_TRUE(mentions(submit, "sbatch --parsable /scratch/run/slurm/array.sbatch")) << submit;
  EXPECT_TRUE(mentions(submit,
                       "--dependency=afterany:\"$array\" "
                       "/scratch/run/slurm/summary.sbatch"))
      << submit;
}

TEST(BatchSlurm, PathsWithSpacesAndSpecialCharactersSurviveShellAndSbatch) {
  // A space, Slurm's '%', sbatch's comment '#', both quotes and a backslash.
  const std::string odd = "/scratch/my run 50% #2 'a' \"b\" c\\d";
  SlurmJobs j = jobs_in(odd);
  j.binary = "/opt/body shape/bodyshape";
  j.manifest = "/data/my fits.csv";
  const std::string s = slurm_array_script(j);
  // sbatch reads the log pattern back with '%%' for the folder's '%' (a literal percent).
  EXPECT_EQ(sbatch_value(s, "--output"),
            "/scratch/my run 50%% #2 'a' \"b\" c\\d/logs/fit-%A_%a.out")
      << s;
  EXPECT_EQ(sbatch_value(slurm_summary_script(j), "--output"),
            "/scratch/my run 50%% #2 'a' \"b\" c\\d/logs/summary-%j.out");
  // The shell gets every path as one word.
  const size_t exec = s.find("exec ");
  ASSERT_NE(exec, std::string::npos) << s;
  const std::string command = s.substr(exec + 5, s.find(" --only-index", exec) - exec - 5);
  EXPECT_EQ(shell_words(command), (std::vector<std::string>{"/opt/body shape/bodyshape", "batch",
                                                            "/data/my fits.csv", "--out", odd}))
      << command;
  EXPECT_EQ(shell_words(shell_quote("it's")), std::vector<std::string>{"it's"});
  EXPECT_EQ(shell_quote("/plain/path-1.csv"), "/plain/path-1.csv");
  EXPECT_EQ(shell_words(shell_quote("")), std::vector<std::string>{""});
  EXPECT_EQ(sbatch_quote("/plain/path"), "/plain/path");
  EXPECT_EQ(sbatch_literal("a%b%%"), "a%%b%%%%");
  // No script line can hold a line break.
  EXPECT_THROW(slurm_array_script(jobs_in("/scratch/two\nlines")), InvalidInput);
}

TEST(BatchSlurm, SbatchOptionsAreNormalisedAndThoseTheScriptsSetAreRefused) {
  EXPECT_EQ(normalise_sbatch_option("time=02:00:00"), "--time=02:00:00");
  EXPECT_EQ(normalise_sbatch_option(" --mem=4G "), "--mem=4G");
  EXPECT_EQ(normalise_sbatch_option("-p short"), "-p short");
  EXPECT_EQ(normalise_sbatch_option("job-name=mine"), "--job-name=mine");
  for (const char* set : {"array=0-3", "--array=1", "-a 1", "output=x", "--error=y", "-e y",
                          "dependency=afterok:1", "--cpus-per-task=8", "-c8", "parsable"}) {
    try {
      normalise_sbatch_option(set);
      ADD_FAILURE() << set << " was accepted";
    } catch (const InvalidInput& e) {
      EXPECT_TRUE(mentions(e.what(), "--slurm-option")) << e.what();
      EXPECT_TRUE(mentions(e.what(), "set by bodyshape")) << e.what();
    }
  }
  EXPECT_THROW(normalise_sbatch_option("  "), InvalidInput);
  EXPECT_THROW(normalise_sbatch_option("time=1\n#SBATCH --array=5"), InvalidInput);
  EXPECT_EQ(slurm_reserved_id_error("anna"), "");
  EXPECT_TRUE(mentions(slurm_reserved_id_error("logs"), "Slurm logs"));
  EXPECT_TRUE(mentions(slurm_reserved_id_error("slurm"), "Slurm scripts"));
}

TEST(BatchSlurm, WritesExecutableScriptsAndTheLogFolder) {
  const TempDir tmp;
  const fs::path out = tmp / "out dir";
  const SlurmFiles f = write_slurm_scripts(jobs_in(out));
  EXPECT_EQ(f.array_script, out / "slurm/array.sbatch");
  EXPECT_EQ(f.summary_script, out / "slurm/summary.sbatch");
  EXPECT_EQ(f.submit_script, out / "slurm/submit.sh");
  EXPECT_TRUE(fs::is_directory(out / "logs"));
  for (const fs::path& p : {f.array_script, f.summary_script, f.submit_script}) {
    ASSERT_TRUE(fs::is_regular_file(p)) << p;
    EXPECT_NE(fs::status(p).permissions() & fs::perms::owner_exec, fs::perms::none) << p;
  }
  EXPECT_EQ(read_text_file(f.array_script), slurm_array_script(jobs_in(out)));
}

// A stand-in for sbatch: appends its arguments (one per line, then "--") to CALLS and prints
// the next job id, "41;cluster" and then "42", as `sbatch --parsable` does; exits 1 on a script
// named fail.sbatch.
fs::path fake_sbatch(const fs::path& dir) {
  const fs::path exe = dir / "sbatch";
  std::ofstream(exe)
      << "#!/bin/sh\n"
         "for a in \"$@\"; do printf '%s\\n' \"$a\"; done >>\"$(dirname \"$0\")/calls\"\n"
         "echo -- >>\"$(dirname \"$0\")/calls\"\n"
         "case \"$*\" in *fail.sbatch*) echo 'sbatch: error: refused' >&2; exit 1;; esac\n"
         "n=$(grep -c -- '^--$' \"$(dirname \"$0\")/calls\")\n"
         "if [ \"$n\" = 1 ]; then echo '41;cluster'; else echo 42; fi\n";
  fs::permissions(exe, fs::perms::owner_all);
  return exe;
}

TEST(BatchSlurm, SubmitsTheSummaryAfterTheArrayAndNamesAFailedSubmission) {
  const TempDir tmp;
  const fs::path bin = tmp / "bin";
  fs::create_directories(bin);
  const fs::path sbatch = fake_sbatch(bin);
  const SlurmFiles f = write_slurm_scripts(jobs_in(tmp / "my out"));
  const SlurmSubmission s = submit_slurm_jobs(sbatch, f);
  EXPECT_EQ(s.array_job, "41");
  EXPECT_EQ(s.summary_job, "42");
  EXPECT_EQ(read_text_file(bin / "calls"), "--parsable\n" + f.array_script.string() +
                                               "\n--\n--parsable\n" + "--dependency=afterany:41\n" +
                                               f.summary_script.string() + "\n--\n");

  SlurmFiles bad = f;
  bad.array_script = tmp / "fail.sbatch";
  try {
    submit_slurm_jobs(sbatch, bad);
    ADD_FAILURE() << "a refused submission was not reported";
  } catch (const Error& e) {
    EXPECT_TRUE(mentions(e.what(), "fail.sbatch failed")) << e.what();
    EXPECT_TRUE(mentions(e.what(), "nothing was submitted")) << e.what();
  }
}

TEST(BatchSlurm, FindsProgramsOnPathOnlyWhenExecutable) {
  const TempDir tmp;
  fs::create_directories(tmp / "a");
  fs::create_directories(tmp / "b");
  std::ofstream(tmp / "a/sbatch") << "not executable";
  const fs::path exe = fake_sbatch(tmp / "b");
  const std::string path = (tmp / "a").string() + ":" + (tmp / "b").string();
  EXPECT_EQ(find_program("sbatch", path), exe);
  EXPECT_EQ(find_program("sbatch", (tmp / "a").string()), std::nullopt);
  EXPECT_EQ(find_program("sbatch", ""), std::nullopt);
  EXPECT_EQ(find_program(exe.string(), ""), exe);
}

TEST(BatchSlurm, TaskRecordsRoundTripAndAreCleared) {
  const TempDir tmp;
  EXPECT_EQ(read_task_record(tmp.path(), "anna"), std::nullopt);
  clear_task_records(tmp.path());  // no folder yet: nothing to do
  write_task_record(tmp.path(), "anna", {"failed", "scan.ply: not a PLY file", 1.5});
  write_task_record(tmp.path(), "ben", {"done", "", 12.25});
  const auto anna = read_task_record(tmp.path(), "anna");
  ASSERT_TRUE(anna);
  EXPECT_EQ(anna->status, "failed");
  EXPECT_EQ(anna->error, "scan.ply: not a PLY file");
  EXPECT_DOUBLE_EQ(anna->seconds, 1.5);
  EXPECT_EQ(read_task_record(tmp.path(), "ben")->status, "done");
  remove_task_record(tmp.path(), "ben");
  EXPECT_EQ(read_task_record(tmp.path(), "ben"), std::nullopt);
  clear_task_records(tmp.path());
  EXPECT_EQ(read_task_record(tmp.path(), "anna"), std::nullopt);
  write_text_atomic(tmp / "slurm/tasks/carl.json", "{\"status\": 3}");
  EXPECT_THROW(read_task_record(tmp.path(), "carl"), IOError);
}

}  // namespace
}  // namespace bodyshape
