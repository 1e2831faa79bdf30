// `bodyshape fit` as a user meets it: options honoured or refused by name, mirrored landmarks,
// output folders that are files or held by another run, and result.json against its schema
// (docs/result.schema.json).
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <nlohmann/json.hpp>

#include "bodyshape/fit/scan_index.h"
#include "bodyshape/io/atomic_file.h"
#include "bodyshape/io/mesh_io.h"
#include "bodyshape/io/output_folder.h"
#include "bodyshape/landmarks/landmarks.h"
#include "bodyshape/model/model.h"
#include "bodyshape/synth/scan_set.h"
#include "fit/model_fixtures.h"
#include "json_schema.h"
#include "test_util.h"

namespace bodyshape {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using testing::proxy_test_model;
using testing::run_cli;
using testing::TempDir;

// A held-out subject scanned coarsely (20 mm voxels: these tests are about the command, not
// the accuracy), its model file, and the start of a `fit` command line.
struct FitInputs {
  ScanSetFiles set;
  fs::path model;
  std::string scans;  // the scan files, space separated
  std::string args(const fs::path& landmarks, const fs::path& out) const {
    return "fit --model " + model.string() + " --landmarks " + landmarks.string() + " --out " +
           out.string();
  }
};

FitInputs make_inputs(const TempDir& tmp, int frames, const std::string& motion = "") {
  ScanSetOptions o;
  o.scanner.voxel_size = 0.02;
  o.out = tmp / "scans";
  o.seed = 917;
  o.resolution = proxy_test_model().topology;
  if (motion.empty())
    generate_scan_set(testing::test_factory(), frames, o);
  else
    generate_sequence(testing::test_factory(), parse_motion(motion), frames, o);
  FitInputs in;
  in.set = read_scan_set(o.out);
  in.model = tmp / "model.npz";
  write_model(proxy_test_model(), in.model);
  for (const fs::path& s : in.set.scans) in.scans += " " + s.string();
  return in;
}

bool mentions(const std::string& text, const std::string& word) {
  return text.find(word) != std::string::npos;
}

TEST(FitCliOptions, MaxLandmarkDistanceIsHonouredByTheMainMethodAndBounded) {
  const TempDir tmp;
  const FitInputs in = make_inputs(tmp, 1);
  // The sternum 3 cm out along the scan's normal: refused under a 2 cm limit, naming it and the
  // option, before any output is written.
  LandmarkPositions off = in.set.landmarks[0];
  const Mesh scan = read_mesh(in.set.scans[0]);
  const ScanIndex index(scan);
  off.row(1) += 0.03 * index.N().row(index.nearest(off.row(1).transpose()));
  write_landmarks(tmp / "off.json", {off});
  std::string out;
  const std::string args = in.args(tmp / "off.json", tmp / "fit") + " --mode postures";
  EXPECT_EQ(run_cli(args + " --max-landmark-distance 0.02" + in.scans, &out), 1) << out;
  EXPECT_TRUE(mentions(out, "sternum")) << out;
  EXPECT_TRUE(mentions(out, "--max-landmark-distance")) << out;
  EXPECT_FALSE(fs::exists(tmp / "fit/result.json"));
  // Out of range, not a number, not finite: refused by the parser, naming the option.
  for (const char* bad : {"-1", "0", "0.0001", "2", "nan", "inf", "x"}) {
    EXPECT_NE(run_cli(args + " --max-landmark-distance " + bad + in.scans, &out), 0) << bad;
    EXPECT_TRUE(mentions(out, "--max-landmark-distance")) << bad << ": " << out;
    EXPECT_FALSE(mentions(out, "internal error")) << out;
  }
  for (const char* bad : {"-1", "101", "1000000", "nan"}) {
    EXPECT_NE(run_cli(args + " --scan-smoothing " + bad + in.scans, &out), 0) << bad;
    EXPECT_TRUE(mentions(out, "--scan-smoothing")) << bad << ": " << out;
  }
}

// --clothing: recorded in result.json and in effect (minimal clothing turns E_shape's clothing
// term off, so step 3's energy differs); refused for S-SCAPE, which has no clothing term, and
// outside its two values.
TEST(FitCliOptions, ClothingIsRecordedAndAppliesToTheMainMethodOnly) {
  const TempDir tmp;
  const FitInputs in = make_inputs(tmp, 1);
  const fs::path lm = in.set.dir / "truth/landmarks.json";
  std::string out;
  for (const std::string c : {"dressed", "minimal"}) {
    ASSERT_EQ(run_cli(in.args(lm, tmp / c) + " --mode postures --clothing " + c + in.scans, &out),
              0)
        << out;
    EXPECT_EQ(json::parse(read_text_file(tmp / c / "result.json")).value("clothing", ""), c);
  }
  const auto shape_summary = [&](const std::string& c) {
    return json::parse(read_text_file(tmp / c / "result.json"))["frames"][0]["shape_fit"]["summary"]
        .get<std::string>();
  };
  EXPECT_NE(shape_summary("dressed"), shape_summary("minimal"));
  EXPECT_EQ(run_cli(in.args(lm, tmp / "s") + " --mode postures --method sscape --clothing minimal" +
                        in.scans,
                    &out),
            1);
  EXPECT_TRUE(mentions(out, "--clothing")) << out;
  EXPECT_FALSE(fs::exists(tmp / "s"));
  EXPECT_NE(run_cli(in.args(lm, tmp / "n") + " --mode postures --clothing naked" + in.scans, &out),
            0);
  EXPECT_TRUE(mentions(out, "--clothing")) << out;
}

TEST(FitCliInput, MirroredLandmarksAreRefusedNamingThePairs) {
  const TempDir tmp;
  const FitInputs in = make_inputs(tmp, 1);
  LandmarkPositions swapped = in.set.landmarks[0];
  for (int k = 0; k < kNumLandmarks; ++k) {
    const std::string name(kLandmarkNames[size_t(k)]);
    if (!name.ends_with("_l")) continue;
    const Eigen::RowVector3d left = swapped.row(k);  // its _r follows it
    swapped.row(k) = swapped.row(k + 1);
    swapped.row(k + 1) = left;
  }
  write_landmarks(tmp / "swapped.json", {swapped});
  std::string out;
  EXPECT_EQ(
      run_cli(in.args(tmp / "swapped.json", tmp / "fit") + " --mode postures" + in.scans, &out), 1)
      << out;
  EXPECT_TRUE(mentions(out, "swapped.json")) << out;
  EXPECT_TRUE(mentions(out, "mirrored")) << out;
  EXPECT_TRUE(mentions(out, "acromion")) << out;
  EXPECT_FALSE(fs::exists(tmp / "fit"));  // refused before the output folder is taken
}

TEST(FitCliInput, BadOutputFoldersAndWeightsAreClearErrors) {
  const TempDir tmp;
  const FitInputs in = make_inputs(tmp, 2);
  const fs::path lm = in.set.dir / "truth/landmarks.json";
  std::string out;
  // --out is a file: named, no internal error, the file untouched.
  std::ofstream(tmp / "taken") << "a file";
  EXPECT_EQ(run_cli(in.args(lm, tmp / "taken") + " --mode postures" + in.scans, &out), 1) << out;
  EXPECT_TRUE(mentions(out, (tmp / "taken").string() + ": exists and is not a folder")) << out;
  EXPECT_FALSE(mentions(out, "internal error")) << out;
  EXPECT_EQ(read_text_file(tmp / "taken"), "a file");
  // --out below a file: named.
  EXPECT_EQ(run_cli(in.args(lm, tmp / "taken/sub") + " --mode postures" + in.scans, &out), 1);
  EXPECT_TRUE(mentions(out, (tmp / "taken/sub").string())) << out;
  EXPECT_FALSE(mentions(out, "internal error")) << out;
  // --out held by another run: refused while the lock is held, naming the folder.
  {
    const OutputFolder held(tmp / "held", OutputFolder::Mode::kFresh);
    EXPECT_EQ(run_cli(in.args(lm, tmp / "held") + " --mode postures" + in.scans, &out), 1);
    EXPECT_TRUE(mentions(out, "in use by another bodyshape run")) << out;
    EXPECT_NE(run_cli(in.args(lm, tmp / "held") + " --mode postures --force" + in.scans, &out), 0);
    EXPECT_TRUE(mentions(out, "in use by another bodyshape run")) << out;
  }
  // Weights that are all zero or not numbers: refused before fitting, naming --weights.
  for (const char* w : {"0,0", "1,nan", "1,-1", "1,x"}) {
    EXPECT_EQ(run_cli(in.args(lm, tmp / "w") + " --mode postures --weights " + w + in.scans, &out),
              1)
        << w;
    EXPECT_TRUE(mentions(out, "--weights")) << w << ": " << out;
    EXPECT_FALSE(mentions(out, "mean_of_projections")) << out;
    EXPECT_FALSE(fs::exists(tmp / "w"));
  }
}

// result.json of a real fit validates against docs/result.schema.json, and the validator is a
// real one: damaged copies fail it. Where a Python with jsonschema is at hand, it agrees.
TEST(FitCliOutput, ResultJsonFollowsItsSchema) {
  const TempDir tmp;
  const FitInputs in = make_inputs(tmp, 2, "squat");
  std::string out;
  ASSERT_EQ(run_cli(in.args(in.set.dir / "truth/landmarks.json", tmp / "fit") + in.scans, &out), 0)
      << out;
  const fs::path schema_file = fs::path(BODYSHAPE_SOURCE_DIR) / "docs/result.schema.json";
  const testing::JsonSchema schema(json::parse(read_text_file(schema_file)));
  const json r = json::parse(read_text_file(tmp / "fit/result.json"));
  const std::vector<std::string> errors = schema.errors(r);
  EXPECT_TRUE(errors.empty()) << errors.front();
  EXPECT_EQ(r.value("clothing", ""), "dressed");

  // Every listed output is a file of the folder.
  EXPECT_TRUE(fs::is_regular_file(tmp / "fit" / r["body_standard"].get<std::string>()));
  EXPECT_TRUE(fs::is_regular_file(tmp / "fit" / r["motion"].get<std::string>()));
  for (const json& f : r["frames"])
    EXPECT_TRUE(fs::is_regular_file(tmp / "fit" / f["mesh"].get<std::string>()));
  // Damaged copies are refused: a distance that is not a number (NaN is written as null), an
  // undocumented field, a missing measurement, a mesh path out of the folder, a failed frame
  // without its reason, a landmark missing.
  const std::vector<std::pair<std::string, std::function<void(json&)>>> damages = {
      {"null distance", [](json& d) { d["frames"][0]["mean_distance"] = nullptr; }},
      {"undocumented field", [](json& d) { d["shape"]["undocumented"] = 1; }},
      {"missing hip", [](json& d) { d["measurements"].erase("hip"); }},
      {"mesh outside", [](json& d) { d["frames"][1]["mesh"] = "../elsewhere.ply"; }},
      {"failed without a reason", [](json& d) { d["frames"][0]["status"] = "failed"; }},
      {"no navel", [](json& d) { d["frames"][0]["landmarks"].erase("navel"); }},
  };
  for (const auto& [what, damage] : damages) {
    json d = r;
    damage(d);
    EXPECT_FALSE(schema.errors(d).empty()) << what;
  }

  // The same verdicts from Python's jsonschema, where it is installed.
  if (std::system("python3 -c 'import jsonschema' >/dev/null 2>&1") != 0) return;
  const auto python_valid = [&](const json& value) {
    write_text_atomic(tmp / "value.json", value.dump());
    const std::string cmd =
        "python3 -c 'import json, sys, jsonschema; s = json.load(open(sys.argv[1])); "
        "jsonschema.Draft202012Validator.check_schema(s); "
        "jsonschema.validate(json.load(open(sys.argv[2])), s, "
        "cls=jsonschema.Draft202012Validator)' \"" +
        schema_file.string() + "\" \"" + (tmp / "value.json").string() + "\" >/dev/null 2>&1";
    return std::system(cmd.c_str()) == 0;
  };
  EXPECT_TRUE(python_valid(r));
  for (const auto& [what, damage] : damages) {
    json d = r;
    damage(d);
    EXPECT_FALSE(python_valid(d)) << what;
  }
}

}  // namespace
}  // namespace bodyshape
