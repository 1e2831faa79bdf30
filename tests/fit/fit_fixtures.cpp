#include "fit_fixtures.h"

#include <random>

#include "bodyshape/io/mesh_io.h"
#include "bodyshape/skeleton/makehuman_rig.h"
#include "test_util.h"

namespace bodyshape::testing {

const RiggedTemplate& makehuman_base_template() {
  static const RiggedTemplate t = [] {
    const auto dir = makehuman_dir();
    MeshReadOptions ro;
    ro.scale = 0.1;
    const ObjData obj = read_obj(dir / "base/base.obj", ro);
    const MakeHumanRig rig = read_makehuman_rig(
        dir / "rigs/default.mhskel", dir / "rigs/default_weights.mhw", obj.mesh.V.rows());
    constexpr int kBody = 13380;
    int body_group = -1;
    for (size_t g = 0; g < obj.group_names.size(); ++g) {
      if (obj.group_names[g] == "body") body_group = static_cast<int>(g);
    }
    std::vector<int> faces;
    for (Eigen::Index f = 0; f < obj.mesh.F.rows(); ++f) {
      if (obj.face_group(f) == body_group) faces.push_back(static_cast<int>(f));
    }
    RiggedTemplate t;
    t.V = obj.mesh.V.topRows(kBody);
    t.F.resize(static_cast<Eigen::Index>(faces.size()), 3);
    for (size_t i = 0; i < faces.size(); ++i)
      t.F.row(static_cast<Eigen::Index>(i)) = obj.mesh.F.row(faces[i]);
    t.skeleton = makehuman_skeleton(rig, obj.mesh.V);
    const SkinWeights all = collapse_weights(rig);
    t.weights = all.topRows(kBody);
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
