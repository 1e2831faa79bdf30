// `bodyshape measure`: height and chest, waist, hip circumferences of a body (DESIGN §10).
// A body in a template topology is measured with that topology's measurement template: the one
// a model file stores (--model, any topology a model can have), or the one the MakeHuman assets
// define for --resolution (the hm08 body or a proxy). Any other mesh is measured as a scan.
#include <iostream>
#include <nlohmann/json.hpp>
#include <optional>

#include "bodyshape/core/error.h"
#include "bodyshape/fit/unpose.h"
#include "bodyshape/io/assets.h"
#include "bodyshape/io/mesh_io.h"
#include "bodyshape/measure/measurements.h"
#include "bodyshape/model/model.h"
#include "bodyshape/model/sscape_model.h"
#include "bodyshape/synth/subject.h"
#include "bodyshape/synth/unpose_makehuman.h"
#include "bodyshape/train/train.h"
#include "commands.h"

namespace bodyshape::cli {
namespace {

// The template a body in a template topology is measured with.
struct MeasureTemplate {
  std::string topology;  // "full", "proxy:NAME"
  std::string source;    // where it came from: the model file or the assets
  Eigen::Index num_vertices = 0;
  RiggedTemplate rig;  // for --unpose by the 17-bone skinning (empty if not needed)
  MeasurementTemplate measurement;
};

MeasureTemplate model_template(const std::string& file) {
  MeasureTemplate t;
  t.source = "model " + file;
  if (model_file_format(file) == kSscapeModelFormatName) {
    SscapeModelFile m = read_sscape_model(file);
    t.topology = m.topology;
    t.num_vertices = m.num_vertices();
    t.rig = std::move(m.sscape.rigged);
    t.measurement = std::move(m.measurement);
  } else {
    Model m = read_model(file);
    t.topology = m.topology;
    t.num_vertices = m.num_vertices();
    t.rig = std::move(m.rigged);
    t.measurement = std::move(m.measurement);
  }
  return t;
}

MeasureTemplate assets_template(const BodyFactory& factory, const std::string& resolution,
                                bool rig) {
  MeasureTemplate t;
  t.topology = resolution;
  t.source = "MakeHuman assets";
  const TopologyData d = topology_data(factory, resolution);
  t.num_vertices = d.weights.rows();
  t.measurement = measurement_template(d);
  if (rig) t.rig = subject_template(factory, make_subject(factory, ShapeParameters{}), resolution);
  return t;
}

const CommandRegistrar kMeasure(500, [](CLI::App& app) {
  struct Args {
    std::string mesh, assets, landmarks, model, topology = "template", resolution = "full";
    bool unpose = false;
  };
  auto a = std::make_shared<Args>();
  auto* cmd = app.add_subcommand(
      "measure", "Height and chest, waist and hip circumferences (metres) of a body, as JSON");
  cmd->add_option("mesh", a->mesh,
                  "Body mesh (PLY/OBJ): in a template topology (the hm08 body, a proxy, or that "
                  "of --model), or any mesh of a person standing in the standard posture with "
                  "--topology scan")
      ->required()
      ->check(CLI::ExistingFile);
  cmd->add_option("--topology", a->topology,
                  "template: the mesh is in a template topology (torso faces and level "
                  "vertices of DESIGN §10); scan: any topology (levels from --landmarks or "
                  "fractions of the height, torso contours picked from the sections; "
                  "docs/MEASUREMENTS.md)")
      ->check(CLI::IsMember({"template", "scan"}))
      ->capture_default_str();
  auto* model = cmd->add_option("--model", a->model,
                                "Template topology: measure with the measurement template this "
                                "model file stores (either --method); the mesh must be in the "
                                "model's topology, e.g. a body written by `bodyshape fit`")
                    ->check(CLI::ExistingFile);
  cmd->add_option("--resolution", a->resolution,
                  "Template topology without --model: full (hm08 body, 13380 vertices) or "
                  "proxy:NAME (e.g. proxy:female1605), as `synth` and `train` name them")
      ->capture_default_str()
      ->excludes(model);
  cmd->add_option("--landmarks", a->landmarks,
                  "With --topology scan: landmark file (docs/LANDMARKS.md format; the first "
                  "frame is used); the levels are then placed relative to sternum, navel and "
                  "crotch")
      ->check(CLI::ExistingFile);
  cmd->add_flag("--unpose", a->unpose,
                "Template topology: the body is posed; bring it to the standard posture first "
                "(the hm08 body: MakeHuman rig and shape space fitted to the body; other "
                "topologies: the template's 17-bone skinning; docs/MEASUREMENTS.md)");
  cmd->add_option("--assets", a->assets, "MakeHuman assets folder (default: search)");
  cmd->callback([a] {
    if (a->topology == "scan" && !a->model.empty())
      throw InvalidInput("measure: --model is for --topology template");
    if (a->topology == "template" && !a->landmarks.empty())
      throw InvalidInput("measure: --landmarks is for --topology scan");
    if (a->topology == "scan" && a->unpose)
      throw InvalidInput(
          "measure: --unpose needs a template topology (a scan is measured as "
          "standing in the standard posture)");
    if (a->resolution != "full" && a->resolution.rfind("proxy:", 0) != 0)
      throw InvalidInput("measure: --resolution must be full or proxy:NAME, not \"" +
                         a->resolution + "\"");
    const Mesh m = read_mesh(a->mesh);
    std::optional<BodyFactory> factory;
    const auto assets = [&]() -> const BodyFactory& {
      if (!factory) {
        AssetsOptions ao;
        ao.dir = a->assets;
        factory.emplace(assets_dir(ao));
      }
      return *factory;
    };
    if (a->topology == "scan") {
      // The hm08 template supplies the measurement levels as fractions of the body.
      const RiggedTemplate t =
          subject_template(assets(), make_subject(assets(), ShapeParameters{}));
      std::vector<LandmarkPositions> lm;
      if (!a->landmarks.empty()) lm = read_landmarks(a->landmarks);
      const ScanLevels levels = scan_levels_from_template(t.V, hm08_landmarks());
      ScanMeasureResult r;
      try {
        r = measure_scan(m, levels, lm.empty() ? nullptr : &lm.front());
      } catch (const InvalidInput& e) {
        throw IOError(a->mesh, e.what());
      }
      const nlohmann::json j = {{"file", a->mesh},
                                {"units", "m"},
                                {"topology", "scan"},
                                {"height", r.m.height},
                                {"chest", r.m.chest},
                                {"waist", r.m.waist},
                                {"hip", r.m.hip},
                                {"levels",
                                 {{"from", r.levels},
                                  {"chest_y", r.chest_y},
                                  {"waist_y", r.waist_y},
                                  {"hip_y", r.hip_y}}},
                                {"method", "horizontal sections of the mesh; torso contours (" +
                                               r.summary() + "); convex hull perimeters"}};
      std::cout << j.dump(2) << "\n";
      return;
    }
    // The hm08 body is un-posed with the MakeHuman rig, every other topology by its template.
    const bool makehuman_unpose = a->unpose && a->model.empty() && a->resolution == "full";
    const MeasureTemplate t =
        a->model.empty() ? assets_template(assets(), a->resolution, a->unpose && !makehuman_unpose)
                         : model_template(a->model);
    const Faces& F = t.measurement.faces;
    if (m.V.rows() != t.num_vertices || m.F.rows() != F.rows() || m.F != F) {
      throw IOError(a->mesh, "not in the template topology " + t.topology + " of the " + t.source +
                                 " (" + std::to_string(m.V.rows()) + " vertices, " +
                                 std::to_string(m.F.rows()) + " faces; it has " +
                                 std::to_string(t.num_vertices) + " and " +
                                 std::to_string(F.rows()) +
                                 "); give the body's --model or --resolution, or use "
                                 "--topology scan for other meshes");
    }
    Vertices V = m.V;
    std::string how = "measured as given (standard posture assumed)";
    if (a->unpose) {
      UnposeResult u =
          makehuman_unpose ? unpose(V, make_makehuman_unpose_model(assets())) : unpose(V, t.rig);
      V = std::move(u.V);
      how = u.summary;
    }
    const Measurements r = measure_standard_posture(V, t.measurement);
    const nlohmann::json j = {
        {"file", a->mesh},        {"units", "m"},       {"topology", "template"},
        {"template", t.topology}, {"height", r.height}, {"chest", r.chest},
        {"waist", r.waist},       {"hip", r.hip},       {"method", how}};
    std::cout << j.dump(2) << "\n";
  });
});

}  // namespace
}  // namespace bodyshape::cli
