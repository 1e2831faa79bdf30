#include "bodyshape/synth/population.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <numbers>
#include <set>

#include "bodyshape/core/error.h"

namespace bodyshape {

namespace {

// Portable draws from raw mt19937_64 bits: std::normal_distribution & co. are implemented
// differently by libstdc++, libc++ and MSVC, which would break "same seed → same database".

// Uniform in (0, 1]: 53 random bits.
double uniform01(std::mt19937_64& rng) {
  return (static_cast<double>(rng() >> 11) + 1.0) * 0x1.0p-53;
}

// Standard normal by Box–Muller (one of the pair is used; simplicity over speed).
double normal(std::mt19937_64& rng) {
  const double u1 = uniform01(rng);
  const double u2 = uniform01(rng);
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * std::numbers::pi * u2);
}

// N(mean, sd) truncated to [lo, hi] by rejection (the intervals used keep most of the mass).
double truncated_normal(std::mt19937_64& rng, double mean, double sd, double lo, double hi) {
  if (sd <= 0.0) return std::clamp(mean, lo, hi);
  for (int attempt = 0; attempt < 1000; ++attempt) {
    const double x = mean + sd * normal(rng);
    if (x >= lo && x <= hi) return x;
  }
  return std::clamp(mean, lo, hi);
}

// Gamma(alpha, 1) by Marsaglia & Tsang (2000); alpha < 1 via Gamma(alpha + 1)·U^(1/alpha).
double gamma(std::mt19937_64& rng, double alpha) {
  if (alpha < 1.0) return gamma(rng, alpha + 1.0) * std::pow(uniform01(rng), 1.0 / alpha);
  const double d = alpha - 1.0 / 3.0;
  const double c = 1.0 / std::sqrt(9.0 * d);
  for (;;) {
    double x = 0.0;
    double v = 0.0;
    do {
      x = normal(rng);
      v = 1.0 + c * x;
    } while (v <= 0.0);
    v = v * v * v;
    const double u = uniform01(rng);
    if (std::log(u) < 0.5 * x * x + d - d * v + d * std::log(v)) return d * v;
  }
}

// "armslegs/l-foot-scale-decr|incr" ↔ "armslegs/r-foot-scale-decr|incr"; "" if not sided.
std::string mirror_name(const std::string& name) {
  const auto slash = name.find('/');
  if (slash == std::string::npos || slash + 2 >= name.size()) return {};
  const char side = name[slash + 1];
  if (name[slash + 2] != '-' || (side != 'l' && side != 'r')) return {};
  std::string m = name;
  m[slash + 1] = side == 'l' ? 'r' : 'l';
  return m;
}

void check(bool ok, const std::string& what) {
  if (!ok) throw InvalidInput("PopulationOptions: " + what);
}

}  // namespace

void validate(const PopulationOptions& o) {
  check(o.male_fraction >= 0.0 && o.male_fraction <= 1.0, "male_fraction must be in [0, 1]");
  check(o.gender_sd >= 0.0 && o.gender_sd <= 0.5, "gender_sd must be in [0, 0.5]");
  check(o.min_age_years >= 1.0 && o.max_age_years <= 90.0 && o.min_age_years <= o.max_age_years,
        "need 1 <= min_age_years <= max_age_years <= 90");
  check(o.macro_sd >= 0.0, "macro_sd must be >= 0");
  check(o.breast_sd >= 0.0, "breast_sd must be >= 0");
  check(o.macro_half_range >= 0.0 && o.macro_half_range <= 0.5,
        "macro_half_range must be in [0, 0.5]");
  check(o.height_sd >= 0.0, "height_sd must be >= 0");
  check(o.height_half_range >= 0.0 && o.height_half_range <= 0.5,
        "height_half_range must be in [0, 0.5]");
  check(o.dirichlet_alpha > 0.0, "dirichlet_alpha must be > 0");
  check(o.modifier_sd >= 0.0, "modifier_sd must be >= 0");
  check(o.modifier_limit >= 0.0 && o.modifier_limit <= 1.0, "modifier_limit must be in [0, 1]");
}

ShapeParameters sample_adult(std::mt19937_64& rng, const PopulationOptions& o,
                             const std::vector<std::string>& detail_modifiers) {
  validate(o);
  ShapeParameters s;
  MacroParameters& m = s.macro;
  // Gender: female or male, a little spread towards the middle (DESIGN §8).
  const bool male = uniform01(rng) <= o.male_fraction;
  const double spread = std::min(1.0, std::abs(o.gender_sd * normal(rng)));
  m.gender = male ? 1.0 - spread : spread;
  // Age uniform in years, through MakeHuman's piecewise-linear age mapping.
  const double years =
      o.min_age_years + (o.max_age_years - o.min_age_years) * (1.0 - uniform01(rng));
  m.age = age_from_years(years);
  const double lo = 0.5 - o.macro_half_range;
  const double hi = 0.5 + o.macro_half_range;
  m.muscle = truncated_normal(rng, 0.5, o.macro_sd, lo, hi);
  m.weight = truncated_normal(rng, 0.5, o.macro_sd, lo, hi);
  m.height =
      truncated_normal(rng, 0.5, o.height_sd, 0.5 - o.height_half_range, 0.5 + o.height_half_range);
  m.proportions = truncated_normal(rng, 0.5, o.macro_sd, lo, hi);
  m.breast_size = truncated_normal(rng, 0.5, o.breast_sd, lo, hi);
  m.breast_firmness = truncated_normal(rng, 0.5, o.breast_sd, lo, hi);
  // Ethnic mix ~ Dirichlet(α, α, α): normalised independent Gamma(α) draws.
  const double ga = gamma(rng, o.dirichlet_alpha);
  const double gb = gamma(rng, o.dirichlet_alpha);
  const double gc = gamma(rng, o.dirichlet_alpha);
  const double sum = ga + gb + gc;
  m.african = ga / sum;
  m.asian = gb / sum;
  m.caucasian = gc / sum;
  // Small detail modifiers; left/right pairs share the value (symmetric bodies).
  for (const auto& name : detail_modifiers) {
    const std::string mirror = mirror_name(name);
    if (!mirror.empty()) {
      if (const auto it = s.modifiers.find(mirror); it != s.modifiers.end()) {
        s.modifiers[name] = it->second;
        continue;
      }
    }
    double v = truncated_normal(rng, 0.0, o.modifier_sd, -o.modifier_limit, o.modifier_limit);
    if (name.find('|') == std::string::npos) v = std::abs(v);  // one-sided: [0, 1]
    s.modifiers[name] = v;
  }
  return s;
}

std::vector<std::string> population_modifiers(const MakeHumanModel& model,
                                              const PopulationOptions& options) {
  std::vector<std::string> out;
  for (const auto& group : options.modifier_groups) {
    const auto names = model.modifier_names(group);
    if (names.empty()) {
      throw InvalidInput("PopulationOptions: modifier group '" + group +
                         "' has no available modifiers");
    }
    out.insert(out.end(), names.begin(), names.end());
  }
  return out;
}

std::vector<ShapeParameters> sample_population(int count, std::uint64_t seed,
                                               const MakeHumanModel& model,
                                               const PopulationOptions& options) {
  if (count < 0) throw InvalidInput("sample_population: negative count");
  std::mt19937_64 rng(seed);
  const auto modifiers = population_modifiers(model, options);
  std::vector<ShapeParameters> out;
  out.reserve(static_cast<size_t>(count));
  for (int i = 0; i < count; ++i) out.push_back(sample_adult(rng, options, modifiers));
  return out;
}

}  // namespace bodyshape
