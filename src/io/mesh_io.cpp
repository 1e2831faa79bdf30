// Dispatch of read_mesh / write_mesh by file extension, and the validation every writer shares.

#include "bodyshape/io/mesh_io.h"

#include <cmath>
#include <string>

#include "bodyshape/core/error.h"
#include "io/parse_util.h"

namespace bodyshape {

namespace io_detail {

void check_mesh_for_writing(const Mesh& mesh, const std::string& function,
                            const std::string& path) {
  const auto fail = [&](const std::string& problem) {
    throw InvalidInput(function + "(" + path + "): " + problem + "; nothing written");
  };
  const Eigen::Index nv = mesh.V.rows();
  for (Eigen::Index v = 0; v < nv; ++v) {
    if (!mesh.V.row(v).allFinite()) fail("vertex " + std::to_string(v) + " is not finite");
  }
  for (Eigen::Index f = 0; f < mesh.F.rows(); ++f) {
    for (int k = 0; k < 3; ++k) {
      const int index = mesh.F(f, k);
      if (index < 0 || index >= nv) {
        fail("face " + std::to_string(f) + " references vertex " + std::to_string(index) +
             " but the mesh has " + std::to_string(nv) + " vertices");
      }
    }
  }
  if (mesh.N.rows() != 0 && mesh.N.rows() != nv) {
    fail("the mesh has " + std::to_string(mesh.N.rows()) + " normals for " + std::to_string(nv) +
         " vertices (expected 0 or one per vertex)");
  }
  for (Eigen::Index v = 0; v < mesh.N.rows(); ++v) {
    if (!mesh.N.row(v).allFinite()) fail("normal " + std::to_string(v) + " is not finite");
  }
  if (mesh.C.rows() != 0 && mesh.C.rows() != nv) {
    fail("the mesh has " + std::to_string(mesh.C.rows()) + " colours for " + std::to_string(nv) +
         " vertices (expected 0 or one per vertex)");
  }
}

}  // namespace io_detail

}  // namespace bodyshape
