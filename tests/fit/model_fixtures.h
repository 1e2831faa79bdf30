// A small trained model and held-out test subjects for the fitting tests: a database of
// generated subjects in the 1605-vertex proxy topology, trained once per test build and cached
// on disk (every test runs in its own process under ctest).
#pragma once

#include <filesystem>

#include "bodyshape/model/model.h"
#include "bodyshape/model/sscape_model.h"
#include "bodyshape/synth/subject.h"

namespace bodyshape::testing {

/// The MakeHuman factory of the tests (loaded once per process).
const BodyFactory& test_factory();

/// A model trained on 8 subjects × 3 postures (seed 11) in proxy:female1605, cached under the
/// system temp folder keyed by this test binary's size and modification time.
const Model& proxy_test_model();

/// The S-SCAPE baseline (train_sscape_model, default options: 97 % of the variance) trained on
/// the same database as proxy_test_model(), cached the same way.
const SscapeModelFile& proxy_test_sscape_model();

/// Writes that database (8 subjects × 3 postures, seed 11, proxy:female1605) to `out`.
void generate_proxy_test_database(const std::filesystem::path& out);

/// The same database (8 subjects × 3 postures, seed 11) at full resolution (the hm08 body, 13380
/// vertices) and a model trained on it (150 canonical-form sources, as proxy_test_model()),
/// cached the same way. Training takes about a minute on the shared 2-core machine.
const Model& full_test_model();

}  // namespace bodyshape::testing
