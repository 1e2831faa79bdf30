#include "bodyshape/fit/unpose.h"

#include <cmath>
#include <numeric>
#include <sstream>

#include "bodyshape/core/error.h"
#include "bodyshape/fit/posture_fit.h"

namespace bodyshape {

UnposeResult unpose(const Vertices& posed, const RiggedTemplate& t) {
  if (posed.rows() != t.V.rows()) {
    throw InvalidInput("unpose: the body has " + std::to_string(posed.rows()) +
                       " vertices, the template topology " + std::to_string(t.V.rows()));
  }
  if (!posed.allFinite()) throw InvalidInput("unpose: non-finite vertex positions");
  // Posture: closed-form start from the landmarks, then all vertices with known correspondence.
  const Posture init = initial_posture_from_landmarks(t, landmark_positions(posed, [&] {
                                                        TemplateLandmarks l;
                                                        l.num_vertices =
                                                            static_cast<int>(t.V.rows());
                                                        l.vertex = t.landmark_vertex;
                                                        return l;
                                                      }()));
  std::vector<int> all(static_cast<size_t>(t.V.rows()));
  std::iota(all.begin(), all.end(), 0);
  const PostureFitResult fit = fit_posture_to_points(t, all, posed, init);
  const BoneTransforms B = bone_transforms(t.skeleton, fit.posture);
  UnposeResult r;
  r.V = unskin_vertices(posed, t.weights, B);
  // The root's uniform scale fitted the template's size to the body's: undo it, so the un-posed
  // body keeps its own size (x = hips + s (x̂ − hips)).
  const Eigen::RowVector3d hips = t.skeleton.joints.row(0);
  r.V = ((r.V.rowwise() - hips) * fit.posture.scale).rowwise() + hips;
  r.fit_rms = std::sqrt(fit.final_energy / static_cast<double>(posed.rows()));
  std::ostringstream s;
  s << "un-posed with the 17-bone skinning: posture fitted by least squares over " << posed.rows()
    << " corresponding vertices (" << fit.summary() << "), RMS " << r.fit_rms * 1000 << " mm";
  r.summary = s.str();
  return r;
}

}  // namespace bodyshape
