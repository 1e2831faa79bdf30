// The MakeHuman base body (hm08 `body` group, metres) for the shape-space tests and benchmark.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "bodyshape/core/error.h"
#include "bodyshape/io/mesh_io.h"
#include "bodyshape/mesh/topology.h"

namespace bodyshape::testing {

/// The triangles of group `body` of base/base.obj under `makehuman` (scaled 0.1 to metres), as a
/// mesh of its own vertices (13380 for hm08).
inline Mesh makehuman_body(const std::filesystem::path& makehuman) {
  const ObjData obj = read_obj(makehuman / "base" / "base.obj", {.scale = 0.1});
  int body = -1;
  for (std::size_t g = 0; g < obj.group_names.size(); ++g)
    if (obj.group_names[g] == "body") body = static_cast<int>(g);
  if (body < 0) throw IOError((makehuman / "base" / "base.obj").string(), "no group 'body'");
  std::vector<int> keep;
  for (Eigen::Index f = 0; f < obj.face_group.size(); ++f)
    if (obj.face_group(f) == body) keep.push_back(static_cast<int>(f));
  return submesh(obj.mesh, keep);
}

}  // namespace bodyshape::testing
