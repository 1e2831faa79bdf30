// `bodyshape measure`: height and chest, waist, hip circumferences of a body (DESIGN §10).
#include <iostream>
#include <nlohmann/json.hpp>

#include "bodyshape/core/error.h"
#include "bodyshape/io/assets.h"
#include "bodyshape/io/mesh_io.h"
#include "bodyshape/measure/measurements.h"
#include "bodyshape/synth/subject.h"
#include "bodyshape/synth/unpose_makehuman.h"
#include "commands.h"

namespace bodyshape::cli {
namespace {

const CommandRegistrar kMeasure(500, [](CLI::App& app) {
  struct Args {
    std::string mesh, assets, landmarks, topology = "template";
    bool unpose = false;
  };
  auto a = std::make_shared<Args>();
  auto* cmd = app.add_subcommand(
      "measure", "Height and chest, waist and hip circumferences (metres) of a body, as JSON");
  cmd->add_option("mesh", a->mesh,
                  "Body mesh (PLY/OBJ): in the template topology (hm08 body, 13380 vertices), or "
                  "any mesh of a person standing in the standard posture with --topology scan")
      ->required()
      ->check(CLI::ExistingFile);
  cmd->add_option("--topology", a->topology,
                  "template: the mesh is in the template topology (torso faces and level "
                  "vertices of DESIGN §10); scan: any topology (levels from --landmarks or "
                  "fractions of the height, torso contours picked from the sections; "
                  "docs/MEASUREMENTS.md)")
      ->check(CLI::IsMember({"template", "scan"}))
      ->capture_default_str();
  cmd->add_option("--landmarks", a->landmarks,
                  "With --topology scan: landmark file (docs/LANDMARKS.md format; the first "
                  "frame is used); the levels are then placed relative to sternum, navel and "
                  "crotch")
      ->check(CLI::ExistingFile);
  cmd->add_flag("--unpose", a->unpose,
                "Template topology: the body is posed; bring it to the standard posture first "
                "(MakeHuman rig and shape space fitted to the body, docs/MEASUREMENTS.md)");
  cmd->add_option("--assets", a->assets, "MakeHuman assets folder (default: search)");
  cmd->callback([a] {
    if (a->topology == "template" && !a->landmarks.empty())
      throw InvalidInput("measure: --landmarks is for --topology scan");
    if (a->topology == "scan" && a->unpose)
      throw InvalidInput(
          "measure: --unpose needs the template topology (a scan is measured as "
          "standing in the standard posture)");
    const Mesh m = read_mesh(a->mesh);
    AssetsOptions ao;
    ao.dir = a->assets;
    const BodyFactory factory(assets_dir(ao));
    // The template supplies the topology, the torso (dominant bone) and the measurement levels.
    const RiggedTemplate t = subject_template(factory, make_subject(factory, ShapeParameters{}));
    if (a->topology == "scan") {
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
    if (m.V.rows() != t.V.rows() || m.F.rows() != t.F.rows() || m.F != t.F) {
      throw IOError(a->mesh, "not in the template topology (" + std::to_string(m.V.rows()) +
                                 " vertices, " + std::to_string(m.F.rows()) +
                                 " faces; the hm08 body has " + std::to_string(t.V.rows()) +
                                 " and " + std::to_string(t.F.rows()) +
                                 "); use --topology scan for other meshes");
    }
    Vertices V = m.V;
    std::string how = "measured as given (standard posture assumed)";
    if (a->unpose) {
      UnposeResult u = unpose(V, make_makehuman_unpose_model(factory));
      V = std::move(u.V);
      how = u.summary;
    }
    const MeasurementTemplate mt = make_measurement_template(t.F, t.weights, hm08_landmarks());
    const Measurements r = measure_standard_posture(V, mt);
    const nlohmann::json j = {{"file", a->mesh},    {"units", "m"},     {"topology", "template"},
                              {"height", r.height}, {"chest", r.chest}, {"waist", r.waist},
                              {"hip", r.hip},       {"method", how}};
    std::cout << j.dump(2) << "\n";
  });
});

}  // namespace
}  // namespace bodyshape::cli
