// `bodyshape batch` as a user meets it (docs/BATCH.md): every fit of a manifest lands in OUT/ID
// as `bodyshape fit` writes it and is summarised from its result.json; bad lines are reported by
// line and the rest runs; a re-run skips the finished fits and resumes an interrupted one. With
// --slurm it writes a job array whose tasks (run here by bash, as Slurm would) and summary job
// fill the same folders and summaries.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "bodyshape/io/atomic_file.h"
#include "bodyshape/landmarks/landmarks.h"
#include "bodyshape/model/model.h"
#include "bodyshape/model/sscape_model.h"
#include "bodyshape/synth/scan_set.h"
#include "fit/model_fixtures.h"
#include "test_util.h"

namespace bodyshape {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using testing::proxy_test_model;
using testing::run_cli;
using testing::run_shell;
using testing::TempDir;

bool mentions(const std::string& text, const std::string& word) {
  return text.find(word) != std::string::npos;
}

// A held-out subject in two postures, scanned coarsely (20 mm voxels: these tests are about the
// command, not the accuracy), under TMP/subject; the model as TMP/model.npz and the first scan's
// landmarks alone as TMP/first.json. Manifests in TMP name them relative to TMP.
ScanSetFiles make_inputs(const TempDir& tmp) {
  ScanSetOptions o;
  o.scanner.voxel_size = 0.02;
  o.out = tmp / "subject";
  o.seed = 917;
  o.resolution = proxy_test_model().topology;
  generate_scan_set(testing::test_factory(), 2, o);
  write_model(proxy_test_model(), tmp / "model.npz");
  const ScanSetFiles set = read_scan_set(o.out);
  write_landmarks(tmp / "first.json", {set.landmarks[0]});
  return set;
}

// The rows of a CSV file (RFC 4180 quoting), each as column name -> cell.
std::vector<std::map<std::string, std::string>> read_csv(const fs::path& file) {
  const std::string text = read_text_file(file);
  std::vector<std::vector<std::string>> records(1, std::vector<std::string>(1));
  bool quoted = false;
  for (size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if (quoted && c == '"' && i + 1 < text.size() && text[i + 1] == '"') {
      records.back().back() += '"';
      ++i;
    } else if (c == '"') {
      quoted = !quoted;
    } else if (!quoted && c == ',') {
      records.back().emplace_back();
    } else if (!quoted && c == '\n') {
      if (i + 1 < text.size()) records.emplace_back(1);
    } else {
      records.back().back() += c;
    }
  }
  std::vector<std::map<std::string, std::string>> rows;
  for (size_t r = 1; r < records.size(); ++r) {
    EXPECT_EQ(records[r].size(), records[0].size()) << file << " row " << r;
    std::map<std::string, std::string> row;
    for (size_t c = 0; c < records[0].size() && c < records[r].size(); ++c)
      row[records[0][c]] = records[r][c];
    rows.push_back(row);
  }
  return rows;
}

// The summary's row for `id` in both files agrees with OUT/ID/result.json: the measurements,
// the raised quality flags, the status.
void expect_summary_matches_result(const fs::path& out, const std::string& id,
                                   const std::string& status) {
  SCOPED_TRACE(id);
  const json result = json::parse(read_text_file(out / id / "result.json"));
  std::string raised;
  for (const auto& [name, flag] : result["quality"]["flags"].items())
    if (flag.get<bool>()) raised += (raised.empty() ? "" : ";") + name;

  const json summary = json::parse(read_text_file(out / "summary.json"));
  EXPECT_EQ(summary.value("format", ""), "bodyshape-batch-summary");
  const auto fit = std::find_if(summary["fits"].begin(), summary["fits"].end(),
                                [&](const json& f) { return f["id"] == id; });
  ASSERT_NE(fit, summary["fits"].end());
  EXPECT_EQ((*fit)["status"], status);
  EXPECT_TRUE((*fit)["error"].is_null());
  std::string json_raised;
  for (const json& f : (*fit)["quality_flags"])
    json_raised += (json_raised.empty() ? "" : ";") + f.get<std::string>();
  EXPECT_EQ(json_raised, raised);
  EXPECT_GE((*fit)["seconds"].get<double>(), 0);

  const auto rows = read_csv(out / "summary.csv");
  const auto row =
      std::find_if(rows.begin(), rows.end(), [&](const auto& r) { return r.at("id") == id; });
  ASSERT_NE(row, rows.end());
  EXPECT_EQ(row->at("status"), status);
  EXPECT_EQ(row->at("error"), "");
  EXPECT_EQ(row->at("quality_flags"), raised);
  for (const char* m : {"height", "chest", "waist", "hip"}) {
    const double truth = result["measurements"][m].get<double>();
    EXPECT_DOUBLE_EQ((*fit)[m].get<double>(), truth) << m;
    EXPECT_DOUBLE_EQ(std::stod(row->at(m)), truth) << m;
  }
}

TEST(BatchCli, RunsEveryFitOfACsvManifestAsFitWouldAndSummarisesThem) {
  const TempDir tmp;
  const ScanSetFiles set = make_inputs(tmp);
  // A glob, a single scan with options, an explicit list with weights (quoted: it holds a comma)
  // and a smoothing.
  std::ofstream(tmp / "fits.csv")
      << "id,mode,scans,landmarks,model,clothing,weights,scan_smoothing\n"
         "both,postures,subject/scans/*.ply,subject/truth/landmarks.json,model.npz,,,\n"
         "first,postures,subject/scans/000.ply,first.json,model.npz,minimal,,\n"
         "listed, postures ,subject/scans/000.ply;subject/scans/001.ply,"
         "subject/truth/landmarks.json,model.npz,,\"1,3\",2\n";
  const fs::path out = tmp / "out";
  std::string text;
  ASSERT_EQ(run_cli("batch " + (tmp / "fits.csv").string() + " --out " + out.string(), &text), 0)
      << text;
  for (const std::string id : {"both", "first", "listed"}) {
    EXPECT_TRUE(mentions(text, "] " + id + ": done")) << text;
    expect_summary_matches_result(out, id, "done");
  }
  EXPECT_EQ(read_csv(out / "summary.csv").size(), 3u);
  const json summary = json::parse(read_text_file(out / "summary.json"));
  EXPECT_EQ(summary["counts"]["done"], 3);
  EXPECT_EQ(summary["counts"]["failed"], 0);

  // The options reached the fits: the glob's scans in name order, the clothing.
  const auto result = [&](const std::string& id) {
    return json::parse(read_text_file(out / id / "result.json"));
  };
  ASSERT_EQ(result("both")["frames"].size(), 2u);
  for (int i = 0; i < 2; ++i)
    EXPECT_EQ(fs::path(result("both")["frames"][i]["scan"].get<std::string>()),
              fs::absolute(set.scans[size_t(i)]).lexically_normal());
  EXPECT_EQ(result("first").value("clothing", ""), "minimal");
  EXPECT_EQ(result("listed")["frames"].size(), 2u);

  // `bodyshape fit` with the same inputs writes the same folder: the same files and the same
  // result, but for the times.
  const std::string scan0 = fs::absolute(set.scans[0]).lexically_normal().string();
  ASSERT_EQ(
      run_cli("fit --mode postures --clothing minimal --model " +
                  fs::absolute(tmp / "model.npz").lexically_normal().string() + " --landmarks " +
                  fs::absolute(tmp / "first.json").lexically_normal().string() + " --out " +
                  (tmp / "direct").string() + " " + scan0,
              &text),
      0)
      << text;
  const auto files = [](const fs::path& dir) {
    std::vector<std::string> names;
    for (const auto& e : fs::recursive_directory_iterator(dir))
      names.push_back(fs::relative(e.path(), dir).string());
    std::sort(names.begin(), names.end());
    return names;
  };
  EXPECT_EQ(files(out / "first"), files(tmp / "direct"));
  const json direct = json::parse(read_text_file(tmp / "direct/result.json"));
  EXPECT_EQ(direct["frames"][0]["scan"], result("first")["frames"][0]["scan"]);
  EXPECT_EQ(direct["model"], result("first")["model"]);
  for (const char* m : {"height", "chest", "waist", "hip"})
    EXPECT_NEAR(direct["measurements"][m].get<double>(),
                result("first")["measurements"][m].get<double>(), 1e-6)
        << m;
}

TEST(BatchCli, BadLinesAreReportedByLineAndTheOtherFitsRun) {
  const TempDir tmp;
  make_inputs(tmp);
  const std::string fit = "postures,subject/scans/000.ply,first.json,model.npz";
  // Line 3: a scan that does not exist; 4: an unknown column used; 5: a duplicate id; 6: a bad
  // mode. The unknown column is empty on the other lines, which run.
  std::ofstream(tmp / "fits.csv")
      << "id,mode,scans,landmarks,model,presett\n"
      << "good," << fit << ",\n"
      << "missing,postures,subject/scans/007.ply,first.json,model.npz,\n"
      << "typo," << fit << ",paper\n"
      << "good," << fit << ",\n"
      << "sitting,sitting,subject/scans/000.ply,first.json,model.npz\n";
  const fs::path out = tmp / "out";
  std::string text;
  EXPECT_EQ(run_cli("batch " + (tmp / "fits.csv").string() + " --out " + out.string(), &text), 1)
      << text;
  const std::string csv = (tmp / "fits.csv").string();
  EXPECT_TRUE(mentions(text, csv + ":3: scans: ")) << text;
  EXPECT_TRUE(mentions(text, "007.ply: no such file")) << text;
  EXPECT_TRUE(mentions(text, csv + ":4: unknown column 'presett'")) << text;
  EXPECT_TRUE(mentions(text, csv + ":5: id: 'good' is already used at " + csv + ":2")) << text;
  EXPECT_TRUE(mentions(text, csv + ":6: mode: 'sitting'")) << text;
  EXPECT_TRUE(mentions(text, "4 of 5 fits failed")) << text;
  EXPECT_FALSE(mentions(text, "internal error")) << text;
  EXPECT_TRUE(fs::exists(out / "good/result.json"));
  for (const char* id : {"missing", "typo", "sitting"}) EXPECT_FALSE(fs::exists(out / id)) << id;
  expect_summary_matches_result(out, "good", "done");
  const auto rows = read_csv(out / "summary.csv");
  ASSERT_EQ(rows.size(), 5u);
  for (size_t r = 0; r < rows.size(); ++r) {
    EXPECT_EQ(rows[r].at("line"), std::to_string(r + 2));
    EXPECT_EQ(rows[r].at("status"), r == 0 ? "done" : "failed") << r;
    if (r > 0) EXPECT_TRUE(mentions(rows[r].at("error"), ":" + std::to_string(r + 2) + ": "));
    if (r > 0) EXPECT_EQ(rows[r].at("height"), "");
  }

  // JSON: entries by their array index; an unknown field, a glob matching nothing, a value out
  // of range, an entry that is not an object.
  std::ofstream(tmp / "fits.json") << R"([
    {"id": "a", "mode": "postures", "scans": ["subject/scans/000.ply"], "landmarks": "first.json",
     "model": "model.npz", "scan_smoothing": 2, "no_shape": false},
    {"id": "b", "mode": "postures", "scans": "subject/scans/000.ply", "landmarks": "first.json",
     "model": "model.npz", "smoothing": 3},
    {"id": "c", "mode": "postures", "scans": "subject/scans/*.obj", "landmarks": "first.json",
     "model": "model.npz"},
    {"id": "d", "mode": "postures", "scans": "subject/scans/000.ply", "landmarks": "first.json",
     "model": "model.npz", "max_landmark_distance": 5},
    "e"])";
  const fs::path out2 = tmp / "out2";
  EXPECT_EQ(run_cli("batch " + (tmp / "fits.json").string() + " --out " + out2.string(), &text), 1);
  const std::string js = (tmp / "fits.json").string();
  EXPECT_TRUE(mentions(text, js + "[1]: unknown field 'smoothing'")) << text;
  EXPECT_TRUE(mentions(text, js + "[2]: scans: no file matches")) << text;
  EXPECT_TRUE(mentions(text, js + "[3]: max_landmark_distance")) << text;
  EXPECT_TRUE(mentions(text, js + "[4]: not a JSON object")) << text;
  expect_summary_matches_result(out2, "a", "done");
  EXPECT_EQ(json::parse(read_text_file(out2 / "summary.json"))["counts"]["failed"], 4);
}

TEST(BatchCli, OptionsAndUnreadableManifestsAreClearErrors) {
  const TempDir tmp;
  std::string text;
  EXPECT_NE(
      run_cli("batch " + (tmp / "none.csv").string() + " --out " + (tmp / "o").string(), &text), 0);
  EXPECT_TRUE(mentions(text, "none.csv")) << text;
  std::ofstream(tmp / "fits.csv") << "id,mode,scans,landmarks\n";
  EXPECT_NE(run_cli("batch " + (tmp / "fits.csv").string(), &text), 0);
  EXPECT_TRUE(mentions(text, "--out")) << text;
  // A header without a required column: line 1, the column named; nothing is run or written.
  EXPECT_EQ(
      run_cli("batch " + (tmp / "fits.csv").string() + " --out " + (tmp / "o").string(), &text), 1);
  EXPECT_TRUE(mentions(text, "fits.csv:1: the header has no column 'model'")) << text;
  std::ofstream(tmp / "bad.json") << "[{\"id\": ";
  EXPECT_EQ(
      run_cli("batch " + (tmp / "bad.json").string() + " --out " + (tmp / "o").string(), &text), 1);
  EXPECT_TRUE(mentions(text, "bad.json: not valid JSON")) << text;
  std::ofstream(tmp / "quote.csv") << "id,mode,scans,landmarks,model\n\"a,postures,x,y,z\n";
  EXPECT_EQ(
      run_cli("batch " + (tmp / "quote.csv").string() + " --out " + (tmp / "o").string(), &text),
      1);
  EXPECT_TRUE(mentions(text, "quote.csv:2: a quoted field is not closed")) << text;
  EXPECT_FALSE(fs::exists(tmp / "o"));
  // --out is a file.
  std::ofstream(tmp / "file") << "x";
  std::ofstream(tmp / "empty.csv") << "id,mode,scans,landmarks,model\n";
  EXPECT_EQ(
      run_cli("batch " + (tmp / "empty.csv").string() + " --out " + (tmp / "file").string(), &text),
      1);
  EXPECT_TRUE(mentions(text, (tmp / "file").string() + ": exists and is not a folder")) << text;
  // The help names every option and every manifest field.
  ASSERT_EQ(run_cli("batch --help", &text), 0);
  for (const char* word : {"--out", "manifest", "id", "mode", "scans", "landmarks", "model",
                           "method", "preset", "clothing", "weights", "scan_smoothing",
                           "max_landmark_distance", "no_shape", "summary.csv", "Exit status"})
    EXPECT_TRUE(mentions(text, word)) << word << "\n" << text;
}

// The S-SCAPE baseline keeps no per-frame state: its interrupted fit starts again.
TEST(BatchCli, ReRunSkipsFinishedFitsAndResumesAnInterruptedOne) {
  const TempDir tmp;
  make_inputs(tmp);
  write_sscape_model(testing::proxy_test_sscape_model(), tmp / "sscape.npz");
  std::ofstream(tmp / "fits.json") << R"([
    {"id": "one", "mode": "postures", "scans": "subject/scans/000.ply", "landmarks": "first.json",
     "model": "model.npz"},
    {"id": "two", "mode": "postures", "scans": "subject/scans/*.ply",
     "landmarks": "subject/truth/landmarks.json", "model": "model.npz", "weights": [1, 2]},
    {"id": "ss", "mode": "postures", "scans": "subject/scans/000.ply", "landmarks": "first.json",
     "model": "sscape.npz", "method": "sscape"}])";
  const fs::path out = tmp / "out";
  const std::string args = "batch " + (tmp / "fits.json").string() + " --out " + out.string();
  std::string text;
  ASSERT_EQ(run_cli(args, &text), 0) << text;
  ASSERT_TRUE(fs::exists(out / "two/state/000.json"));

  // Timestamps set far in the past: any rewrite would change them.
  const auto old = fs::last_write_time(out / "one/result.json") - std::chrono::hours(24);
  const fs::path kept[] = {out / "one/result.json", out / "two/state/000.json",
                           out / "two/state/000.ply"};
  for (const fs::path& p : kept) fs::last_write_time(p, old);
  // "two" interrupted after its first frame: its result and its second frame's state gone.
  fs::remove(out / "two/result.json");
  fs::remove(out / "two/state/001.json");
  fs::remove(out / "two/state/001.ply");
  fs::remove(out / "ss/result.json");

  ASSERT_EQ(run_cli(args, &text), 0) << text;
  EXPECT_TRUE(mentions(text, "] one: finished before, skipped")) << text;
  EXPECT_TRUE(mentions(text, "] two: resuming, 1 of 2 scans")) << text;
  EXPECT_TRUE(mentions(text, "resumed frame 0")) << text;
  for (const fs::path& p : kept) EXPECT_EQ(fs::last_write_time(p), old) << p;
  EXPECT_TRUE(fs::exists(out / "two/state/001.json"));
  expect_summary_matches_result(out, "one", "skipped-finished");
  expect_summary_matches_result(out, "two", "done");
  EXPECT_TRUE(mentions(text, "] ss: fitting 1 scan (postures, method sscape)")) << text;
  EXPECT_TRUE(fs::exists(out / "ss/result.json"));
  const json ss = json::parse(read_text_file(out / "summary.json"))["fits"][2];
  EXPECT_EQ(ss["status"], "done");
  EXPECT_TRUE(ss["quality_flags"].is_null());  // the baseline has no quality section
  EXPECT_DOUBLE_EQ(
      ss["height"].get<double>(),
      json::parse(read_text_file(out / "ss/result.json"))["measurements"]["height"].get<double>());

  // A third run has nothing to do, and with --quiet says only the summary.
  ASSERT_EQ(run_cli("--quiet " + args, &text), 0) << text;
  EXPECT_FALSE(mentions(text, "batch: [")) << text;
  EXPECT_TRUE(mentions(text, "3 finished before (skipped), 0 failed")) << text;
  expect_summary_matches_result(out, "one", "skipped-finished");
  expect_summary_matches_result(out, "two", "skipped-finished");
  for (const fs::path& p : kept) EXPECT_EQ(fs::last_write_time(p), old) << p;
}

std::string quoted(const fs::path& p) {
  return "'" + p.string() + "'";
}

// The tasks of the array run here one after another, as Slurm would run them, and then the
// summary job: the same fit folders and summaries as a plain batch.
TEST(BatchCli, SlurmArrayTasksAndSummaryJobFitTheEntriesLeftAndSummariseThem) {
  const TempDir tmp;
  make_inputs(tmp);
  // A manifest and an output folder with spaces in their paths.
  fs::create_directories(tmp / "my fits");
  const fs::path manifest = tmp / "my fits/fits.csv";
  std::ofstream(manifest)
      << "id,mode,scans,landmarks,model\n"
         "first,postures,../subject/scans/000.ply,../first.json,../model.npz\n"
         "missing,postures,../subject/scans/007.ply,../first.json,../model.npz\n"
         "both,postures,../subject/scans/*.ply,../subject/truth/landmarks.json,../model.npz\n"
         "logs,postures,../subject/scans/000.ply,../first.json,../model.npz\n";
  const fs::path out = tmp / "slurm out";
  const std::string args = "batch " + quoted(manifest) + " --out " + quoted(out) + " --slurm";
  std::string text;
  ASSERT_EQ(run_cli(args + " --slurm-concurrency 1", &text), 0) << text;
  // Bad entries are reported as the batch reports them, and left out of the array.
  EXPECT_TRUE(mentions(text, manifest.string() + ":3: scans: ")) << text;
  EXPECT_TRUE(mentions(text, manifest.string() + ":5: id: 'logs' is the folder of the Slurm logs"))
      << text;
  EXPECT_TRUE(mentions(text, "2 fits in a Slurm job array (--array=0,2%1)")) << text;
  EXPECT_TRUE(mentions(text, "submit with:\n  sh " + quoted(out / "slurm/submit.sh"))) << text;
  EXPECT_FALSE(fs::exists(out / "summary.csv"));
  const std::string array = read_text_file(out / "slurm/array.sbatch");
  EXPECT_TRUE(mentions(array, "#SBATCH --array=0,2%1\n")) << array;
  EXPECT_TRUE(mentions(array, "#SBATCH --output=\"" + (out / "logs").string() + "/fit-%A_%a.out\""))
      << array;
  EXPECT_TRUE(fs::is_directory(out / "logs"));

  // Without Slurm's task id the script refuses to run.
  EXPECT_NE(run_shell("bash " + quoted(out / "slurm/array.sbatch"), &text), 0);
  EXPECT_TRUE(mentions(text, "SLURM_ARRAY_TASK_ID")) << text;
  for (const char* task : {"0", "2"}) {
    ASSERT_EQ(run_shell(std::string("SLURM_ARRAY_TASK_ID=") + task + " bash " +
                            quoted(out / "slurm/array.sbatch"),
                        &text),
              0)
        << text;
    EXPECT_TRUE(mentions(text, ": done in ")) << text;
    EXPECT_FALSE(fs::exists(out / "summary.csv"));  // the tasks write no summary
  }
  EXPECT_TRUE(fs::exists(out / "slurm/tasks/first.json"));
  // The summary job: the bad entries failed, so its exit status is 1.
  EXPECT_EQ(run_shell("bash " + quoted(out / "slurm/summary.sbatch"), &text), 1) << text;
  EXPECT_TRUE(mentions(text, "4 fits: 2 done, 0 finished before (skipped), 2 failed")) << text;
  expect_summary_matches_result(out, "first", "done");
  expect_summary_matches_result(out, "both", "done");
  const auto rows = read_csv(out / "summary.csv");
  ASSERT_EQ(rows.size(), 4u);
  EXPECT_TRUE(mentions(rows[1].at("error"), ":3: scans: ")) << rows[1].at("error");
  EXPECT_EQ(rows[3].at("status"), "failed");
  EXPECT_GT(std::stod(rows[0].at("seconds")), 0);

  // Re-submitting after the array: the finished fits are left out, so there is nothing to
  // submit and the summary is written at once.
  fs::remove(out / "summary.csv");
  EXPECT_EQ(run_cli(args, &text), 1) << text;
  EXPECT_TRUE(mentions(text, "nothing to submit: 2 finished before, 2 bad")) << text;
  expect_summary_matches_result(out, "first", "skipped-finished");
  expect_summary_matches_result(out, "both", "skipped-finished");

  // A task whose fit never ended (cancelled, out of time) fails in the summary, naming the logs.
  fs::remove(out / "first/result.json");
  ASSERT_EQ(run_cli(args, &text), 0) << text;
  EXPECT_TRUE(mentions(text, "1 fits in a Slurm job array (--array=0)")) << text;
  EXPECT_EQ(
      run_cli("batch " + quoted(manifest) + " --out " + quoted(out) + " --summary-only", &text), 1);
  const auto after = read_csv(out / "summary.csv");
  EXPECT_EQ(after[0].at("status"), "failed");
  EXPECT_TRUE(mentions(after[0].at("error"), "not fitted: " + (out / "first/result.json").string()))
      << after[0].at("error");
  EXPECT_EQ(after[2].at("status"), "skipped-finished");
}

// Sets an environment variable for the scope of the object.
class ScopedEnv {
 public:
  ScopedEnv(const char* name, const std::string& value) : name_(name) {
    if (const char* old = std::getenv(name)) old_ = old;
    setenv(name, value.c_str(), 1);
  }
  ~ScopedEnv() {
    if (old_)
      setenv(name_, old_->c_str(), 1);
    else
      unsetenv(name_);
  }

 private:
  const char* name_;
  std::optional<std::string> old_;
};

TEST(BatchCli, SlurmSubmitRunsSbatchFromPathAndRefusesWithoutIt) {
  const TempDir tmp;
  // Empty inputs: the manifest checks only that the files exist, and no fit runs here.
  for (const char* f : {"a.ply", "lm.json", "model.npz"}) std::ofstream(tmp / f) << "";
  std::ofstream(tmp / "fits.csv") << "id,mode,scans,landmarks,model\n"
                                     "a,postures,a.ply,lm.json,model.npz\n"
                                     "b,postures,a.ply,lm.json,model.npz\n";
  const std::string manifest = (tmp / "fits.csv").string();
  // An sbatch stand-in that records its arguments and prints job ids as --parsable does.
  fs::create_directories(tmp / "bin");
  std::ofstream(tmp / "bin/sbatch")
      << "#!/bin/sh\n"
         "echo \"$*\" >>\"$(dirname \"$0\")/calls\"\n"
         "case \"$*\" in *summary*) echo 8;; *) echo '7;cluster';; esac\n";
  fs::permissions(tmp / "bin/sbatch", fs::perms::owner_all);
  std::string text;
  {
    const ScopedEnv path("PATH", (tmp / "bin").string() + ":" + std::getenv("PATH"));
    ASSERT_EQ(run_cli("batch " + manifest + " --out " + (tmp / "out").string() +
                          " --slurm --submit --slurm-option time=00:30:00",
                      &text),
              0)
        << text;
  }
  EXPECT_TRUE(mentions(text, "slurm: array job 7, summary job 8")) << text;
  EXPECT_EQ(read_text_file(tmp / "bin/calls"),
            "--parsable " + (tmp / "out/slurm/array.sbatch").string() +
                "\n--parsable --dependency=afterany:7 " +
                (tmp / "out/slurm/summary.sbatch").string() + "\n");
  EXPECT_TRUE(mentions(read_text_file(tmp / "out/slurm/array.sbatch"), "#SBATCH --time=00:30:00"));

  // No sbatch on PATH: a clear error, and nothing written.
  fs::create_directories(tmp / "empty");
  {
    const ScopedEnv path("PATH", (tmp / "empty").string());
    EXPECT_EQ(
        run_cli("batch " + manifest + " --out " + (tmp / "out2").string() + " --slurm --submit",
                &text),
        1);
  }
  EXPECT_TRUE(mentions(text, "--submit: sbatch is not on PATH (" + (tmp / "empty").string()))
      << text;
  EXPECT_TRUE(mentions(text, "leave --submit out")) << text;
  EXPECT_FALSE(fs::exists(tmp / "out2"));

  // The options' ranges and combinations, each named.
  const std::string base = "batch " + manifest + " --out " + (tmp / "out3").string();
  const std::vector<std::pair<std::string, std::string>> bad = {
      {" --slurm --slurm-concurrency -1", "--slurm-concurrency"},
      {" --slurm --slurm-concurrency 100001", "--slurm-concurrency"},
      {" --slurm --slurm-cpus 0", "--slurm-cpus"},
      {" --slurm --slurm-cpus 1025", "--slurm-cpus"},
      {" --slurm --slurm-option array=1", "--slurm-option"},
      {" --submit", "--slurm"},
      {" --slurm-concurrency 2", "--slurm"},
      {" --only-index -1", "--only-index"},
      {" --only-index 2", "--only-index 2: " + manifest + " has 2 entries (indices 0 to 1)"},
      {" --slurm --summary-only", "--summary-only"},
  };
  for (const auto& [option, named] : bad) {
    EXPECT_NE(run_cli(base + option, &text), 0) << option;
    EXPECT_TRUE(mentions(text, named)) << option << "\n" << text;
    EXPECT_FALSE(mentions(text, "internal error")) << option << "\n" << text;
  }
  ASSERT_EQ(run_cli("batch --help", &text), 0);
  for (const char* word : {"--slurm", "--slurm-concurrency", "--slurm-cpus", "--slurm-option",
                           "--submit", "--only-index", "--summary-only", "INT in [0 - 100000]",
                           "INT in [1 - 1024]", "SLURM_ARRAY_TASK_ID", "OUT/logs/"})
    EXPECT_TRUE(mentions(text, word)) << word << "\n" << text;
}

}  // namespace
}  // namespace bodyshape
