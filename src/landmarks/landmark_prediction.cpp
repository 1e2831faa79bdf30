#include "bodyshape/landmarks/landmark_prediction.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <numbers>
#include <numeric>
#include <optional>
#include <sstream>
#include <string>

#include "bodyshape/core/error.h"
#include "bodyshape/geodesic/canonical_form.h"
#include "bodyshape/geodesic/disk_area.h"
#include "bodyshape/geodesic/fast_marching.h"
#include "bodyshape/mesh/simplify.h"
#include "bodyshape/mesh/subdivision.h"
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
  if (o.max_frame_vertices != 0 && o.max_frame_vertices < 100)
    throw InvalidInput("landmark prediction: max_frame_vertices must be 0 or at least 100, not " +
                       std::to_string(o.max_frame_vertices));
  if (!(o.motion_sigma >= 0) || !(o.node_weight >= 0) || !(o.edge_weight >= 0))
    throw InvalidInput(
        "landmark prediction: the motion prior's sigma and the potentials' weights must be >= 0");
  // Work on the connected component nearest to the previous landmarks (scans may carry specks).
  int count = 0;
  const Eigen::VectorXi comp = connected_components(frame.F, frame.V.rows(), &count);
  Eigen::Index seed_vertex = 0;
  (frame.V.rowwise() - previous.row(1)).rowwise().squaredNorm().minCoeff(&seed_vertex);
  std::vector<int> keep;
  for (Eigen::Index f = 0; f < frame.F.rows(); ++f) {
    if (comp(frame.F(f, 0)) == comp(seed_vertex)) keep.push_back(static_cast<int>(f));
  }
  std::vector<int> old_index;  // per vertex of m, its index in `frame`
  Mesh m = submesh(frame, keep, &old_index);
  if (o.max_frame_vertices > 0 && m.V.rows() > o.max_frame_vertices) {
    const SimplifyResult d = simplify(m, o.max_frame_vertices);
    std::vector<int> in_frame(static_cast<size_t>(d.source_vertex.size()));
    for (Eigen::Index i = 0; i < d.source_vertex.size(); ++i)
      in_frame[size_t(i)] = old_index[size_t(d.source_vertex(i))];
    m = d.mesh;
    old_index.swap(in_frame);
  }
  LandmarkPredictionResult r;
  using Clock = std::chrono::steady_clock;
  auto t_stage = Clock::now();
  auto lap = [&t_stage]() {
    const auto now = Clock::now();
    const double s = std::chrono::duration<double>(now - t_stage).count();
    t_stage = now;
    return s;
  };
  const FastMarching fm(m.V, m.F);
  // Descriptors on the smooth surface, as in training (subdivision keeps the vertex indices).
  std::optional<FastMarching> fine;
  const bool use_nodes = o.node_weight != 0;
  if (use_nodes && o.descriptor_max_edge > 0 && mean_edge_length(m.V, m.F) > o.descriptor_max_edge)
    fine.emplace(loop_subdivide_to(m, o.descriptor_max_edge));

  // Edge potentials need the frame's canonical form, aligned to the training canonical space by
  // the previous landmarks (their nearest vertices). Landmark MDS places every vertex from its
  // own distances to the sources, so embedding all vertices costs little beyond the marches.
  const bool use_edges = o.edge_weight != 0;
  CanonicalFormResult cf;
  Eigen::Affine3d T = Eigen::Affine3d::Identity();
  if (use_edges) {
    CanonicalFormOptions co;
    co.num_landmarks = std::min<int>(o.canonical_landmarks, static_cast<int>(m.V.rows()));
    co.seed = o.seed;
    cf = canonical_form(fm, co);
    LandmarkPositions prev_canon;
    for (int k = 0; k < kNumLandmarks; ++k) {
      Eigen::Index v = 0;
      (m.V.rowwise() - previous.row(k)).rowwise().squaredNorm().minCoeff(&v);
      prev_canon.row(k) = cf.V.row(v);
    }
    T = align_landmarks(prev_canon, model.reference, true);
  }
  r.canonical_seconds = lap();

  // Node potentials, computed once per vertex (label sets of nearby landmarks overlap).
  std::vector<Eigen::Index> desc_row(static_cast<size_t>(m.V.rows()), -1);
  double desc_seconds = 0;
  Eigen::MatrixXd desc(0, model.radii.size());
  auto ensure_descriptors = [&](const std::array<std::vector<int>, kNumLandmarks>& labels) {
    std::vector<int> todo;
    for (const auto& l : labels) {
      for (int v : l) {
        if (desc_row[static_cast<size_t>(v)] < 0) {
          desc_row[static_cast<size_t>(v)] = desc.rows() + static_cast<Eigen::Index>(todo.size());
          todo.push_back(v);
        }
      }
    }
    if (todo.empty()) return;
    const auto t = Clock::now();
    const Eigen::MatrixXd D = disk_area_descriptors(fine ? *fine : fm, todo, model.radii);
    desc_seconds += std::chrono::duration<double>(Clock::now() - t).count();
    desc.conservativeResize(desc.rows() + D.rows(), Eigen::NoChange);
    desc.bottomRows(D.rows()) = D;
  };

  // Exact max-product (Viterbi) on the tree in log space, rooted at head_top (node 0): the tree
  // edges are listed parent first in kLandmarkTree, so a reverse sweep visits children first.
  const double prior = o.motion_sigma > 0 ? 0.5 / (o.motion_sigma * o.motion_sigma) : 0.0;
  auto infer = [&](const std::array<std::vector<int>, kNumLandmarks>& labels,
                   std::array<int, kNumLandmarks>& vertex) {
    if (use_nodes) ensure_descriptors(labels);
    std::array<Eigen::VectorXd, kNumLandmarks> belief;
    std::array<std::vector<Eigen::Vector3d>, kNumLandmarks> canon;  // aligned, per label
    for (int k = 0; k < kNumLandmarks; ++k) {
      const auto& l = labels[static_cast<size_t>(k)];
      belief[static_cast<size_t>(k)].resize(static_cast<Eigen::Index>(l.size()));
      canon[static_cast<size_t>(k)].resize(l.size());
      for (size_t i = 0; i < l.size(); ++i) {
        const double node =
            use_nodes
                ? o.node_weight * model.node[static_cast<size_t>(k)].log_density(
                                      desc.row(desc_row[static_cast<size_t>(l[i])]).transpose())
                : 0.0;
        belief[static_cast<size_t>(k)](static_cast<Eigen::Index>(i)) =
            node - prior * (m.V.row(l[i]) - previous.row(k)).squaredNorm();
        if (use_edges) canon[static_cast<size_t>(k)][i] = T * cf.V.row(l[i]).transpose();
      }
    }
    std::array<Eigen::VectorXi, kNumLandmarks - 1> back;  // back[e](parent label) = child label
    for (int e = kNumLandmarks - 2; e >= 0; --e) {
      const auto [p, c] = kLandmarkTree[static_cast<size_t>(e)];
      const Gaussian& g = model.edge[static_cast<size_t>(e)];
      if (g.mean.size() != 4 || g.precision.rows() != 4 || g.precision.cols() != 4)
        throw InvalidInput("landmark prediction: edge potential " + std::to_string(e) +
                           " is not a 4-D Gaussian");
      // Gaussian::log_density with fixed-size algebra (the same formula, no allocation).
      const Eigen::Vector4d mu = g.mean;
      const Eigen::Matrix4d P = g.precision;
      const double norm_const = g.log_det + 4 * std::log(2 * std::numbers::pi);
      const auto& ca = canon[static_cast<size_t>(p)];
      const auto& cc = canon[static_cast<size_t>(c)];
      const Eigen::VectorXd& bc = belief[static_cast<size_t>(c)];
      const auto np = static_cast<int>(ca.size()), nc = static_cast<int>(cc.size());
      Eigen::VectorXd msg(np);
      back[static_cast<size_t>(e)].resize(np);
      if (!use_edges) {  // the child's best label, whatever the parent's
        Eigen::Index j = 0;
        msg.setConstant(bc.maxCoeff(&j));
        back[static_cast<size_t>(e)].setConstant(static_cast<int>(j));
        belief[static_cast<size_t>(p)] += msg;
        continue;
      }
#pragma omp parallel for schedule(static)
      for (int i = 0; i < np; ++i) {
        const Eigen::Vector3d a = ca[static_cast<size_t>(i)];
        double best = -std::numeric_limits<double>::infinity();
        int arg = 0;
        for (int j = 0; j < nc; ++j) {
          const Eigen::Vector3d d = cc[static_cast<size_t>(j)] - a;
          const double len = d.norm();
          Eigen::Vector4d f;
          f << len, len > 0 ? Eigen::Vector3d(d / len) : Eigen::Vector3d::Zero();
          const Eigen::Vector4d x = f - mu;
          const double v = -0.5 * o.edge_weight * (x.dot(P * x) + norm_const) + bc(j);
          if (v > best) {
            best = v;
            arg = j;
          }
        }
        msg(i) = best;
        back[static_cast<size_t>(e)](i) = arg;
      }
      belief[static_cast<size_t>(p)] += msg;
    }
    std::array<int, kNumLandmarks> choice{};
    Eigen::Index root = 0;
    const double log_potential = belief[0].maxCoeff(&root);
    choice[0] = static_cast<int>(root);
    for (int e = 0; e < kNumLandmarks - 1; ++e) {
      const auto [p, c] = kLandmarkTree[static_cast<size_t>(e)];
      choice[static_cast<size_t>(c)] = back[static_cast<size_t>(e)](choice[static_cast<size_t>(p)]);
    }
    for (int k = 0; k < kNumLandmarks; ++k)
      vertex[static_cast<size_t>(k)] =
          labels[static_cast<size_t>(k)][static_cast<size_t>(choice[static_cast<size_t>(k)])];
    return log_potential;
  };

  // Label sets (paper §5.1): the L vertices nearest to each previous landmark. (Spreading the
  // same L labels over a larger ball was measured worse: more wrong candidates for the same
  // potentials; docs/RESULTS.md, "Design decisions".)
  const int L = std::min<int>(o.labels, static_cast<int>(m.V.rows()));
  std::array<std::vector<int>, kNumLandmarks> labels;
  for (int k = 0; k < kNumLandmarks; ++k) {
    const Eigen::VectorXd d2 = (m.V.rowwise() - previous.row(k)).rowwise().squaredNorm();
    std::vector<int> idx(static_cast<size_t>(m.V.rows()));
    std::iota(idx.begin(), idx.end(), 0);
    std::partial_sort(idx.begin(), idx.begin() + L, idx.end(),
                      [&](int a, int b) { return d2(a) < d2(b); });
    labels[static_cast<size_t>(k)].assign(idx.begin(), idx.begin() + L);
  }
  std::array<int, kNumLandmarks> vertex{};
  r.log_potential = infer(labels, vertex);
  for (int k = 0; k < kNumLandmarks; ++k) {
    const int v = vertex[static_cast<size_t>(k)];
    r.vertex[static_cast<size_t>(k)] = old_index[static_cast<size_t>(v)];
    r.landmarks.row(k) = m.V.row(v);
  }
  r.descriptor_seconds = desc_seconds;
  r.inference_seconds = lap() - desc_seconds;
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return r;
}

}  // namespace bodyshape
