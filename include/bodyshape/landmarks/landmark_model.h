// The landmark Markov network of paper §4.1 (after Wuhrer et al. 2011), trained on a database of
// registered meshes: a node potential per landmark — a Gaussian over the geodesic disk-area
// descriptor at 20 radii — and an edge potential per tree edge — a Gaussian over the edge's
// length and direction in the space of rigidly aligned canonical forms.
#pragma once

#include <Eigen/Core>
#include <array>
#include <functional>
#include <vector>

#include "bodyshape/landmarks/landmarks.h"
#include "bodyshape/mesh/mesh.h"

namespace bodyshape {

/// A multivariate normal N(μ, Σ) with its precomputed inverse and log-determinant.
struct Gaussian {
  Eigen::VectorXd mean;
  Eigen::MatrixXd covariance;
  Eigen::MatrixXd precision;  ///< Σ⁻¹
  double log_det = 0;         ///< log |Σ|
  /// log N(x; μ, Σ) (natural log, with the normalising constant).
  double log_density(const Eigen::VectorXd& x) const;
};

/// Fits N to the rows of `samples` (#samples × d). The covariance is regularised by adding
/// `ridge` · (mean diagonal) to its diagonal, so it stays invertible with few samples (the paper
/// does not say how; a ridge of 1e-3 was chosen as small against the descriptors' variation).
Gaussian fit_gaussian(const Eigen::MatrixXd& samples, double ridge = 1e-3);

struct LandmarkModelOptions {
  /// Farthest-point sources of each training mesh's canonical form (DESIGN §4), ≥ 4: as many as
  /// prediction uses on a scan (LandmarkPredictionOptions); a third of the landmark stage's time
  /// of 300 at full resolution, for the same tracking (docs/RESULTS.md, "Step 1: label sets,
  /// potentials, descriptor sources").
  int canonical_landmarks = 50;
  double ridge = 1e-3;  ///< covariance regularisation of every Gaussian
  /// Node descriptors are measured on the training meshes Loop-subdivided until their mean edge
  /// is at most this (metres; 0 = on the meshes as they are, the paper's reading). Fast
  /// marching underestimates disks a few edges wide and a coarse mesh has cone points a scan
  /// lacks, so descriptors of a coarse template and of a dense scan disagree otherwise
  /// (docs/RESULTS.md, "Design decisions", "Step 1"). Scans coarser than this are
  /// subdivided the same way at prediction (LandmarkPredictionOptions::descriptor_max_edge).
  double descriptor_max_edge = 0.006;
  std::uint64_t seed = 0;
  /// Called after each training mesh (done, total) from the calling thread: the canonical forms
  /// make this the slow stage of training at full resolution (about a second per mesh).
  std::function<void(int done, int total)> progress;
};

/// The trained potentials.
struct LandmarkModel {
  Eigen::VectorXd radii;                         ///< 20 radii, metres (1..20 cm)
  std::array<Gaussian, kNumLandmarks> node;      ///< over descriptors (20-D)
  std::array<Gaussian, kNumLandmarks - 1> edge;  ///< over (length, direction) (4-D)
  /// Landmarks of the reference canonical form that every canonical form is aligned to.
  LandmarkPositions reference;
};

/// The rigid (rotation, optionally reflection, translation) alignment of `from` onto `to`
/// minimising Σ‖R a + t − b‖² (Kabsch/Procrustes). With `allow_reflection`, a reflection is
/// used when it fits better: a canonical form from MDS is defined up to one, and the landmark
/// labels keep left and right apart (DESIGN §4).
Eigen::Affine3d align_landmarks(const LandmarkPositions& from, const LandmarkPositions& to,
                                bool allow_reflection);

/// The 4-D edge feature of tree edge e: (length, unit direction) of l_b − l_a.
Eigen::Vector4d edge_feature(const LandmarkPositions& p, int e);

/// Trains on meshes in one topology with the template's landmark vertices. Node potentials from
/// every mesh's descriptors; edge potentials from the canonical forms aligned to the first
/// mesh's by the known landmarks.
LandmarkModel train_landmark_model(const std::vector<Mesh>& meshes,
                                   const std::array<int, kNumLandmarks>& landmark_vertex,
                                   const LandmarkModelOptions& options = {});

}  // namespace bodyshape
