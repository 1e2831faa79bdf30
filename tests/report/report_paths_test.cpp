// The fit page reads only files of its folder (and scans of the folder the scans are resolved
// in): a result.json whose paths lead elsewhere is refused or its scan left unread.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "bodyshape/core/error.h"
#include "bodyshape/fit/fit_io.h"
#include "bodyshape/io/atomic_file.h"
#include "bodyshape/io/mesh_io.h"
#include "bodyshape/mesh/primitives.h"
#include "bodyshape/report/report.h"
#include "test_util.h"

namespace bodyshape {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

// A finished one-frame fit of a box in `root`/fit, its scan in `root`/scans/000.ply.
fs::path write_fit(const fs::path& root) {
  const Mesh body = box({-0.2, 0, -0.12}, {0.2, 1.7, 0.12}, 2);
  write_ply(root / "scans/000.ply", body);
  FitRun run;
  FrameFit f;
  f.ok = true;
  f.posture = identity_posture();
  f.body = f.fitted = body.V;
  run.frames.push_back(f);
  run.shape.z = Eigen::VectorXd::Zero(3);
  run.shape.mean = run.shape.z;
  run.shape.scale = 0.5;
  run.shape.body_standard = body.V;
  FitOutputInfo info;
  info.model = "model.npz";
  info.scans = {"scans/000.ply"};  // as given to `bodyshape fit` run in `root`
  write_fit_result(root / "fit", run, body.F, info);
  return root / "fit";
}

void edit_result(const fs::path& dir, const std::function<void(json&)>& edit) {
  json r = json::parse(read_text_file(dir / "result.json"));
  edit(r);
  write_text_atomic(dir / "result.json", r.dump(1));
}

ReportOptions options(const fs::path& dir, const fs::path& scans) {
  ReportOptions o;
  o.dir = dir;
  o.scans_dir = scans;
  o.render_width = 32;
  o.render_height = 48;
  return o;
}

TEST(ReportPaths, ScansAreReadFromTheirFolderOnly) {
  const testing::TempDir tmp;
  const fs::path dir = write_fit(tmp.path());
  // Relative to the folder `fit` ran in: found, rendered, no warning.
  ReportResult r = write_report(options(dir, tmp.path()));
  EXPECT_TRUE(r.complete()) << r.warnings.front();
  EXPECT_EQ(r.renders, 2);
  // An absolute path elsewhere: not read, and the page says why.
  write_ply(tmp / "elsewhere/000.ply", box({0, 0, 0}, {1, 1, 1}));
  edit_result(dir, [&](json& j) { j["frames"][0]["scan"] = (tmp / "elsewhere/000.ply").string(); });
  r = write_report(options(dir, tmp / "scans"));
  ASSERT_EQ(r.warnings.size(), 1u);
  EXPECT_NE(r.warnings[0].find("lies outside"), std::string::npos) << r.warnings[0];
  EXPECT_NE(r.warnings[0].find("--scans"), std::string::npos) << r.warnings[0];
  // A relative path climbing out of the scans folder: the same.
  edit_result(dir, [&](json& j) { j["frames"][0]["scan"] = "../elsewhere/000.ply"; });
  r = write_report(options(dir, tmp / "scans"));
  ASSERT_EQ(r.warnings.size(), 1u);
  EXPECT_NE(r.warnings[0].find("lies outside"), std::string::npos) << r.warnings[0];
}

TEST(ReportPaths, MeshPathsOutOfTheFitFolderAreRefused) {
  const testing::TempDir tmp;
  const fs::path dir = write_fit(tmp.path());
  write_ply(tmp / "outside.ply", box({0, 0, 0}, {1, 1, 1}));
  for (const std::string bad : {std::string("../outside.ply"), (tmp / "outside.ply").string()}) {
    for (const char* field : {"body_standard", "frame mesh"}) {
      const fs::path d = tmp / ("fit_" + std::to_string(std::hash<std::string>{}(bad + field)));
      fs::copy(dir, d, fs::copy_options::recursive);
      edit_result(d, [&](json& j) {
        if (std::string(field) == "body_standard")
          j["body_standard"] = bad;
        else
          j["frames"][0]["mesh"] = bad;
      });
      try {
        write_report(options(d, tmp.path()));
        ADD_FAILURE() << field << " " << bad << " was followed";
      } catch (const IOError& e) {
        EXPECT_EQ(e.path(), (d / "result.json").string());
        EXPECT_NE(std::string(e.what()).find(bad), std::string::npos) << e.what();
      }
      EXPECT_FALSE(fs::exists(d / "report.html"));
    }
  }
}

}  // namespace
}  // namespace bodyshape
