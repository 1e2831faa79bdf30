// Small trained models for the fitting tests: databases of generated subjects, trained once per
// test build by train_models (train/trained_models.h) and cached on disk (every test runs in its
// own process under ctest).
#pragma once

#include <filesystem>

#include "bodyshape/model/model.h"
#include "bodyshape/model/sscape_model.h"
#include "bodyshape/synth/subject.h"

namespace bodyshape::testing {

/// A folder for what the tests train, under the system temp folder, keyed by this test binary's
/// size and modification time so that nothing cached outlives the code that made it.
std::filesystem::path test_cache_dir();

/// The MakeHuman factory of the tests (loaded once per process).
const BodyFactory& test_factory();

/// A model trained on 8 subjects × 3 postures (seed 11) in proxy:female1605, cached in
/// test_cache_dir().
const Model& proxy_test_model();

/// The S-SCAPE baseline (train_sscape_model, default options: 97 % of the variance) trained with
/// proxy_test_model() on its database, cached with it.
const SscapeModelFile& proxy_test_sscape_model();

/// Writes that database (8 subjects × 3 postures, seed 11, proxy:female1605) to `out`.
void generate_proxy_test_database(const std::filesystem::path& out);

/// A model for sequence tracking like `bodyshape bench fit`'s: 12 subjects × 3 postures (seed
/// 1007), proxy:female1605, default training options; cached the same way. The landmark Markov network gains from the larger database (31-frame squat:
/// predicted landmarks 30.6 mm with proxy_test_model(), docs/RESULTS.md).
const Model& tracking_test_model();

/// The same database (8 subjects × 3 postures, seed 11) at full resolution (the hm08 body, 13380
/// vertices) and a model trained on it, cached the same way.
const Model& full_test_model();

}  // namespace bodyshape::testing
