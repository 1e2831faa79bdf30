// `bodyshape measure`: height and chest, waist, hip circumferences of a body (DESIGN §10).
#include <iostream>
#include <nlohmann/json.hpp>

#include "bodyshape/core/error.h"
#include "bodyshape/io/assets.h"
#include "bodyshape/io/mesh_io.h"
#include "bodyshape/measure/measurements.h"
#include "bodyshape/synth/subject.h"
#include "commands.h"

namespace bodyshape::cli {
namespace {

const CommandRegistrar kMeasure(500, [](CLI::App& app) {
  struct Args {
    std::string mesh, assets, topology = "template";
    bool unpose = false;
  };
  auto a = std::make_shared<Args>();
  auto* cmd = app.add_subcommand(
      "measure", "Height and chest, waist and hip circumferences (metres) of a body, as JSON");
  cmd->add_option("mesh", a->mesh,
                  "Body mesh (PLY/OBJ) in the template topology (hm08 body, 13380 vertices)")
      ->required()
      ->check(CLI::ExistingFile);
  cmd->add_option("--topology", a->topology,
                  "template: the mesh is in the template topology (the only one supported so far)")
      ->capture_default_str();
  cmd->add_flag("--unpose", a->unpose,
                "The body is posed: bring it to the standard posture first (17-bone skinning; "
                "exact for bodies posed with it, approximate for others)");
  cmd->add_option("--assets", a->assets, "MakeHuman assets folder (default: search)");
  cmd->callback([a] {
    if (a->topology != "template") {
      throw InvalidInput("measure: --topology " + a->topology +
                         " is not supported yet; give a body in the template topology");
    }
    const Mesh m = read_mesh(a->mesh);
    AssetsOptions ao;
    ao.dir = a->assets;
    const BodyFactory factory(assets_dir(ao));
    // The template supplies the topology, the torso (dominant bone) and the measurement levels.
    const RiggedTemplate t = subject_template(factory, make_subject(factory, ShapeParameters{}));
    if (m.V.rows() != t.V.rows() || m.F.rows() != t.F.rows() || m.F != t.F) {
      throw IOError(a->mesh, "not in the template topology (" + std::to_string(m.V.rows()) +
                                 " vertices, " + std::to_string(m.F.rows()) +
                                 " faces; the hm08 body has " + std::to_string(t.V.rows()) +
                                 " and " + std::to_string(t.F.rows()) + ")");
    }
    Vertices V = m.V;
    std::string how = "measured as given (standard posture assumed)";
    if (a->unpose) {
      UnposeResult u = unpose(V, t);
      V = std::move(u.V);
      how = u.summary;
    }
    const MeasurementTemplate mt = make_measurement_template(t.F, t.weights, hm08_landmarks());
    const Measurements r = measure_standard_posture(V, mt);
    const nlohmann::json j = {{"file", a->mesh},  {"units", "m"},     {"height", r.height},
                              {"chest", r.chest}, {"waist", r.waist}, {"hip", r.hip},
                              {"method", how}};
    std::cout << j.dump(2) << "\n";
  });
});

}  // namespace
}  // namespace bodyshape::cli
