// Farthest-point sampling on a mesh by fast marching, and the scale s of the posture-invariant
// shape space: the average geodesic distance between vertex pairs (paper §4.2, DESIGN §5).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "bodyshape/geodesic/fast_marching.h"

namespace bodyshape {

struct FarthestPointOptions {
  /// Number of samples to pick (>= 1, <= #V).
  int count = 300;
  /// First sample; -1 draws it uniformly from the vertices with std::mt19937_64(seed).
  int start_vertex = -1;
  /// Seed of the first sample when start_vertex is -1.
  std::uint64_t seed = 0;
};

struct FarthestPointResult {
  /// `count` vertex indices in selection order; samples[i+1] is the vertex farthest (geodesic)
  /// from samples[0..i]. Vertices unreachable from all samples so far count as infinitely far,
  /// so every connected component gets a sample before any gets a second one.
  std::vector<int> samples;
  /// radius[i] = distance (m) of samples[i] to samples[0..i-1] when it was picked (+inf for the
  /// first): the covering radius of the first i samples, non-increasing in i.
  std::vector<double> radius;
  /// #V distance (m) to the nearest sample (+inf where no sample is reachable).
  Eigen::VectorXd distance;
  /// #V index into `samples` of the nearest sample (its Voronoi cell; -1 if unreachable).
  Eigen::VectorXi nearest;
};

/// Farthest-point sampling (greedy k-center): each new sample marches only the region where
/// it is nearer than the previous samples (FastMarchingOptions::prune_at, the new Voronoi cell),
/// so the whole sampling costs about as much as a few full marches. Reuses fm's buffers.
FarthestPointResult farthest_point_sampling(FastMarching& fm,
                                            const FarthestPointOptions& options = {});

struct AverageGeodesicOptions {
  /// Number of farthest-point sources the mean is estimated from (>= 1; capped at #V).
  int num_sources = 64;
  /// Seed of the first farthest-point source.
  std::uint64_t seed = 0;
};

struct AverageGeodesicResult {
  /// Estimated mean geodesic distance (m) over ordered pairs of vertices (u, v) that are
  /// connected; every vertex weighs the same (the paper: "between any two vertices").
  double mean = 0;
  std::vector<int> sources;           ///< the farthest-point sources
  std::vector<double> source_mean;    ///< per source, mean distance (m) to the vertices it reaches
  std::vector<double> source_weight;  ///< per source, fraction of vertices in its Voronoi cell
};

/// Scale s of the shape space (paper §4.2: "the average geodesic distance between any two
/// vertices ... computed using the fast marching technique"; DESIGN §5: estimated from
/// farthest-point sources). Estimator: for k farthest-point sources s_i, full marches give the
/// exact vertex mean m_i = mean_v d(s_i, v); the outer mean over u is a quadrature with the
/// sources as nodes and their Voronoi cells as weights, s = Σ_i (n_i / #V) m_i, n_i = vertices
/// nearest to s_i. This is vertex-weighted like the paper's definition (not area-weighted: on a
/// registered mesh every vertex is a corresponding body point, so the vertex mean is what stays
/// comparable across the database). The Voronoi weights keep the estimate within a fraction of
/// a percent of the exact all-pairs mean even where the vertex density is strongly uneven and
/// an unweighted source mean is several percent off (tests/geodesic/sampling_test.cpp).
/// The k full marches run in parallel (one FastMarching copy per thread).
AverageGeodesicResult average_geodesic_distance(FastMarching& fm,
                                                const AverageGeodesicOptions& options = {});

}  // namespace bodyshape
