// Low-pass filtering of a scan's surface (Taubin, "A signal processing approach to fair surface
// design", SIGGRAPH 1995): alternating umbrella-operator steps with a positive and a negative
// factor remove high-frequency noise without the shrinking of plain Laplacian smoothing. Used to
// denoise scans before fitting (FitOptions::scan_smoothing_iterations).
#pragma once

#include "bodyshape/mesh/mesh.h"

namespace bodyshape {

struct TaubinOptions {
  int iterations = 5;   ///< λ|μ pairs
  double lambda = 0.5;  ///< shrinking step, 0 < λ < 1
  double mu = -0.53;    ///< inflating step, μ < −λ (pass band k_PB = 1/λ + 1/μ ≈ 0.11)
};

/// The mesh with its vertices filtered by `iterations` λ|μ pairs of the uniform umbrella
/// operator Δv_i = mean of the one-ring − v_i. Faces are kept; normals, if present, are
/// recomputed. InvalidInput for bad factors or a negative iteration count.
Mesh taubin_smooth(const Mesh& mesh, const TaubinOptions& options = {});

}  // namespace bodyshape
