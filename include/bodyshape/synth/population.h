// A realistic adult population of MakeHuman shape parameters (DESIGN §8, "A realistic adult
// population"): gender near female or male with a little spread, age 20–65 years, muscle,
// weight, height and proportions from truncated normals around 0.5, the ethnic mix from a
// Dirichlet, and small random values of the torso, hip, stomach, buttocks, breast, armslegs and
// measure detail modifiers.
#pragma once

#include <cstdint>
#include <random>
#include <string>
#include <vector>

#include "bodyshape/synth/makehuman.h"

namespace bodyshape {

struct PopulationOptions {
  /// Probability that a subject is male (gender near 1); else female (gender near 0).
  double male_fraction = 0.5;
  /// Gender = |N(0, gender_sd)| away from 0 (female) or 1 (male), clamped to [0, 1].
  double gender_sd = 0.05;
  /// Age uniform in [min_age_years, max_age_years], mapped by age_from_years (MakeHuman).
  double min_age_years = 20.0;
  double max_age_years = 65.0;
  /// Muscle, weight, proportions ~ N(0.5, macro_sd) truncated to
  /// [0.5 − macro_half_range, 0.5 + macro_half_range].
  double macro_sd = 0.15;
  double macro_half_range = 0.4;
  /// Height ~ N(0.5, height_sd) truncated to [0.5 − height_half_range, 0.5 + height_half_range].
  /// Narrower than the others because MakeHuman's height targets are extreme: at h = 0 / 1 a
  /// young woman is 1.22 m / 2.31 m tall (≈ 0.73 cm per 0.01 of h below 0.5, ≈ 1.45 cm above).
  /// With sd 0.05 the sampled adults (all variables and modifiers) measure 1.47–1.90 m, sd
  /// ≈ 7 cm per gender, means 1.63 m (women) and 1.74 m (men), as real adult populations.
  double height_sd = 0.05;
  double height_half_range = 0.18;
  /// Breast size and firmness (act on female subjects only) ~ N(0.5, breast_sd) truncated to
  /// [0.5 − macro_half_range, 0.5 + macro_half_range].
  double breast_sd = 0.15;
  /// Ethnic mix (african, asian, caucasian) ~ Dirichlet(alpha, alpha, alpha).
  double dirichlet_alpha = 1.0;
  /// Detail modifiers ~ N(0, modifier_sd) truncated to ±modifier_limit. A left/right pair
  /// (`group/l-…`, `group/r-…`) gets one value so that bodies stay symmetric.
  double modifier_sd = 0.1;
  double modifier_limit = 0.3;
  /// Groups whose detail modifiers are sampled (DESIGN §8).
  std::vector<std::string> modifier_groups = {"torso",  "hip",      "stomach", "buttocks",
                                              "breast", "armslegs", "measure"};
};

/// Throws InvalidInput naming the option that is out of range.
void validate(const PopulationOptions& options);

/// One adult subject. `detail_modifiers` are the modifier names that may get a random value
/// (the caller filters them by group, e.g. with population_modifiers). Deterministic for the
/// state of `rng`; the draws use only rng() bits (no std distributions, whose algorithms differ
/// between standard libraries), so a seed gives the same subject on every platform.
ShapeParameters sample_adult(std::mt19937_64& rng, const PopulationOptions& options,
                             const std::vector<std::string>& detail_modifiers);

/// The model's detail modifiers of options.modifier_groups, in the model's order.
std::vector<std::string> population_modifiers(const MakeHumanModel& model,
                                              const PopulationOptions& options);

/// `count` subjects from std::mt19937_64(seed), using population_modifiers(model, options).
std::vector<ShapeParameters> sample_population(int count, std::uint64_t seed,
                                               const MakeHumanModel& model,
                                               const PopulationOptions& options = {});

}  // namespace bodyshape
