// Landmark prediction on frame F_i of a sequence (paper §5.1): label sets are the vertices of
// F_i nearest to each landmark of F_{i−1}; exact max-product inference on the landmark tree
// with the trained node and edge potentials picks one label per landmark.
#pragma once

#include <string>

#include "bodyshape/landmarks/landmark_model.h"

namespace bodyshape {

struct LandmarkPredictionOptions {
  int labels = 200;  ///< label set size per landmark (paper §5.1: 200)
  /// Sources of the frame's canonical form (DESIGN §4: a few hundred). Its cost is one full
  /// fast march per source; the tracking error is flat from 300 down to 25 sources
  /// (docs/RESULTS.md, "Step 1: label sets, potentials, descriptor sources"), so 50 keep a margin
  /// at a sixth of the cost.
  int canonical_landmarks = 50;
  std::uint64_t seed = 0;
  /// Frames whose mean edge is longer (metres) are Loop-subdivided for the node descriptors, as
  /// the training meshes are (LandmarkModelOptions::descriptor_max_edge; 0 = never).
  double descriptor_max_edge = 0.006;
  /// Frames with more vertices are decimated to this many (mesh/simplify.h) for the prediction;
  /// the landmarks are still vertices of the frame. The label sets and the canonical form need
  /// the body's shape, not the scan's detail: on `bench fit`'s 85 k-vertex squat, 10 000 took
  /// step 1 from 0.83 to 0.34 s per frame with its error 16.9 → 17.6 mm and the body's unchanged
  /// (docs/RESULTS.md, "Step 1"). 0 = the frame as it is (the paper); otherwise at least 100.
  int max_frame_vertices = 10000;
  /// The weights of the three log potentials of a labelling (the paper's §5.1 has the first
  /// two, each with weight 1, and no prior: node_weight = edge_weight = 1, motion_sigma = 0):
  ///   node_weight · Σ_k log N(d(v_k); node_k) + edge_weight · Σ_e log N(f_e; edge_e)
  ///   − Σ_k ‖x(v_k) − c_k‖² / (2 motion_sigma²),
  /// c_k the point landmark k is predicted from (`previous`; the pipeline passes the motion
  /// extrapolation of the previous frames' fitted landmarks). A weight of 0 skips that
  /// potential's computation (the disk descriptors, or the canonical form).
  ///
  /// The 20-D descriptor Gaussians, trained on registered template meshes, are sharp and biased
  /// on scans (the scanner's smoothing changes the small disks) and pull landmarks off by
  /// centimetres. Hence the defaults: no node potentials (which also saves computing the
  /// descriptors), the canonical-form edge potentials tempered to 0.3 as a structural prior, and
  /// a 1 cm motion prior (docs/RESULTS.md, "Step 1: label sets, potentials, descriptor sources").
  double node_weight = 0;
  double edge_weight = 0.3;
  double motion_sigma = 0.01;  ///< metres; 0 = no motion prior

  /// Sets the paper's potentials (§5.1): node_weight = edge_weight = 1, no motion prior.
  void use_paper_potentials() {
    node_weight = edge_weight = 1;
    motion_sigma = 0;
  }
};

struct LandmarkPredictionResult {
  LandmarkPositions landmarks;              ///< predicted positions (vertices of F_i)
  std::array<int, kNumLandmarks> vertex{};  ///< their vertex indices on F_i
  double log_potential = 0;                 ///< the maximised log joint potential
  double seconds = 0;                       ///< wall time of the whole prediction
  double descriptor_seconds = 0;            ///< of which: node potentials (disk descriptors)
  double canonical_seconds = 0;             ///< of which: the frame's canonical form
  double inference_seconds = 0;             ///< of which: max-product on the tree
  std::string summary() const;
};

/// Predicts the 14 landmarks on `frame` from those of the previous frame.
LandmarkPredictionResult predict_landmarks(const LandmarkModel& model, const Mesh& frame,
                                           const LandmarkPositions& previous,
                                           const LandmarkPredictionOptions& options = {});

}  // namespace bodyshape
