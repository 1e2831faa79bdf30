// Landmark prediction (paper §5.1) at full resolution, per stage: the 14 × 200 geodesic disk
// descriptors of the node potentials, the frame's canonical form (landmark MDS) of the edge
// potentials, and the whole predict_landmarks. Frames: the MakeHuman hm08 body posed by a random
// 17-bone posture (13380 vertices; argument 0) and the same frame with every triangle split into
// four (53 k vertices; argument 1, a scan-like density of ~5 mm).
//
// BM_LandmarkPredict's second argument is the number of canonical-form sources (300: the
// default of DESIGN §4; 100: the cheaper option, see LandmarkPredictionOptions).
//
// Wall time (UseRealTime) and process CPU time (all threads, MeasureProcessCPUTime) are
// reported. The model is trained once on three posed copies of the body (300 canonical-form
// sources); its values do not change the cost.
#include <benchmark/benchmark.h>

#include <map>
#include <memory>
#include <numeric>

#include "../tests/fit/fit_fixtures.h"
#include "bodyshape/geodesic/canonical_form.h"
#include "bodyshape/geodesic/disk_area.h"
#include "bodyshape/geodesic/fast_marching.h"
#include "bodyshape/landmarks/landmark_model.h"
#include "bodyshape/landmarks/landmark_prediction.h"

namespace bodyshape {
namespace {

// Every triangle split into four at its edge midpoints (shared midpoints are shared vertices).
Mesh split_triangles(const Mesh& m) {
  std::map<std::pair<int, int>, int> mid;
  std::vector<Eigen::RowVector3d> extra;
  const int nv = static_cast<int>(m.V.rows());
  auto midpoint = [&](int a, int b) {
    const auto key = std::minmax(a, b);
    auto [it, fresh] =
        mid.try_emplace({key.first, key.second}, nv + static_cast<int>(extra.size()));
    if (fresh) extra.push_back(0.5 * (m.V.row(a) + m.V.row(b)));
    return it->second;
  };
  Faces F(4 * m.F.rows(), 3);
  for (Eigen::Index f = 0; f < m.F.rows(); ++f) {
    const int a = m.F(f, 0), b = m.F(f, 1), c = m.F(f, 2);
    const int ab = midpoint(a, b), bc = midpoint(b, c), ca = midpoint(c, a);
    F.row(4 * f) << a, ab, ca;
    F.row(4 * f + 1) << ab, b, bc;
    F.row(4 * f + 2) << ca, bc, c;
    F.row(4 * f + 3) << ab, bc, ca;
  }
  Mesh out;
  out.V.resize(nv + static_cast<Eigen::Index>(extra.size()), 3);
  out.V.topRows(nv) = m.V;
  for (size_t i = 0; i < extra.size(); ++i) out.V.row(nv + static_cast<Eigen::Index>(i)) = extra[i];
  out.F = F;
  return out;
}

struct Setup {
  LandmarkModel model;
  Mesh frame;
  LandmarkPositions previous;  ///< the frame's true landmarks moved by ~1 cm
  std::array<std::vector<int>, kNumLandmarks> labels;
  std::unique_ptr<FastMarching> fm;
};

const Setup& setup(int which) {
  static std::unique_ptr<Setup> cache[2];
  static std::unique_ptr<LandmarkModel> model;
  const RiggedTemplate& t = testing::makehuman_base_template();
  if (!model) {
    std::vector<Mesh> train;
    for (unsigned s = 0; s < 3; ++s) {
      Mesh m;
      m.V = pose_template(t, testing::random_test_posture(20 + s, 0.2));
      m.F = t.F;
      train.push_back(m);
    }
    model = std::make_unique<LandmarkModel>(train_landmark_model(train, t.landmark_vertex));
  }
  if (!cache[which]) {
    auto s = std::make_unique<Setup>();
    s->model = *model;
    Mesh m;
    m.V = pose_template(t, testing::random_test_posture(5, 0.2));
    m.F = t.F;
    for (int k = 0; k < kNumLandmarks; ++k)
      s->previous.row(k) = m.V.row(t.landmark_vertex[static_cast<size_t>(k)]) +
                           Eigen::RowVector3d(0.006, -0.004, 0.007);
    s->frame = which == 0 ? m : split_triangles(m);
    // The label sets of predict_landmarks: the 200 vertices nearest to each previous landmark.
    for (int k = 0; k < kNumLandmarks; ++k) {
      const Eigen::VectorXd d2 =
          (s->frame.V.rowwise() - s->previous.row(k)).rowwise().squaredNorm();
      std::vector<int> idx(static_cast<size_t>(s->frame.V.rows()));
      std::iota(idx.begin(), idx.end(), 0);
      std::partial_sort(idx.begin(), idx.begin() + 200, idx.end(),
                        [&](int a, int b) { return d2(a) < d2(b); });
      s->labels[static_cast<size_t>(k)].assign(idx.begin(), idx.begin() + 200);
    }
    s->fm = std::make_unique<FastMarching>(s->frame.V, s->frame.F);
    cache[which] = std::move(s);
  }
  return *cache[which];
}

void label(benchmark::State& state, const Setup& s) {
  state.SetLabel(std::to_string(s.frame.V.rows()) + " vertices");
}

void BM_LandmarkPredict(benchmark::State& state) {
  const Setup& s = setup(static_cast<int>(state.range(0)));
  LandmarkPredictionOptions o;
  o.canonical_landmarks = static_cast<int>(state.range(1));
  const bool paper = state.range(2) == 1;
  if (paper) o.use_paper_potentials();
  LandmarkPredictionResult r;
  double desc = 0, canon = 0, infer = 0;
  for (auto _ : state) {
    r = predict_landmarks(s.model, s.frame, s.previous, o);
    desc += r.descriptor_seconds;
    canon += r.canonical_seconds;
    infer += r.inference_seconds;
  }
  const double n = static_cast<double>(state.iterations());
  state.counters["descriptors_ms"] = 1000 * desc / n;
  state.counters["canonical_ms"] = 1000 * canon / n;
  state.counters["inference_ms"] = 1000 * infer / n;
  state.SetLabel(std::to_string(s.frame.V.rows()) + " vertices, " +
                 (paper ? "paper potentials" : "default potentials"));
}
BENCHMARK(BM_LandmarkPredict)
    ->ArgsProduct({{0, 1}, {300, 100}, {0, 1}})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->MeasureProcessCPUTime();

// Stage 1: node potentials, the descriptors of all 14 × 200 labels.
void BM_LandmarkDescriptors(benchmark::State& state) {
  const Setup& s = setup(static_cast<int>(state.range(0)));
  std::vector<int> all;
  for (const auto& l : s.labels) all.insert(all.end(), l.begin(), l.end());
  for (auto _ : state) benchmark::DoNotOptimize(disk_area_descriptors(*s.fm, all, s.model.radii));
  label(state, s);
}
BENCHMARK(BM_LandmarkDescriptors)
    ->DenseRange(0, 1)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->MeasureProcessCPUTime();

// Stage 2: the canonical form with every vertex embedded (300 sources).
void BM_LandmarkCanonicalForm(benchmark::State& state) {
  const Setup& s = setup(static_cast<int>(state.range(0)));
  for (auto _ : state) benchmark::DoNotOptimize(canonical_form(*s.fm));
  label(state, s);
}
BENCHMARK(BM_LandmarkCanonicalForm)
    ->DenseRange(0, 1)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->MeasureProcessCPUTime();

}  // namespace
}  // namespace bodyshape
