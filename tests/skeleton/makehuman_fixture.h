// Shared, loaded-once MakeHuman data for the skeleton tests (header-only: the build compiles
// only *_test.cpp files).
#pragma once

#include <algorithm>
#include <string>

#include "bodyshape/io/mesh_io.h"
#include "bodyshape/skeleton/makehuman_rig.h"
#include "test_util.h"

namespace bodyshape::testing {

struct MakeHumanData {
  Vertices V;        ///< all 19158 base.obj vertices, metres
  Faces body_faces;  ///< triangles of the closed `body` group (vertices 0..13379)
  MakeHumanRig rig;
  Skeleton skeleton;
  SkinWeights weights17;
};

inline const MakeHumanData& makehuman_data() {
  static const MakeHumanData data = [] {
    MakeHumanData d;
    MeshReadOptions o;
    o.scale = 0.1;  // MakeHuman decimetres → metres
    const ObjData obj = read_obj(makehuman_dir() / "base" / "base.obj", o);
    d.V = obj.mesh.V;
    const auto it = std::find(obj.group_names.begin(), obj.group_names.end(), "body");
    const int body = static_cast<int>(it - obj.group_names.begin());
    std::vector<int> keep;
    for (Eigen::Index f = 0; f < obj.mesh.F.rows(); ++f) {
      if (obj.face_group[f] == body) keep.push_back(static_cast<int>(f));
    }
    d.body_faces.resize(static_cast<Eigen::Index>(keep.size()), 3);
    for (size_t i = 0; i < keep.size(); ++i) {
      d.body_faces.row(static_cast<Eigen::Index>(i)) = obj.mesh.F.row(keep[i]);
    }
    d.rig = read_makehuman_rig(makehuman_dir() / "rigs" / "default.mhskel",
                               makehuman_dir() / "rigs" / "default_weights.mhw", d.V.rows());
    d.skeleton = makehuman_skeleton(d.rig, d.V);
    d.weights17 = collapse_weights(d.rig);
    return d;
  }();
  return data;
}

inline constexpr Eigen::Index kBodyVertices = 13380;

}  // namespace bodyshape::testing
