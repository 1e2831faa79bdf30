// Shared, loaded-once MakeHuman data for the skeleton tests (header-only: the build compiles
// only *_test.cpp files).
#pragma once

#include <algorithm>
#include <string>

#include "bodyshape/io/mesh_io.h"
#include "bodyshape/skeleton/makehuman_rig.h"
#include "bodyshape/synth/makehuman.h"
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
    const BaseBody base = read_base_body(makehuman_dir());
    d.V = base.mesh.V;
    d.body_faces = base.body_faces;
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
