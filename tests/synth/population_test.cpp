#include "bodyshape/synth/population.h"

#include <gtest/gtest.h>

#include <iostream>
#include <nlohmann/json.hpp>

#include "bodyshape/core/error.h"
#include "bodyshape/mesh/topology.h"
#include "synth_test_util.h"

namespace bodyshape {
namespace {

using testing::shared_makehuman_model;

TEST(Population, SameSeedSameSubjectsDifferentSeedDifferent) {
  const auto& model = shared_makehuman_model();
  const auto a = sample_population(20, 42, model);
  const auto b = sample_population(20, 42, model);
  const auto c = sample_population(20, 43, model);
  ASSERT_EQ(a.size(), 20u);
  EXPECT_EQ(nlohmann::json(a).dump(), nlohmann::json(b).dump());
  EXPECT_NE(nlohmann::json(a).dump(), nlohmann::json(c).dump());
  // Subjects differ from each other.
  EXPECT_NE(nlohmann::json(a[0]).dump(), nlohmann::json(a[1]).dump());
}

TEST(Population, ParametersFollowTheOptions) {
  const auto& model = shared_makehuman_model();
  const PopulationOptions o;
  const auto names = population_modifiers(model, o);
  EXPECT_GT(names.size(), 100u);
  const auto pop = sample_population(200, 2014, model, o);
  int males = 0;
  double muscle_mean = 0;
  for (const auto& s : pop) {
    const auto& m = s.macro;
    EXPECT_NO_THROW(validate(m));
    // Gender near 0 or 1 with a little spread.
    EXPECT_LT(std::min(m.gender, 1.0 - m.gender), 0.25);
    males += m.gender > 0.5;
    // Age 20–65 years.
    EXPECT_GE(age_years(m.age), 20.0 - 1e-9);
    EXPECT_LE(age_years(m.age), 65.0 + 1e-9);
    for (double v : {m.muscle, m.weight, m.proportions}) {
      EXPECT_GE(v, 0.1);
      EXPECT_LE(v, 0.9);
    }
    EXPECT_GE(m.height, 0.5 - o.height_half_range);
    EXPECT_LE(m.height, 0.5 + o.height_half_range);
    EXPECT_NEAR(m.african + m.asian + m.caucasian, 1.0, 1e-12);
    muscle_mean += m.muscle / 200.0;
    // Every modifier of the groups got a small value; left and right agree.
    EXPECT_EQ(s.modifiers.size(), names.size());
    for (const auto& [name, v] : s.modifiers) {
      EXPECT_LE(std::abs(v), o.modifier_limit);
      const auto slash = name.find('/');
      if (name.compare(slash + 1, 2, "l-") == 0) {
        std::string mirror = name;
        mirror[slash + 1] = 'r';
        ASSERT_TRUE(s.modifiers.count(mirror)) << mirror;
        EXPECT_EQ(s.modifiers.at(mirror), v);
      }
    }
  }
  // Loose statistical checks (fixed seed; the bounds are > 4 standard errors wide).
  EXPECT_GT(males, 70);
  EXPECT_LT(males, 130);
  EXPECT_NEAR(muscle_mean, 0.5, 0.05);
}

TEST(Population, BodiesAreFiniteWithPlausibleAdultHeights) {
  const auto& model = shared_makehuman_model();
  const auto pop = sample_population(200, 7, model);
  double lo = 10, hi = 0, sum_f = 0, sum_m = 0, sq_f = 0, sq_m = 0;
  int nf = 0, nm = 0;
  for (const auto& s : pop) {
    const Vertices V = model.shape(s);
    ASSERT_TRUE(V.topRows(kMakeHumanBodyVertexCount).allFinite());
    const double h = bounding_box(V.topRows(kMakeHumanBodyVertexCount)).extent().y();
    lo = std::min(lo, h);
    hi = std::max(hi, h);
    EXPECT_GE(h, 1.45);
    EXPECT_LE(h, 2.05);
    if (s.macro.gender > 0.5) {
      sum_m += h;
      sq_m += h * h;
      ++nm;
    } else {
      sum_f += h;
      sq_f += h * h;
      ++nf;
    }
  }
  std::cout << "[ measured ] 200 subjects: height " << lo << " .. " << hi << " m, mean female "
            << sum_f / nf << " m (sd " << std::sqrt(sq_f / nf - sum_f * sum_f / nf / nf) << ", n "
            << nf << "), mean male " << sum_m / nm << " m (sd "
            << std::sqrt(sq_m / nm - sum_m * sum_m / nm / nm) << ", n " << nm << ")\n";
  // Men are taller on average.
  EXPECT_GT(sum_m / nm, sum_f / nf + 0.05);
}

TEST(Population, InvalidOptionsAreRejected) {
  std::mt19937_64 rng(1);
  PopulationOptions o;
  o.min_age_years = 70;
  o.max_age_years = 60;
  EXPECT_THROW(sample_adult(rng, o, {}), InvalidInput);
  o = PopulationOptions{};
  o.dirichlet_alpha = 0;
  EXPECT_THROW(sample_adult(rng, o, {}), InvalidInput);
  o = PopulationOptions{};
  o.modifier_groups = {"no-such-group"};
  EXPECT_THROW(population_modifiers(shared_makehuman_model(), o), InvalidInput);
}

TEST(Population, DirichletMeanIsUniform) {
  // Dirichlet(α, α, α) has mean 1/3 per component; check over many draws (no modifiers).
  std::mt19937_64 rng(3);
  PopulationOptions o;
  o.dirichlet_alpha = 0.5;  // exercises the α < 1 branch of the gamma sampler
  double african = 0, asian = 0;
  const int n = 4000;
  for (int i = 0; i < n; ++i) {
    const auto s = sample_adult(rng, o, {});
    african += s.macro.african / n;
    asian += s.macro.asian / n;
  }
  // sd of one component is sqrt((1/3)(2/3)/(3α+1)) ≈ 0.30; standard error ≈ 0.005.
  EXPECT_NEAR(african, 1.0 / 3.0, 0.025);
  EXPECT_NEAR(asian, 1.0 / 3.0, 0.025);
}

}  // namespace
}  // namespace bodyshape
