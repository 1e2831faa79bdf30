// Farthest-point sampling and the average geodesic distance (paper §4.2, DESIGN §5).
#include "bodyshape/geodesic/sampling.h"

#include <algorithm>
#include <limits>
#include <random>
#include <string>

#include "bodyshape/core/error.h"

namespace bodyshape {

FarthestPointResult farthest_point_sampling(FastMarching& fm, const FarthestPointOptions& options) {
  const int nv = fm.num_vertices();
  if (options.count < 1 || options.count > nv) {
    throw InvalidInput("farthest_point_sampling: count " + std::to_string(options.count) +
                       " must be in 1.." + std::to_string(nv));
  }
  if (options.start_vertex < -1 || options.start_vertex >= nv) {
    throw InvalidInput("farthest_point_sampling: start_vertex " +
                       std::to_string(options.start_vertex) + " outside 0.." +
                       std::to_string(nv - 1));
  }
  constexpr double kInf = std::numeric_limits<double>::infinity();
  FarthestPointResult r;
  r.samples.reserve(static_cast<size_t>(options.count));
  r.radius.reserve(static_cast<size_t>(options.count));
  r.distance = Eigen::VectorXd::Constant(nv, kInf);
  r.nearest = Eigen::VectorXi::Constant(nv, -1);

  int next = options.start_vertex;
  if (next < 0) {
    std::mt19937_64 rng(options.seed);
    next = static_cast<int>(std::uniform_int_distribution<int>(0, nv - 1)(rng));
  }
  double next_radius = kInf;
  FastMarchingOptions mo;
  mo.prune_at = std::span<const double>(r.distance.data(), static_cast<size_t>(nv));
  for (int i = 0; i < options.count; ++i) {
    r.samples.push_back(next);
    r.radius.push_back(next_radius);
    // March only where the new sample improves on the current distance (its Voronoi cell).
    fm.march(std::span<const int>(&next, 1), {}, mo);
    const auto d = fm.distances();
    for (int v : fm.reached()) {
      if (d[static_cast<size_t>(v)] < r.distance[v]) {
        r.distance[v] = d[static_cast<size_t>(v)];
        r.nearest[v] = i;
      }
    }
    // The farthest vertex (lowest index among ties; unreached vertices first, as +inf).
    Eigen::Index arg = 0;
    next_radius = r.distance.maxCoeff(&arg);
    next = static_cast<int>(arg);
  }
  return r;
}

AverageGeodesicResult average_geodesic_distance(FastMarching& fm,
                                                const AverageGeodesicOptions& options) {
  const int nv = fm.num_vertices();
  if (options.num_sources < 1) {
    throw InvalidInput("average_geodesic_distance: num_sources must be >= 1 (got " +
                       std::to_string(options.num_sources) + ")");
  }
  if (nv == 0) throw InvalidInput("average_geodesic_distance: the mesh has no vertices");
  FarthestPointOptions fo;
  fo.count = std::min(options.num_sources, nv);
  fo.seed = options.seed;
  const FarthestPointResult fps = farthest_point_sampling(fm, fo);
  const int k = fo.count;

  AverageGeodesicResult r;
  r.sources = fps.samples;
  r.source_mean.assign(static_cast<size_t>(k), 0.0);
  r.source_weight.assign(static_cast<size_t>(k), 0.0);
  for (int v = 0; v < nv; ++v)
    if (fps.nearest[v] >= 0) r.source_weight[static_cast<size_t>(fps.nearest[v])] += 1.0 / nv;

#pragma omp parallel if (k > 1)
  {
    FastMarching local = fm;
#pragma omp for schedule(dynamic, 1)
    for (int i = 0; i < k; ++i) {
      local.march(r.sources[static_cast<size_t>(i)]);
      // Sum in acceptance order: deterministic whatever the thread count.
      double sum = 0;
      const auto d = local.distances();
      for (int v : local.reached()) sum += d[static_cast<size_t>(v)];
      r.source_mean[static_cast<size_t>(i)] = sum / static_cast<double>(local.reached().size());
    }
  }
  double wsum = 0, mean = 0;
  for (int i = 0; i < k; ++i) {
    mean += r.source_weight[static_cast<size_t>(i)] * r.source_mean[static_cast<size_t>(i)];
    wsum += r.source_weight[static_cast<size_t>(i)];
  }
  r.mean = wsum > 0 ? mean / wsum : 0.0;
  return r;
}

}  // namespace bodyshape
