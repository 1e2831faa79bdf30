#include "train/train_fixtures.h"

namespace bodyshape::testing {

TrainOptions small_train_options() {
  TrainOptions o;
  o.assets_dir = makehuman_dir();
  return o;
}

const SmallTrainedModel& small_trained_model() {
  static const std::unique_ptr<SmallTrainedModel> f = [] {
    auto x = std::make_unique<SmallTrainedModel>();
    x->factory = std::make_unique<BodyFactory>(makehuman_dir());
    DatabaseOptions o;
    o.out = x->dir / "db";
    o.subjects = 4;
    o.postures = 3;
    o.seed = 5;
    o.resolution = "proxy:female1605";
    generate_database(*x->factory, o);
    x->db = read_database(o.out);
    x->trained = train_model(x->db, small_train_options());
    x->model_file = x->dir / "model.npz";
    write_model(x->trained.model, x->model_file);
    return x;
  }();
  return *f;
}

}  // namespace bodyshape::testing
