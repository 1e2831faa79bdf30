// The paper's synthetic corruptions of an input frame (paper §6.3, "Synthetic motion sequences";
// DESIGN §9): Gaussian noise on the vertices, outliers along the normal, holes (patches removed).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "bodyshape/mesh/mesh.h"

namespace bodyshape {

/// What to corrupt. Each corruption is off at its zero value. Applied in the order holes,
/// Gaussian noise, outliers (see add_noise).
struct NoiseOptions {
  /// Gaussian noise: standard deviation σ as a fraction of the bounding-ball radius R (the ball
  /// about the bounding-box centre that contains every vertex). Isotropic in 3D: each coordinate
  /// of each vertex gets an independent N(0, σ²) offset, so the displacement length has RMS
  /// σ·√3. The paper uses "a variance of 5 % of the bounding ball radius"; a variance cannot be a
  /// length, so we read the fraction as σ (spec key `gaussian`, e.g. 0.01).
  double gaussian = 0.0;
  /// Outliers: probability that a vertex is moved along its unit normal (outwards) by a
  /// distance uniform in [0, outlier_magnitude · r], r the mean edge length. Paper: 1/50
  /// (spec key `outliers`, e.g. 0.02).
  double outliers = 0.0;
  /// Upper end of the outlier displacement in units of the mean edge length (paper: 4).
  double outlier_magnitude = 4.0;
  /// Number of holes: disc-like patches of faces removed around random seed vertices (the paper
  /// adds holes without saying how; spec key `holes`).
  int holes = 0;
  /// Radius of each hole: faces with a vertex within this graph-geodesic distance (Dijkstra on
  /// the edges) of the seed are removed; a fraction of R (spec key `hole_radius`). Default
  /// 0.04: about 4 cm on a standing adult (R ≈ 1 m), the size of an occluded patch.
  double hole_radius = 0.04;
  /// Seed of every random choice (std::mt19937_64).
  std::uint64_t seed = 0;

  bool any() const { return gaussian > 0 || outliers > 0 || holes > 0; }
};

/// Parse a `--noise` spec: comma-separated `key=value` pairs with keys gaussian, outliers, holes,
/// hole_radius (e.g. "gaussian=0.01,outliers=0.02,holes=5"); "" or "none" means no noise.
/// Throws InvalidInput naming the spec and the problem: unknown key, missing '=', a value that
/// is not a number (or not an integer for holes), negative or non-finite values, outliers > 1,
/// hole_radius = 0, a key given twice. `seed` is not part of the spec (the CLI's --seed).
NoiseOptions parse_noise_spec(const std::string& spec);

/// The spec of `options` (keys whose value is off are left out; "none" if nothing is on);
/// parse_noise_spec(noise_spec(o)) gives back o (except the seed).
std::string noise_spec(const NoiseOptions& options);

/// What add_noise did, measured, not assumed.
struct NoiseResult {
  Mesh mesh;                            ///< the corrupted mesh
  double bounding_radius = 0;           ///< R, m (of the input)
  double mean_edge_length = 0;          ///< r, m (of the input)
  double gaussian_sigma = 0;            ///< σ requested, m (= gaussian · R)
  double measured_sigma = 0;            ///< RMS of the applied per-coordinate offsets, m
  std::vector<int> outlier_vertices;    ///< indices in `mesh` of the displaced vertices
  std::vector<double> outlier_offsets;  ///< their displacement along the normal, m
  int holes_requested = 0;
  int holes_made = 0;  ///< patches actually removed (each adds one boundary loop)
  int faces_removed = 0;
  std::string message;  ///< empty, or why fewer holes than requested were made
  std::string summary() const;
};

/// Corrupt `mesh` (faces required). Order: (1) holes, each a patch around a random seed vertex
/// that stays clear (by 2 mean edge lengths) of existing boundaries and other holes, accepted
/// only if it adds exactly one boundary loop and does not split a component (so hole counts
/// are exact; up to 10·holes + 50 seeds are tried); unreferenced vertices are then dropped and
/// vertex indices change; (2) Gaussian noise on every remaining vertex; (3) outliers along the
/// input's normals (mesh.N if given, else area-weighted vertex normals). R and r are those of
/// the input. If the input has normals, the output's are recomputed from the corrupted
/// geometry. Deterministic for a given seed. Throws InvalidInput for bad options.
NoiseResult add_noise(const Mesh& mesh, const NoiseOptions& options);

}  // namespace bodyshape
