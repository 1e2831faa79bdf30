#include "bodyshape/landmarks/landmark_prediction.h"

#include <algorithm>
#include <chrono>
#include <limits>
#include <numeric>
#include <sstream>

#include "bodyshape/core/error.h"
#include "bodyshape/geodesic/canonical_form.h"
#include "bodyshape/geodesic/disk_area.h"
#include "bodyshape/geodesic/fast_marching.h"
#include "bodyshape/mesh/topology.h"

namespace bodyshape {

std::string LandmarkPredictionResult::summary() const {
  std::ostringstream s;
  s << "landmarks predicted, log potential " << log_potential << ", " << seconds << " s";
  return s.str();
}

LandmarkPredictionResult predict_landmarks(const LandmarkModel& model, const Mesh& frame,
                                           const LandmarkPositions& previous,
                                           const LandmarkPredictionOptions& o) {
  const auto t0 = std::chrono::steady_clock::now();
  if (frame.V.rows() == 0 || frame.F.rows() == 0)
    throw InvalidInput("landmark prediction: empty frame");
  if (!previous.allFinite())
    throw InvalidInput("landmark prediction: non-finite previous landmarks");
  if (o.labels < 1) throw InvalidInput("landmark prediction: need at least one label per landmark");
  // Work on the connected component nearest to the previous landmarks (scans may carry specks).
  int count = 0;
  const Eigen::VectorXi comp = connected_components(frame.F, frame.V.rows(), &count);
  Eigen::Index seed_vertex = 0;
  (frame.V.rowwise() - previous.row(1)).rowwise().squaredNorm().minCoeff(&seed_vertex);
  std::vector<int> keep;
  for (Eigen::Index f = 0; f < frame.F.rows(); ++f) {
    if (comp(frame.F(f, 0)) == comp(seed_vertex)) keep.push_back(static_cast<int>(f));
  }
  std::vector<int> old_index;
  const Mesh m = submesh(frame, keep, &old_index);
  const int L = std::min<int>(o.labels, static_cast<int>(m.V.rows()));

  // Label sets (paper §5.1): the L vertices nearest to each previous landmark.
  std::array<std::vector<int>, kNumLandmarks> labels;
  for (int k = 0; k < kNumLandmarks; ++k) {
    const Eigen::VectorXd d2 = (m.V.rowwise() - previous.row(k)).rowwise().squaredNorm();
    std::vector<int> idx(static_cast<size_t>(m.V.rows()));
    std::iota(idx.begin(), idx.end(), 0);
    std::partial_sort(idx.begin(), idx.begin() + L, idx.end(),
                      [&](int a, int b) { return d2(a) < d2(b); });
    labels[static_cast<size_t>(k)].assign(idx.begin(), idx.begin() + L);
  }
  // Node potentials: log N(descriptor) at every label.
  const FastMarching fm(m.V, m.F);
  std::array<Eigen::VectorXd, kNumLandmarks> node;
  for (int k = 0; k < kNumLandmarks; ++k) {
    const Eigen::MatrixXd D =
        disk_area_descriptors(fm, labels[static_cast<size_t>(k)], model.radii);
    node[static_cast<size_t>(k)].resize(L);
    for (int i = 0; i < L; ++i)
      node[static_cast<size_t>(k)](i) =
          model.node[static_cast<size_t>(k)].log_density(D.row(i).transpose());
  }
  // Edge potentials: the frame's canonical form aligned to the training canonical space by the
  // previous landmarks (their nearest vertices: the first label of each set).
  CanonicalFormOptions co;
  co.num_landmarks = std::min<int>(o.canonical_landmarks, static_cast<int>(m.V.rows()));
  co.seed = o.seed;
  const CanonicalFormResult cf = canonical_form(fm, co);
  LandmarkPositions prev_canon;
  for (int k = 0; k < kNumLandmarks; ++k)
    prev_canon.row(k) = cf.V.row(labels[static_cast<size_t>(k)][0]);
  const Eigen::Affine3d T = align_landmarks(prev_canon, model.reference, true);
  auto canon = [&](int v) -> Eigen::Vector3d { return T * cf.V.row(v).transpose(); };

  // Exact max-product (Viterbi) on the tree in log space, rooted at head_top (node 0): the tree
  // edges are listed parent first in kLandmarkTree, so a reverse sweep visits children first.
  std::array<Eigen::VectorXd, kNumLandmarks> belief = node;
  std::array<Eigen::MatrixXi, kNumLandmarks - 1> back;  // back[e](parent label) = best child label
  for (int e = kNumLandmarks - 2; e >= 0; --e) {
    const auto [p, c] = kLandmarkTree[static_cast<size_t>(e)];
    const Gaussian& g = model.edge[static_cast<size_t>(e)];
    Eigen::VectorXd msg(L);
    back[static_cast<size_t>(e)].resize(L, 1);
#pragma omp parallel for schedule(static)
    for (int i = 0; i < L; ++i) {
      const Eigen::Vector3d a = canon(labels[static_cast<size_t>(p)][static_cast<size_t>(i)]);
      double best = -std::numeric_limits<double>::infinity();
      int arg = 0;
      for (int j = 0; j < L; ++j) {
        const Eigen::Vector3d d = canon(labels[static_cast<size_t>(c)][static_cast<size_t>(j)]) - a;
        const double len = d.norm();
        Eigen::Vector4d f;
        f << len, len > 0 ? Eigen::Vector3d(d / len) : Eigen::Vector3d::Zero();
        const double v = g.log_density(f) + belief[static_cast<size_t>(c)](j);
        if (v > best) {
          best = v;
          arg = j;
        }
      }
      msg(i) = best;
      back[static_cast<size_t>(e)](i, 0) = arg;
    }
    belief[static_cast<size_t>(p)] += msg;
  }
  std::array<int, kNumLandmarks> choice{};
  Eigen::Index root = 0;
  LandmarkPredictionResult r;
  r.log_potential = belief[0].maxCoeff(&root);
  choice[0] = static_cast<int>(root);
  for (int e = 0; e < kNumLandmarks - 1; ++e) {
    const auto [p, c] = kLandmarkTree[static_cast<size_t>(e)];
    choice[static_cast<size_t>(c)] =
        back[static_cast<size_t>(e)](choice[static_cast<size_t>(p)], 0);
  }
  for (int k = 0; k < kNumLandmarks; ++k) {
    const int v =
        labels[static_cast<size_t>(k)][static_cast<size_t>(choice[static_cast<size_t>(k)])];
    r.vertex[static_cast<size_t>(k)] = old_index[static_cast<size_t>(v)];
    r.landmarks.row(k) = m.V.row(v);
  }
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return r;
}

}  // namespace bodyshape
