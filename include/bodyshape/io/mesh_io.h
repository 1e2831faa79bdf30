// Mesh readers and writers: OBJ and PLY (ASCII and binary little-endian).
//
// Readers never reorder vertices (registered meshes share their order), split quads into two
// triangles (v0 v1 v2, v0 v2 v3), and validate everything: an empty or truncated file, a face
// index out of range, NaN/Inf coordinates, faces that are neither triangles nor quads and
// absurd element counts each throw IOError naming the file (and line) and the problem.
// Writers write to a temporary file beside the target and rename it, so a half-written output
// never exists under the target's name.
#pragma once

#include <Eigen/Core>
#include <filesystem>
#include <string>
#include <vector>

#include "bodyshape/mesh/mesh.h"

namespace bodyshape {

/// Options shared by the readers.
struct MeshReadOptions {
  /// Every coordinate is multiplied by this on load (MakeHuman files: 0.1, decimetres → metres).
  double scale = 1.0;
  /// Files declaring more vertices or faces than this are rejected as absurd.
  long long max_elements = 100'000'000;
};

/// What an OBJ file holds beyond the triangle mesh: its `g` groups, per output triangle.
struct ObjData {
  Mesh mesh;
  std::vector<std::string> group_names;  ///< in order of first appearance; "" for no group
  Eigen::VectorXi face_group;            ///< #F: index into group_names of each triangle
  Eigen::VectorXi face_source;           ///< #F: index of the OBJ `f` line (0-based) it came from
};

/// Reads an OBJ file (v, vn, f with v, v/vt, v//vn, v/vt/vn; negative indices; g; other lines
/// ignored). Per-vertex normals are kept when every vertex gets exactly one normal.
ObjData read_obj(const std::filesystem::path& path, const MeshReadOptions& options = {});

/// Reads a PLY file (ascii or binary_little_endian; vertex x y z, optional nx ny nz and
/// red green blue; face vertex_indices / vertex_index lists of 3 or 4).
Mesh read_ply(const std::filesystem::path& path, const MeshReadOptions& options = {});

/// Reads by extension (.obj or .ply, case-insensitive).
Mesh read_mesh(const std::filesystem::path& path, const MeshReadOptions& options = {});

enum class PlyFormat { kAscii, kBinaryLittleEndian };

/// Writes OBJ (v, optional vn, f). Positions are written with 17 significant digits so a
/// round trip is bit-exact.
void write_obj(const std::filesystem::path& path, const Mesh& mesh);

/// Writes PLY; binary little-endian by default (doubles, exact round trip).
void write_ply(const std::filesystem::path& path, const Mesh& mesh,
               PlyFormat format = PlyFormat::kBinaryLittleEndian);

/// Writes by extension (.obj or .ply).
void write_mesh(const std::filesystem::path& path, const Mesh& mesh);

}  // namespace bodyshape
