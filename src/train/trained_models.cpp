#include "bodyshape/train/trained_models.h"

#include <exception>

#include "bodyshape/core/error.h"
#include "bodyshape/io/atomic_file.h"
#include "bodyshape/synth/database.h"
#include "bodyshape/train/sscape_train.h"

namespace bodyshape {

namespace fs = std::filesystem;
using json = nlohmann::json;

namespace {

// The caller's key with the model file formats: a cache of another format is trained again.
json full_key(const TrainedModelsOptions& o) {
  json key = o.key;
  key["model_formats"] = {Model::kFormatVersion, SscapeModelFile::kFormatVersion};
  return key;
}

bool cache_holds(const TrainedModelsOptions& o, const TrainedModels& m) {
  if (o.cache.empty()) return false;
  const fs::path key = o.cache / "key.json";
  if (!fs::exists(key) || !fs::exists(m.ours_file)) return false;
  if (o.sscape && !fs::exists(m.sscape_file)) return false;
  try {
    return json::parse(read_text_file(key)) == full_key(o);
  } catch (const std::exception&) {
    return false;  // unreadable or another run's half-written key: train again
  }
}

// The trainer's progress with its method's name in front of every stage.
TrainOptions labelled(const TrainOptions& to, const std::string& method) {
  TrainOptions t = to;
  if (to.progress)
    t.progress = [p = to.progress, method](const std::string& stage, int done, int total) {
      p(method + ": " + stage, done, total);
    };
  return t;
}

}  // namespace

TrainedModels train_models(const std::function<const Database&()>& database,
                           const TrainedModelsOptions& o) {
  TrainedModels m;
  if (!o.cache.empty()) {
    m.ours_file = o.cache / "ours.npz";
    if (o.sscape) m.sscape_file = o.cache / "sscape.npz";
  }
  if (cache_holds(o, m)) {
    m.cached = true;
    m.ours = read_model(m.ours_file);
    if (o.sscape) {
      m.sscape = read_sscape_model(m.sscape_file);
      if (m.sscape->topology != m.ours.topology)
        throw InvalidInput("cached models in " + o.cache.string() + " disagree in topology");
    }
    return m;
  }
  const Database& db = database();
  TrainResult tr = train_model(db, labelled(o.train, "ours"));
  m.ours_summary = tr.summary();  // before the move: it describes the model
  m.ours = std::move(tr.model);
  m.ours_seconds = tr.seconds;
  if (o.sscape) {
    SscapeTrainResult st = train_sscape_model(db, labelled(o.train, "sscape"));
    m.sscape_summary = st.summary();
    m.sscape = std::move(st.model);
    m.sscape_seconds = st.seconds;
  }
  if (!o.cache.empty()) {
    fs::create_directories(o.cache);
    write_model(m.ours, m.ours_file);
    if (m.sscape) write_sscape_model(*m.sscape, m.sscape_file);
    write_text_atomic(o.cache / "key.json",
                      full_key(o).dump(2) + "\n");  // last: marks them complete
  }
  return m;
}

}  // namespace bodyshape
