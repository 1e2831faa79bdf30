// How well a set of skinning weights explains posed bodies (the template's default
// weights — MakeHuman's collapsed asset weights or bone heat — are "whichever fits better on
// held-out data"). The 17-bone linear blend skinning of the template (paper §5.2) is fitted to
// each posed mesh by known correspondences, so what remains is the error of the skinning model
// itself (plus any shape difference between template and mesh).
#pragma once

#include <vector>

#include "bodyshape/skeleton/rigged_template.h"

namespace bodyshape {

/// Vertex errors over all vertices of all meshes, metres.
struct SkinningFitError {
  double mean = 0;  ///< mean vertex distance
  double p95 = 0;   ///< 95th percentile of the vertex distances
  int meshes = 0;
};

/// Mean (and 95th percentile) vertex error of the best 17-bone LBS posture of template `t`
/// fitted by known correspondences to each posed mesh (same topology as t.V) with
/// fit_posture_to_points over all vertices, started from the similarity of the landmarks
/// (initial_posture_from_landmarks) and from that refined on the 14 landmarks; the better fit
/// counts. InvalidInput if a mesh has another vertex
/// count or non-finite coordinates, or `posed_meshes` is empty.
SkinningFitError skinning_fit_error(const RiggedTemplate& t,
                                    const std::vector<Vertices>& posed_meshes);

}  // namespace bodyshape
