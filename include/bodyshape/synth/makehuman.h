// The MakeHuman body model: the hm08 base mesh, sparse `.target` offsets, the macro rules and the
// detail modifiers that turn shape parameters into a body (DESIGN §8).
//
// A body is base + Σ_t weight_t · target_t (DESIGN §8, "Body = base + Σ weight·target"), where
// the weights come from the macro variables (gender, age, muscle, weight, height, proportions,
// ethnic mix and, for the breast macro targets, cup size and firmness) by the product rule on
// the target's file name, and from the detail modifiers `group/x-decr|incr` with value
// v ∈ [−1, 1]. All positions here are in metres: MakeHuman's decimetres are scaled by 0.1 on load.
//
// Neutral parameters do NOT reproduce base.obj: at gender 0.5, age 0.5 and an equal ethnic mix
// the six `{african,asian,caucasian}-{female,male}-young` targets get weight 1/6 each and move
// body vertices by up to ~6 cm; the universal targets that get weight at neutral are empty
// files. So base.obj is MakeHuman's un-modified seed mesh, not its default human; the tests check
// neutral = base + those six targets / 6.
#pragma once

#include <Eigen/Core>
#include <filesystem>
#include <map>
#include <memory>
#include <nlohmann/json_fwd.hpp>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "bodyshape/mesh/mesh.h"

namespace bodyshape {

/// MakeHuman files are in decimetres; everything in bodyshape is in metres.
inline constexpr double kMakeHumanScale = 0.1;
/// Vertices of the hm08 base mesh (body and helper geometry).
inline constexpr int kMakeHumanVertexCount = 19158;
/// The body proper is vertices 0 .. kMakeHumanBodyVertexCount−1 (OBJ group `body`).
inline constexpr int kMakeHumanBodyVertexCount = 13380;

/// base/base.obj of the MakeHuman assets, in metres, checked: 19158 vertices (hm08) and a group
/// `body` whose triangles use exactly vertices 0..13379. The one reader of the base mesh.
struct BaseBody {
  Mesh mesh;  ///< every vertex (body first, then helpers), every triangle
  std::vector<std::string> group_names;  ///< OBJ groups
  Eigen::VectorXi face_group;            ///< per triangle of `mesh`, its index in group_names
  Faces body_faces;                      ///< the triangles of group `body`
  /// The body alone: vertices 0..13379 with body_faces.
  Mesh body() const;
};
/// IOError naming the file if it is missing, malformed or not the hm08 base mesh.
BaseBody read_base_body(const std::filesystem::path& assets_dir);

// ---------------------------------------------------------------------------------------------
// Targets

/// A sparse vertex offset field (a MakeHuman `.target` file): vertex `index[k]` moves by row k
/// of `delta`. Deltas are stored as float (the files carry at most 6 significant digits and the
/// ~870 targets hold 6 million entries); sums are accumulated in double.
struct Target {
  std::vector<int> index;                                          ///< #K vertex indices
  Eigen::Matrix<float, Eigen::Dynamic, 3, Eigen::RowMajor> delta;  ///< #K by 3 offsets, metres

  Eigen::Index size() const { return static_cast<Eigen::Index>(index.size()); }
  /// out.row(index[k]) += weight · delta.row(k) for every k.
  void accumulate(double weight, Vertices& out) const;
};

/// Reads a `.target` file: lines `index dx dy dz` (decimetres; multiplied by `scale`), blank
/// lines and `#` comments ignored. Throws IOError with path and line for a malformed line, an
/// index outside [0, num_vertices) or a non-finite value, and for an unreadable file.
Target read_target(const std::filesystem::path& path, int num_vertices = kMakeHumanVertexCount,
                   double scale = kMakeHumanScale);

// ---------------------------------------------------------------------------------------------
// Macro rules (DESIGN §8)

/// The macro variables, each in [0, 1]; defaults are MakeHuman's neutral values.
/// The ethnic mix is normalised to sum 1 before use (as MakeHuman's syncRace does).
/// `breast_size` and `breast_firmness` are MakeHuman's BreastSize / BreastFirmness macro
/// variables: DESIGN §8 does not name them, but the `breast/female-*-{min,average,max}cup-
/// {min,average,max}firmness` targets depend on them by the same product rule; at 0.5 both
/// give the `averagecup-averagefirmness` combination, which has no file (= no change).
struct MacroParameters {
  double gender = 0.5;  ///< 0 female, 1 male
  double age = 0.5;     ///< 0 = 1 year, 0.1875 = 10 y, 0.5 = 25 y, 1 = 90 y (see age_from_years)
  double muscle = 0.5;
  double weight = 0.5;
  double height = 0.5;
  double proportions = 0.5;
  double african = 1.0 / 3.0;
  double asian = 1.0 / 3.0;
  double caucasian = 1.0 / 3.0;
  double breast_size = 0.5;
  double breast_firmness = 0.5;
};

/// Shape parameters of one subject: macro variables plus detail modifiers by MakeHuman name
/// (`group/target-min|max`, e.g. "torso/torso-scale-depth-decr|incr", value in [−1, 1]; a
/// one-sided modifier `group/target` takes a value in [0, 1]).
struct ShapeParameters {
  MacroParameters macro;
  std::map<std::string, double> modifiers;
};

void to_json(nlohmann::json& j, const MacroParameters& p);
void from_json(const nlohmann::json& j, MacroParameters& p);  ///< missing keys keep defaults
void to_json(nlohmann::json& j, const ShapeParameters& p);
void from_json(const nlohmann::json& j, ShapeParameters& p);

/// Throws InvalidInput naming the field when a macro value is outside [0, 1] or not finite, or
/// the ethnic values are all zero.
void validate(const MacroParameters& p);

/// MakeHuman's age mapping (human.py getAgeYears): a < 0.5 → 1 + 48 a years, else
/// 25 + 130 (a − 0.5) years; so a = 0 is 1 y, 0.1875 is 10 y, 0.5 is 25 y, 1 is 90 y.
double age_years(double age);
/// Inverse of age_years, for years in [1, 90] (InvalidInput otherwise).
double age_from_years(double years);

/// The factor values of DESIGN §8, looked up by the words used in target file names: female,
/// male, baby, child, young, old, {min,average,max}{muscle,weight,height,cup,firmness},
/// {uncommon,regular,ideal}proportions, african, asian, caucasian.
class MacroFactors {
 public:
  explicit MacroFactors(const MacroParameters& p);
  /// The value of one factor word; InvalidInput for an unknown word.
  double operator()(std::string_view word) const;

 private:
  std::map<std::string, double, std::less<>> values_;
};

/// The weight of one macro target by the product rule: the product of the factor values of the
/// words of its file name (directory and `universal-` prefix and `.target` suffix ignored),
/// e.g. "macrodetails/height/male-young-averagemuscle-minweight-maxheight.target" →
/// male·young·averagemuscle·minweight·maxheight.
double macro_target_weight(std::string_view relative_path, const MacroFactors& factors);

/// Every macro target of MakeHuman's naming scheme, as paths relative to the targets folder:
/// macrodetails/universal-{gender}-{age}-{muscle}-{weight} (72), macrodetails/{ethnic}-{gender}-
/// {age} (24), macrodetails/height/{gender}-{age}-{muscle}-{weight}-{min,max}height (144),
/// macrodetails/proportions/{gender}-{age ≠ baby}-{muscle}-{weight}-{uncommon,ideal}proportions
/// (108), breast/female-{age ≠ baby}-{muscle}-{weight}-{cup}-{firmness} without averagecup-
/// averagefirmness (216). The average levels of height/proportions have no file (no change).
const std::vector<std::string>& macro_target_names();

/// (relative target path, weight) of every macro target with non-zero weight, in the order of
/// macro_target_names(). Validates `p`.
std::vector<std::pair<std::string, double>> macro_target_weights(const MacroParameters& p);

// ---------------------------------------------------------------------------------------------
// Detail modifiers

/// One detail modifier of modifiers/{modeling,measurement}_modifiers.json.
struct DetailModifier {
  std::string name;         ///< "group/target-min|max" or "group/target"
  std::string group;        ///< e.g. "torso"
  std::string decr_target;  ///< relative path of the target for v < 0 ("" if one-sided)
  std::string incr_target;  ///< relative path of the target for v > 0
  bool two_sided() const { return !decr_target.empty(); }
};

/// Reads the detail modifiers (entries with a "target"; macro entries skipped) of the given
/// JSON files (modeling_modifiers.json format). IOError for malformed JSON.
std::vector<DetailModifier> read_detail_modifiers(const std::vector<std::filesystem::path>& files);

/// (target, weight) of a modifier with value v: v < 0 → (decr, −v); v > 0 → (incr, v); 0 → none.
/// InvalidInput when v is outside [−1, 1] ([0, 1] for a one-sided modifier) or not finite.
std::vector<std::pair<std::string, double>> modifier_target_weights(const DetailModifier& m,
                                                                    double value);

// ---------------------------------------------------------------------------------------------
// The model

struct MakeHumanModelOptions {
  /// Modifier groups whose targets are loaded (besides all macro targets). A modifier whose
  /// target files are absent from the assets (face details were not kept) is not available.
  std::vector<std::string> modifier_groups = {
      "torso", "hip", "stomach", "buttocks", "breast", "armslegs", "measure", "neck", "pelvis"};
};

/// The MakeHuman model with every needed target loaded once (sparse), so that shape() costs a
/// few milliseconds. Thread-safe for concurrent shape() calls (immutable after construction).
class MakeHumanModel {
 public:
  /// Loads base/base.obj (×0.1, triangulated), the macro targets and the detail modifiers of
  /// the options' groups from the MakeHuman assets folder. IOError for missing or bad files;
  /// checks that the group `body` uses exactly vertices 0..13379.
  explicit MakeHumanModel(const std::filesystem::path& assets_dir,
                          const MakeHumanModelOptions& options = {});
  ~MakeHumanModel();
  MakeHumanModel(MakeHumanModel&&) noexcept;
  MakeHumanModel& operator=(MakeHumanModel&&) noexcept;

  /// All 19158 vertices in metres for the parameters (body = rows 0..13379). InvalidInput for
  /// invalid values or an unknown modifier name.
  Vertices shape(const ShapeParameters& params) const;
  /// The body alone: vertices 0..13379 of shape(params) with body_faces().
  Mesh body_mesh(const ShapeParameters& params) const;

  /// base.obj in metres: all 19158 vertices, all groups' triangles.
  const Mesh& base_mesh() const;
  /// Per triangle of base_mesh() its OBJ group name.
  const std::vector<std::string>& face_group_names() const;
  const Eigen::VectorXi& face_group() const;
  /// #F_body by 3 triangles of group `body` (every index < 13380).
  const Faces& body_faces() const;
  int body_vertex_count() const { return kMakeHumanBodyVertexCount; }

  /// The available detail modifiers (in file order), optionally only those of one group.
  std::vector<std::string> modifier_names(std::string_view group = {}) const;
  const DetailModifier& modifier(std::string_view name) const;  ///< InvalidInput if unknown
  /// A loaded target by relative path ("torso/torso-scale-depth-incr.target"); nullptr if none.
  const Target* target(std::string_view relative_path) const;
  /// (relative target path, weight) of every target with non-zero weight for `params`.
  std::vector<std::pair<std::string, double>> target_weights(const ShapeParameters& params) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace bodyshape
