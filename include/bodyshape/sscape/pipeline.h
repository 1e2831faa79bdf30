// The S-SCAPE fit with the main method's inputs and outputs (DESIGN §7: identical work): a
// person's scans and landmarks in, a FitRun out (fit/pipeline.h), so that `bodyshape fit
// --method sscape` and the evaluation treat both methods alike.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "bodyshape/fit/pipeline.h"
#include "bodyshape/fit/scan_input.h"
#include "bodyshape/model/sscape_model.h"
#include "bodyshape/sscape/sscape.h"

namespace bodyshape {

struct SscapeScansOptions {
  FitMode mode = FitMode::kSequence;
  SscapeFitOptions fit;
  /// Given landmarks farther than this from their scan are an error (as fit_scans).
  LandmarkSnapOptions snap;
  /// Sources of the average geodesic distance reported as the shape's scale s (as FitOptions).
  int scale_sources = 64;
  /// Called with ("track", frame, frames) while a sequence's landmarks are tracked and with
  /// ("fit", alternation, max_alternations) during the joint fit.
  std::function<void(const std::string& stage, int done, int total)> progress;
};

/// The S-SCAPE fit of a person's scans, returned as the main method's FitRun so that
/// write_fit_result writes the same files. `postures`: `given` holds the landmarks of every scan
/// and all scans are fitted jointly (fit_sscape: one shape, one posture per scan). `sequence`:
/// `given[0]` are the first frame's landmarks; fit_sscape needs landmarks on every frame, so
/// frame i ≥ 1 gets the landmark vertices of frame i−1's fitted body (fitted alone), snapped to
/// scan i (tracking by the previous frame's fit), and then all frames are fitted jointly with
/// those landmarks. Per frame: landmarks, posture, body (posed), distances to the scan
/// (distance_to_scan), seconds (tracking under "landmarks", the joint fit's time split evenly
/// under "shape"). Shape: z = mean = the PCA coefficients, bounded = a coefficient at ±bound·σ,
/// body_standard, skeleton, scale (average geodesic distance of body_standard) and the
/// measurements by the model's measurement template. A fit whose status is kFailed marks every
/// frame failed. InvalidInput for no scans or the wrong number of landmark sets or landmarks
/// far from the scan.
FitRun fit_sscape_scans(const SscapeModelFile& model, const std::vector<Mesh>& scans,
                        const std::vector<LandmarkPositions>& given,
                        const SscapeScansOptions& options = {});

}  // namespace bodyshape
