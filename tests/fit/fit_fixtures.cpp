#include "fit_fixtures.h"

#include <random>

#include "bodyshape/io/mesh_io.h"
#include "bodyshape/skeleton/makehuman_rig.h"
#include "bodyshape/synth/makehuman.h"
#include "test_util.h"

namespace bodyshape::testing {

const RiggedTemplate& makehuman_base_template() {
  static const RiggedTemplate t = [] {
    const auto dir = makehuman_dir();
    const BaseBody base = read_base_body(dir);
    const MakeHumanRig rig = read_makehuman_rig(
        dir / "rigs/default.mhskel", dir / "rigs/default_weights.mhw", base.mesh.V.rows());
    RiggedTemplate t;
    const Mesh body = base.body();
    t.V = body.V;
    t.F = body.F;
    t.skeleton = makehuman_skeleton(rig, base.mesh.V);
    const SkinWeights all = collapse_weights(rig);
    t.weights = all.topRows(t.V.rows());
    // Renormalise the body rows (helper geometry is cut away; rows already sum to 1).
    t.landmark_vertex = hm08_landmarks().vertex;
    t.validate();
    return t;
  }();
  return t;
}

Posture random_test_posture(unsigned seed, double max_angle) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-1, 1);
  Posture p = identity_posture();
  p.root_rotation = Eigen::Vector3d(u(rng), u(rng), u(rng)) * 0.3;
  p.scale = 1.0 + 0.05 * u(rng);
  p.translation = Eigen::Vector3d(u(rng), u(rng), u(rng)) * 0.2;
  for (int b = 1; b < kNumBones; ++b)
    p.rotation[static_cast<size_t>(b)] = Eigen::Vector3d(u(rng), u(rng), u(rng)) * max_angle;
  return p;
}

}  // namespace bodyshape::testing
