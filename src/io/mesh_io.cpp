// Dispatch of read_mesh / write_mesh by file extension, and the validation every writer shares.

#include "bodyshape/io/mesh_io.h"

#include <algorithm>
#include <cctype>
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

namespace {

/// The lower-case extension of `path` (".obj", ".ply"), or IOError when it is neither.
std::string mesh_extension(const std::filesystem::path& path) {
  std::string ext = path.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  if (ext != ".obj" && ext != ".ply") {
    throw IOError(path.string(), "unknown mesh file extension " + io_detail::quote(ext) +
                                     " (expected .obj or .ply)");
  }
  return ext;
}

}  // namespace

Mesh read_mesh(const std::filesystem::path& path, const MeshReadOptions& options) {
  if (mesh_extension(path) == ".obj") return std::move(read_obj(path, options).mesh);
  return read_ply(path, options);
}

std::vector<Mesh> read_meshes(const std::vector<std::filesystem::path>& paths,
                              const MeshReadOptions& options) {
  std::vector<Mesh> meshes;
  meshes.reserve(paths.size());
  for (const auto& p : paths) meshes.push_back(read_mesh(p, options));
  return meshes;
}

void write_mesh(const std::filesystem::path& path, const Mesh& mesh) {
  if (mesh_extension(path) == ".obj") {
    write_obj(path, mesh);
  } else {
    write_ply(path, mesh, PlyFormat::kBinaryLittleEndian);
  }
}

}  // namespace bodyshape
