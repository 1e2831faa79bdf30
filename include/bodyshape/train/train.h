// Training the whole model from a database: read the meshes, build the rigged template, the
// shape space and the landmark model, in that order, timing every stage.
#pragma once

#include <array>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "bodyshape/geodesic/sampling.h"
#include "bodyshape/landmarks/landmark_model.h"
#include "bodyshape/landmarks/landmarks.h"
#include "bodyshape/model/model.h"
#include "bodyshape/skeleton/joint_regressor.h"
#include "bodyshape/skeleton/skinning.h"

namespace bodyshape {

class BodyFactory;
struct Database;
struct DatabaseEntry;

/// The topology data the MakeHuman assets define for a database topology ("full" or
/// "proxy:NAME"): faces, the collapsed 17-bone asset weights and the landmark vertices with the
/// measurement planes. Shape independent, so it is taken from the neutral body.
struct TopologyData {
  Faces F;
  SkinWeights weights;          ///< #V × 17, the MakeHuman asset weights collapsed (DESIGN §3)
  TemplateLandmarks landmarks;  ///< 14 landmark vertices (level vertices on the hm08 body only)
  MeasurementLevel chest, waist, hip;  ///< the measurement planes (DESIGN §10)
};

/// The model's topology name for a database.json topology name: "full" for the hm08 body
/// ("makehuman-hm08-body"), the name itself ("proxy:NAME") otherwise.
std::string model_topology_name(const std::string& database_topology);

/// For "full" the hm08 body (hm08_landmarks()); for "proxy:NAME" the proxy's faces, weights
/// interpolated from the body's (subject_template), every hm08 landmark mapped to the nearest
/// proxy vertex on the neutral base body (as subject_template maps the landmarks), and the
/// measurement planes interpolated between the proxy vertices below and above each hm08 level
/// vertex. InvalidInput for an unknown topology.
TopologyData topology_data(const BodyFactory& factory, const std::string& topology);

/// The measurement template of a topology: its faces, planes and the asset weights' trunk, the
/// same for every model of the topology whatever skinning weights it was trained with.
MeasurementTemplate measurement_template(const TopologyData& topo);

/// Skinning weights of the template (paper §5.2): the MakeHuman collapsed asset weights in the
/// database's topology (DESIGN §3), or bone heat (Baran & Popović 2007, skeleton/bone_heat.h)
/// computed on the trained template and its regressed skeleton — the method for templates
/// without asset weights. The assets are the default for MakeHuman databases: they pose held-out
/// MakeHuman bodies more closely (tests/skeleton/bone_heat_test.cpp; docs/RESULTS.md).
enum class WeightsMethod { kAssets, kBoneHeat };
WeightsMethod parse_weights_method(const std::string& name);
/// "assets" or "bone-heat" (also the name recorded in a model's training provenance).
const char* to_string(WeightsMethod m);
SkinWeights template_weights(const TopologyData& topo, const Vertices& template_V,
                             const Skeleton& skeleton,
                             WeightsMethod method = WeightsMethod::kAssets);

struct TrainOptions {
  /// Fraction of the shape variance the kept components explain, in (0, 1] (DESIGN §5: 98.5 %;
  /// the paper keeps "about 70%", paper §4.2, which holds the hip girth of a held-out body only
  /// to about 3 cm).
  double variance_kept = 0.985;
  /// Training subjects (indices of the database); empty = all. Each must exist and have a
  /// standard-posture mesh.
  std::vector<int> subjects;
  /// MakeHuman assets folder (topology faces, weights, landmarks); empty = assets_dir() search.
  std::filesystem::path assets_dir;
  LandmarkModelOptions landmark;
  JointRegressorOptions joint_regressor;
  /// Farthest-point sources of the scale s (average geodesic distance) of every mesh.
  AverageGeodesicOptions geodesic;
  WeightsMethod weights = WeightsMethod::kAssets;
  /// Called as stages progress: stage name ("read", "template", "scale", "shape space",
  /// "landmarks", "measurement"), done, total. Serialised, from the calling thread.
  std::function<void(const std::string& stage, int done, int total)> progress;
};

struct TrainResult {
  Model model;
  int subjects = 0;
  int meshes = 0;
  int standard_meshes = 0;
  /// Wall-clock seconds per stage, in stage order.
  std::vector<std::pair<std::string, double>> stage_seconds;
  double seconds = 0;  ///< total
  /// "components kept, variance explained, meshes, time per stage" on a few lines.
  std::string summary() const;
};

/// Trains every part of the model on the database (paper §4; DESIGN §3–5, §10). Throws
/// InvalidInput for bad options (variance outside (0, 1], unknown subjects, a subject without a
/// standard-posture mesh, meshes not in the database's topology) and IOError for unreadable
/// meshes.
TrainResult train_model(const Database& db, const TrainOptions& options = {});

/// The training meshes and the rigged template: the first two stages of train_model, shared with
/// train_sscape_model (sscape_train.h) so that both methods get the same joint regressor,
/// skinning weights and landmark vertices from the same meshes (DESIGN §7).
struct TemplateStage {
  std::vector<int> subjects;                  ///< training subjects, ascending
  std::vector<const DatabaseEntry*> entries;  ///< their meshes' entries (pointers into the db)
  std::vector<Mesh> meshes;                   ///< the meshes read, in `entries` order
  int standard_meshes = 0;                    ///< entries in the standard posture
  std::string topology;                       ///< model_topology_name(db.topology)
  std::filesystem::path assets;               ///< the MakeHuman assets folder used
  TopologyData topo;                          ///< topology_data() of `topology`
  /// V = the plain vertex mean of the standard-posture meshes, the skeleton regressed from it,
  /// the template_weights, the landmark vertices; validated.
  RiggedTemplate rigged;
  JointRegressor joint_regressor;  ///< trained on all `meshes` with their database joints
  std::vector<std::pair<std::string, double>> stage_seconds;  ///< "read", "template"
};

/// Stages "read" and "template" of train_model (progress reported under those names). Errors
/// as train_model (unknown subjects, a subject without a standard-posture mesh, fewer than 2
/// meshes, meshes not in the database's or the assets' topology, unreadable meshes).
TemplateStage train_template(const Database& db, const TrainOptions& options);

/// The provenance entries both model kinds record: database, database_topology, subjects,
/// num_meshes, num_standard_meshes, date, bodyshape_version.
nlohmann::json training_provenance(const Database& db, const TemplateStage& stage);

/// Parses a subject list like "0-9,12" (ascending ranges, non-negative, no duplicates).
/// InvalidInput saying what is wrong with which item.
std::vector<int> parse_subject_list(const std::string& list);

}  // namespace bodyshape
