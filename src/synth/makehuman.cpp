#include "bodyshape/synth/makehuman.h"

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <exception>
#include <mutex>
#include <nlohmann/json.hpp>
#include <set>

#include "bodyshape/core/error.h"
#include "bodyshape/io/atomic_file.h"
#include "bodyshape/io/mesh_io.h"
#include "io/parse_util.h"

namespace bodyshape {

// ---------------------------------------------------------------------------------------------
// Targets

void Target::accumulate(double weight, Vertices& out) const {
  for (size_t k = 0; k < index.size(); ++k) {
    const auto r = static_cast<Eigen::Index>(k);
    out.row(index[k]) += weight * delta.row(r).cast<double>();
  }
}

namespace {

using io_detail::parse_number;
using io_detail::trim;

// Splits on blanks/tabs into at most `max_fields` (+1 to detect extra fields) tokens.
int split_fields(std::string_view line, std::string_view* fields, int max_fields) {
  int n = 0;
  for (std::string_view t = io_detail::next_token(line); !t.empty();
       t = io_detail::next_token(line)) {
    if (n == max_fields) return n + 1;
    fields[n++] = t;
  }
  return n;
}

}  // namespace

Target read_target(const std::filesystem::path& path, int num_vertices, double scale) {
  const std::string text = read_text_file(path);
  Target t;
  std::vector<std::array<float, 3>> deltas;
  long line_no = 0;
  size_t pos = 0;
  while (pos <= text.size()) {
    size_t eol = text.find('\n', pos);
    if (eol == std::string::npos) eol = text.size();
    const std::string_view line = trim(std::string_view(text).substr(pos, eol - pos));
    ++line_no;
    pos = eol + 1;
    if (line.empty() || line.front() == '#') continue;
    std::array<std::string_view, 4> f;
    const int n = split_fields(line, f.data(), 4);
    if (n != 4) {
      throw IOError(path.string(), line_no,
                    "expected 'index dx dy dz', got " + std::to_string(n > 4 ? 5 : n) +
                        (n > 4 ? "+" : "") + " fields");
    }
    long long index = 0;
    if (!parse_number(f[0], index)) {
      throw IOError(path.string(), line_no, "bad vertex index '" + std::string(f[0]) + "'");
    }
    if (index < 0 || index >= num_vertices) {
      throw IOError(path.string(), line_no,
                    "vertex index " + std::to_string(index) + " outside [0, " +
                        std::to_string(num_vertices) + ")");
    }
    std::array<float, 3> d{};
    for (int k = 0; k < 3; ++k) {
      double v = 0;
      if (!parse_number(f[static_cast<size_t>(k + 1)], v)) {
        throw IOError(path.string(), line_no,
                      "bad coordinate '" + std::string(f[static_cast<size_t>(k + 1)]) + "'");
      }
      if (!std::isfinite(v)) throw IOError(path.string(), line_no, "non-finite offset");
      d[static_cast<size_t>(k)] = static_cast<float>(v * scale);
    }
    t.index.push_back(static_cast<int>(index));
    deltas.push_back(d);
  }
  t.delta.resize(static_cast<Eigen::Index>(deltas.size()), 3);
  for (size_t k = 0; k < deltas.size(); ++k) {
    for (int c = 0; c < 3; ++c) {
      t.delta(static_cast<Eigen::Index>(k), c) = deltas[k][static_cast<size_t>(c)];
    }
  }
  return t;
}

// ---------------------------------------------------------------------------------------------
// Macro rules

namespace {

// (name, accessor) of every macro variable, for validation and JSON.
struct MacroField {
  const char* name;
  double MacroParameters::*member;
};
constexpr std::array<MacroField, 11> kMacroFields = {{
    {"gender", &MacroParameters::gender},
    {"age", &MacroParameters::age},
    {"muscle", &MacroParameters::muscle},
    {"weight", &MacroParameters::weight},
    {"height", &MacroParameters::height},
    {"proportions", &MacroParameters::proportions},
    {"african", &MacroParameters::african},
    {"asian", &MacroParameters::asian},
    {"caucasian", &MacroParameters::caucasian},
    {"breast_size", &MacroParameters::breast_size},
    {"breast_firmness", &MacroParameters::breast_firmness},
}};

// DESIGN §8 for m, w, h, p (and MakeHuman's cup size and firmness): max = max(0, 2x − 1),
// min = max(0, 1 − 2x), average = 1 − max − min.
void add_three_level(std::map<std::string, double, std::less<>>& v, double x, const char* lo,
                     const char* mid, const char* hi) {
  const double mx = std::max(0.0, 2.0 * x - 1.0);
  const double mn = std::max(0.0, 1.0 - 2.0 * x);
  v[hi] = mx;
  v[lo] = mn;
  v[mid] = 1.0 - mx - mn;
}

}  // namespace

void validate(const MacroParameters& p) {
  for (const auto& f : kMacroFields) {
    const double v = p.*(f.member);
    if (!std::isfinite(v) || v < 0.0 || v > 1.0) {
      throw InvalidInput(std::string("macro parameter '") + f.name + "' = " + std::to_string(v) +
                         " is outside [0, 1]");
    }
  }
  if (p.african + p.asian + p.caucasian <= 0.0) {
    throw InvalidInput("macro parameters: african + asian + caucasian must be positive");
  }
}

double age_years(double age) {
  // MakeHuman human.py: MIN_AGE 1, MID_AGE 25, MAX_AGE 90, linear on each half.
  return age < 0.5 ? 1.0 + 48.0 * age : 25.0 + 130.0 * (age - 0.5);
}

double age_from_years(double years) {
  if (!std::isfinite(years) || years < 1.0 || years > 90.0) {
    throw InvalidInput("age " + std::to_string(years) + " years is outside MakeHuman's [1, 90]");
  }
  return years < 25.0 ? (years - 1.0) / 48.0 : 0.5 + (years - 25.0) / 130.0;
}

MacroFactors::MacroFactors(const MacroParameters& p) {
  validate(p);
  auto& v = values_;
  // DESIGN §8: female = 1 − g, male = g.
  v["female"] = 1.0 - p.gender;
  v["male"] = p.gender;
  // DESIGN §8 age factors (a = 0.1875 is 10 years, 0.5 is 25 years, 1 is 90 years).
  const double a = p.age;
  if (a < 0.5) {
    const double young = std::max(0.0, (a - 0.1875) / 0.3125);
    v["old"] = 0.0;
    v["baby"] = std::max(0.0, 1.0 - a / 0.1875);
    v["young"] = young;
    v["child"] = std::max(0.0, std::min(1.0, a / 0.1875) - young);
  } else {
    v["baby"] = 0.0;
    v["child"] = 0.0;
    v["old"] = 2.0 * a - 1.0;
    v["young"] = 1.0 - v["old"];
  }
  add_three_level(v, p.muscle, "minmuscle", "averagemuscle", "maxmuscle");
  add_three_level(v, p.weight, "minweight", "averageweight", "maxweight");
  add_three_level(v, p.height, "minheight", "averageheight", "maxheight");
  // For p the names are uncommon (min) / regular (average) / ideal (max).
  add_three_level(v, p.proportions, "uncommonproportions", "regularproportions",
                  "idealproportions");
  add_three_level(v, p.breast_size, "mincup", "averagecup", "maxcup");
  add_three_level(v, p.breast_firmness, "minfirmness", "averagefirmness", "maxfirmness");
  // Ethnic mix, normalised to sum 1 (MakeHuman syncRace).
  const double s = p.african + p.asian + p.caucasian;
  v["african"] = p.african / s;
  v["asian"] = p.asian / s;
  v["caucasian"] = p.caucasian / s;
}

double MacroFactors::operator()(std::string_view word) const {
  const auto it = values_.find(word);
  if (it == values_.end()) {
    throw InvalidInput("unknown macro factor '" + std::string(word) + "'");
  }
  return it->second;
}

double macro_target_weight(std::string_view relative_path, const MacroFactors& factors) {
  std::string_view name = relative_path;
  if (const auto slash = name.find_last_of('/'); slash != std::string_view::npos) {
    name.remove_prefix(slash + 1);
  }
  if (name.ends_with(".target")) name.remove_suffix(7);
  if (name.starts_with("universal-")) name.remove_prefix(10);
  double w = 1.0;
  while (!name.empty()) {
    const auto dash = name.find('-');
    w *= factors(name.substr(0, dash));
    if (dash == std::string_view::npos) break;
    name.remove_prefix(dash + 1);
  }
  return w;
}

const std::vector<std::string>& macro_target_names() {
  static const std::vector<std::string> names = [] {
    const std::array<const char*, 2> genders = {"female", "male"};
    const std::array<const char*, 4> ages = {"baby", "child", "young", "old"};
    const std::array<const char*, 3> levels = {"min", "average", "max"};
    const std::array<const char*, 3> ethnic = {"african", "asian", "caucasian"};
    std::vector<std::string> out;
    for (const char* g : genders) {
      for (const char* a : ages) {
        for (const char* m : levels) {
          for (const char* w : levels) {
            out.push_back(std::string("macrodetails/universal-") + g + "-" + a + "-" + m +
                          "muscle-" + w + "weight.target");
          }
        }
      }
    }
    for (const char* e : ethnic) {
      for (const char* g : genders) {
        for (const char* a : ages) {
          out.push_back(std::string("macrodetails/") + e + "-" + g + "-" + a + ".target");
        }
      }
    }
    for (const char* g : genders) {
      for (const char* a : ages) {
        for (const char* m : levels) {
          for (const char* w : levels) {
            const std::string stem = std::string(g) + "-" + a + "-" + m + "muscle-" + w + "weight";
            for (const char* h : {"min", "max"}) {
              out.push_back("macrodetails/height/" + stem + "-" + h + "height.target");
            }
          }
        }
      }
    }
    for (const char* g : genders) {
      for (size_t ai = 1; ai < ages.size(); ++ai) {  // no baby proportions targets
        for (const char* m : levels) {
          for (const char* w : levels) {
            const std::string stem =
                std::string(g) + "-" + ages[ai] + "-" + m + "muscle-" + w + "weight";
            for (const char* p : {"uncommon", "ideal"}) {
              out.push_back("macrodetails/proportions/" + stem + "-" + p + "proportions.target");
            }
          }
        }
      }
    }
    for (size_t ai = 1; ai < ages.size(); ++ai) {  // breast targets: female, no baby
      for (const char* m : levels) {
        for (const char* w : levels) {
          const std::string stem =
              std::string("breast/female-") + ages[ai] + "-" + m + "muscle-" + w + "weight";
          for (const char* c : levels) {
            for (const char* f : levels) {
              if (std::string_view(c) == "average" && std::string_view(f) == "average") continue;
              out.push_back(stem + "-" + c + "cup-" + f + "firmness.target");
            }
          }
        }
      }
    }
    return out;
  }();
  return names;
}

std::vector<std::pair<std::string, double>> macro_target_weights(const MacroParameters& p) {
  const MacroFactors factors(p);
  std::vector<std::pair<std::string, double>> out;
  for (const auto& name : macro_target_names()) {
    const double w = macro_target_weight(name, factors);
    if (w != 0.0) out.emplace_back(name, w);
  }
  return out;
}

// ---------------------------------------------------------------------------------------------
// JSON

void to_json(nlohmann::json& j, const MacroParameters& p) {
  j = nlohmann::json::object();
  for (const auto& f : kMacroFields) j[f.name] = p.*(f.member);
}

void from_json(const nlohmann::json& j, MacroParameters& p) {
  if (!j.is_object()) throw InvalidInput("macro parameters: expected a JSON object");
  for (auto it = j.begin(); it != j.end(); ++it) {
    const auto f = std::find_if(kMacroFields.begin(), kMacroFields.end(),
                                [&](const MacroField& m) { return it.key() == m.name; });
    if (f == kMacroFields.end()) {
      throw InvalidInput("macro parameters: unknown field '" + it.key() + "'");
    }
    if (!it->is_number()) {
      throw InvalidInput("macro parameters: field '" + it.key() + "' is not a number");
    }
    p.*(f->member) = it->get<double>();
  }
}

void to_json(nlohmann::json& j, const ShapeParameters& p) {
  j = nlohmann::json{{"macro", p.macro}, {"modifiers", nlohmann::json::object()}};
  for (const auto& [name, value] : p.modifiers) j["modifiers"][name] = value;
}

void from_json(const nlohmann::json& j, ShapeParameters& p) {
  if (!j.is_object()) throw InvalidInput("shape parameters: expected a JSON object");
  p = ShapeParameters{};
  if (j.contains("macro")) p.macro = j.at("macro").get<MacroParameters>();
  if (j.contains("modifiers")) {
    const auto& m = j.at("modifiers");
    if (!m.is_object()) throw InvalidInput("shape parameters: 'modifiers' is not an object");
    for (auto it = m.begin(); it != m.end(); ++it) {
      if (!it->is_number()) {
        throw InvalidInput("shape parameters: modifier '" + it.key() + "' is not a number");
      }
      p.modifiers[it.key()] = it->get<double>();
    }
  }
}

// ---------------------------------------------------------------------------------------------
// Detail modifiers

std::vector<DetailModifier> read_detail_modifiers(const std::vector<std::filesystem::path>& files) {
  std::vector<DetailModifier> out;
  for (const auto& file : files) {
    nlohmann::json j;
    try {
      j = nlohmann::json::parse(read_text_file(file));
    } catch (const nlohmann::json::exception& e) {
      throw IOError(file.string(), std::string("malformed JSON: ") + e.what());
    }
    if (!j.is_array()) throw IOError(file.string(), "expected a JSON array of modifier groups");
    for (const auto& g : j) {
      if (!g.is_object() || !g.contains("group") || !g.contains("modifiers") ||
          !g["group"].is_string() || !g["modifiers"].is_array()) {
        throw IOError(file.string(), "modifier group without 'group' and 'modifiers'");
      }
      const std::string group = g["group"].get<std::string>();
      for (const auto& m : g["modifiers"]) {
        if (!m.is_object() || !m.contains("target")) continue;  // macro variables
        if (!m["target"].is_string()) throw IOError(file.string(), "non-string 'target'");
        const std::string target = m["target"].get<std::string>();
        DetailModifier d;
        d.group = group;
        if (m.contains("min") && m.contains("max")) {
          const std::string lo = m["min"].get<std::string>();
          const std::string hi = m["max"].get<std::string>();
          d.name = group + "/" + target + "-" + lo + "|" + hi;
          d.decr_target = group + "/" + target + "-" + lo + ".target";
          d.incr_target = group + "/" + target + "-" + hi + ".target";
        } else {
          d.name = group + "/" + target;
          d.incr_target = group + "/" + target + ".target";
        }
        out.push_back(std::move(d));
      }
    }
  }
  return out;
}

std::vector<std::pair<std::string, double>> modifier_target_weights(const DetailModifier& m,
                                                                    double value) {
  const double lo = m.two_sided() ? -1.0 : 0.0;
  if (!std::isfinite(value) || value < lo || value > 1.0) {
    throw InvalidInput("modifier '" + m.name + "' = " + std::to_string(value) + " is outside [" +
                       (m.two_sided() ? "-1" : "0") + ", 1]");
  }
  // DESIGN §8: x-decr with weight −v when v < 0, x-incr with weight v when v > 0.
  if (value < 0.0) return {{m.decr_target, -value}};
  if (value > 0.0) return {{m.incr_target, value}};
  return {};
}

// ---------------------------------------------------------------------------------------------
// The model

struct MakeHumanModel::Impl {
  BaseBody base;
  std::vector<Target> targets;
  std::map<std::string, int, std::less<>> target_index;  // relative path → targets[]
  std::vector<DetailModifier> modifiers;
  std::map<std::string, int, std::less<>> modifier_index;
};

Mesh BaseBody::body() const {
  return {mesh.V.topRows(kMakeHumanBodyVertexCount), body_faces};
}

BaseBody read_base_body(const std::filesystem::path& assets_dir) {
  const auto base_path = assets_dir / "base" / "base.obj";
  MeshReadOptions ro;
  ro.scale = kMakeHumanScale;
  ObjData obj = read_obj(base_path, ro);
  if (obj.mesh.num_vertices() != kMakeHumanVertexCount) {
    throw IOError(base_path.string(), "expected " + std::to_string(kMakeHumanVertexCount) +
                                          " vertices (hm08), found " +
                                          std::to_string(obj.mesh.num_vertices()));
  }
  // The body: the triangles of group `body`, which must use exactly vertices 0..13379.
  const auto g = std::find(obj.group_names.begin(), obj.group_names.end(), "body");
  if (g == obj.group_names.end()) throw IOError(base_path.string(), "no group 'body'");
  const int body_group = static_cast<int>(g - obj.group_names.begin());
  std::vector<int> rows;
  for (Eigen::Index f = 0; f < obj.mesh.num_faces(); ++f) {
    if (obj.face_group(f) == body_group) rows.push_back(static_cast<int>(f));
  }
  BaseBody b;
  b.body_faces.resize(static_cast<Eigen::Index>(rows.size()), 3);
  std::vector<char> used(kMakeHumanBodyVertexCount, 0);
  for (size_t k = 0; k < rows.size(); ++k) {
    for (int c = 0; c < 3; ++c) {
      const int v = obj.mesh.F(rows[k], c);
      if (v < 0 || v >= kMakeHumanBodyVertexCount) {
        throw IOError(base_path.string(), "group 'body' uses vertex " + std::to_string(v) +
                                              " outside 0.." +
                                              std::to_string(kMakeHumanBodyVertexCount - 1));
      }
      used[static_cast<size_t>(v)] = 1;
      b.body_faces(static_cast<Eigen::Index>(k), c) = v;
    }
  }
  if (std::find(used.begin(), used.end(), 0) != used.end()) {
    throw IOError(base_path.string(), "group 'body' does not use every vertex 0..13379");
  }
  b.mesh = std::move(obj.mesh);
  b.group_names = std::move(obj.group_names);
  b.face_group = std::move(obj.face_group);
  return b;
}

MakeHumanModel::~MakeHumanModel() = default;
MakeHumanModel::MakeHumanModel(MakeHumanModel&&) noexcept = default;
MakeHumanModel& MakeHumanModel::operator=(MakeHumanModel&&) noexcept = default;

MakeHumanModel::MakeHumanModel(const std::filesystem::path& assets_dir,
                               const MakeHumanModelOptions& options)
    : impl_(std::make_unique<Impl>()) {
  auto& d = *impl_;
  d.base = read_base_body(assets_dir);

  // Which targets to load: every macro target, plus the detail modifiers of the chosen groups
  // whose files exist (the asset subset has no face-detail targets).
  const auto targets_dir = assets_dir / "targets";
  std::vector<std::string> names = macro_target_names();
  const auto all_modifiers =
      read_detail_modifiers({assets_dir / "modifiers" / "modeling_modifiers.json",
                             assets_dir / "modifiers" / "measurement_modifiers.json"});
  const std::set<std::string> groups(options.modifier_groups.begin(),
                                     options.modifier_groups.end());
  for (const auto& m : all_modifiers) {
    if (!groups.count(m.group)) continue;
    const bool ok = std::filesystem::exists(targets_dir / m.incr_target) &&
                    (!m.two_sided() || std::filesystem::exists(targets_dir / m.decr_target));
    if (!ok || d.modifier_index.count(m.name)) continue;
    d.modifier_index[m.name] = static_cast<int>(d.modifiers.size());
    d.modifiers.push_back(m);
    if (m.two_sided()) names.push_back(m.decr_target);
    names.push_back(m.incr_target);
  }
  std::sort(names.begin() + static_cast<std::ptrdiff_t>(macro_target_names().size()), names.end());
  names.erase(std::unique(names.begin(), names.end()), names.end());

  // Parse in parallel (≈6 million lines); the first error is rethrown after the loop.
  d.targets.resize(names.size());
  std::exception_ptr error;
  std::mutex error_mutex;
#pragma omp parallel for schedule(dynamic, 4)
  for (size_t i = 0; i < names.size(); ++i) {
    try {
      d.targets[i] = read_target(targets_dir / names[i]);
    } catch (...) {
      std::lock_guard<std::mutex> lock(error_mutex);
      if (!error) error = std::current_exception();
    }
  }
  if (error) std::rethrow_exception(error);
  for (size_t i = 0; i < names.size(); ++i) d.target_index[names[i]] = static_cast<int>(i);
}

std::vector<std::pair<std::string, double>> MakeHumanModel::target_weights(
    const ShapeParameters& params) const {
  auto out = macro_target_weights(params.macro);
  for (const auto& [name, value] : params.modifiers) {
    for (auto& tw : modifier_target_weights(modifier(name), value)) out.push_back(std::move(tw));
  }
  return out;
}

Vertices MakeHumanModel::shape(const ShapeParameters& params) const {
  const auto weights = target_weights(params);
  Vertices V = impl_->base.mesh.V;
  // Body = base + Σ weight·target (DESIGN §8), accumulated sparsely.
  for (const auto& [name, w] : weights) {
    const Target* t = target(name);
    if (!t) throw Error("MakeHumanModel: target '" + name + "' is not loaded");
    t->accumulate(w, V);
  }
  return V;
}

Mesh MakeHumanModel::body_mesh(const ShapeParameters& params) const {
  Mesh m;
  m.V = shape(params).topRows(kMakeHumanBodyVertexCount);
  m.F = impl_->base.body_faces;
  return m;
}

const Mesh& MakeHumanModel::base_mesh() const {
  return impl_->base.mesh;
}
const std::vector<std::string>& MakeHumanModel::face_group_names() const {
  return impl_->base.group_names;
}
const Eigen::VectorXi& MakeHumanModel::face_group() const {
  return impl_->base.face_group;
}
const Faces& MakeHumanModel::body_faces() const {
  return impl_->base.body_faces;
}

std::vector<std::string> MakeHumanModel::modifier_names(std::string_view group) const {
  std::vector<std::string> out;
  for (const auto& m : impl_->modifiers) {
    if (group.empty() || m.group == group) out.push_back(m.name);
  }
  return out;
}

const DetailModifier& MakeHumanModel::modifier(std::string_view name) const {
  const auto it = impl_->modifier_index.find(name);
  if (it == impl_->modifier_index.end()) {
    throw InvalidInput("unknown or unavailable MakeHuman modifier '" + std::string(name) + "'");
  }
  return impl_->modifiers[static_cast<size_t>(it->second)];
}

const Target* MakeHumanModel::target(std::string_view relative_path) const {
  const auto it = impl_->target_index.find(relative_path);
  return it == impl_->target_index.end() ? nullptr
                                         : &impl_->targets[static_cast<size_t>(it->second)];
}

}  // namespace bodyshape
