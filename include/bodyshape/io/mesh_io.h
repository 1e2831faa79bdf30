// Mesh readers and writers: OBJ and PLY (ASCII and binary little-endian).
//
// Readers never reorder vertices (registered meshes share their order), split quads into two
// triangles (v0 v1 v2, v0 v2 v3), and validate everything: an empty or truncated file, a face
// index out of range, NaN/Inf coordinates, faces that are neither triangles nor quads and
// absurd element counts each throw IOError naming the file (and line) and the problem.
// Writers write to a temporary file beside the target and rename it, so a half-written output
// never exists under the target's name.
//
// Errors. Every problem with a file is an IOError whose what() is "<path>:<line>: <problem>"
// for text (OBJ, ASCII PLY, any PLY header) and "<path>: <problem> (at byte N)" for a binary
// PLY body, e.g. "m.obj:17: face 12 references vertex 40 but the file has 38 vertices".
// OBJ messages number faces and vertices 1-based as the file does; PLY messages 0-based as
// PLY does. Bad options (scale NaN or 0, max_elements < 0) and meshes that cannot be written
// (face index out of range, non-finite V or N, N/C neither empty nor #V rows) are
// InvalidInput, thrown before any file is touched.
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
  /// Files with (or declaring) more vertices, normals, faces or output triangles than this are
  /// rejected as absurd. Never more than 2^30 is accepted (face indices are int).
  long long max_elements = 100'000'000;
};

/// What an OBJ file holds beyond the triangle mesh: its `g` groups, per output triangle.
struct ObjData {
  Mesh mesh;
  std::vector<std::string> group_names;  ///< in order of first appearance; "" for no group
  Eigen::VectorXi face_group;            ///< #F: index into group_names of each triangle
  Eigen::VectorXi face_source;           ///< #F: index of the OBJ `f` line (0-based) it came from
};

/// Reads an OBJ file: v, vn, f with v, v/vt, v//vn, v/vt/vn (1-based or negative = relative
/// indices; forward references allowed), g and o (both start a group), '#' comments, LF or
/// CRLF line ends. vt is only counted (its indices are range-checked); usemtl, mtllib, s, l
/// and any other keyword are ignored. Extra numbers after "v x y z" (w, or the r g b
/// extension) are accepted and ignored. Per-vertex normals are kept when every vertex gets
/// exactly one normal (the vertex → vn map is complete and unique), or when there is one vn
/// per v and every corner is v//v; otherwise N is empty. Normals are not scaled.
/// Faces of 3 or 4 corners only. At least one vertex is required; no faces is allowed.
ObjData read_obj(const std::filesystem::path& path, const MeshReadOptions& options = {});

/// Reads a PLY file: ascii, binary_little_endian or binary_big_endian. Property types char
/// uchar short ushort int uint float double and their int8 .. float64 aliases. The vertex
/// element needs x y z (any scalar type); nx ny nz and red green blue are read when all three
/// are present (colours: integer types as 0..255, float types as 0..1); other vertex
/// properties, lists included, are skipped. The face element needs a vertex_indices (or
/// vertex_index) list of integers with 3 or 4 entries. Other elements (edge, material, ...)
/// are skipped. Counts that cannot fit the bytes after the header are rejected before any
/// allocation; bytes or tokens left after the last element are an error (wrong counts).
Mesh read_ply(const std::filesystem::path& path, const MeshReadOptions& options = {});

/// Reads by extension (.obj or .ply, case-insensitive; any other extension is an IOError).
Mesh read_mesh(const std::filesystem::path& path, const MeshReadOptions& options = {});

/// read_mesh of every path, in order (the frames of a scan set, say).
std::vector<Mesh> read_meshes(const std::vector<std::filesystem::path>& paths,
                              const MeshReadOptions& options = {});

enum class PlyFormat { kAscii, kBinaryLittleEndian };

/// Writes OBJ (v, optional vn with faces as v//v, f; 1-based). Numbers are written in the
/// shortest form that parses back to the same double (std::to_chars), so a round trip through
/// read_obj is bit-exact. OBJ has no colours: C is not written.
void write_obj(const std::filesystem::path& path, const Mesh& mesh);

/// Writes PLY; binary little-endian by default. x y z and nx ny nz as double, red green blue
/// as uchar, faces as "list uchar int vertex_indices". ASCII numbers are written in the
/// shortest exact form, so both formats round-trip bit-exactly through read_ply.
void write_ply(const std::filesystem::path& path, const Mesh& mesh,
               PlyFormat format = PlyFormat::kBinaryLittleEndian);

/// Writes by extension (.obj, or .ply as binary little-endian; case-insensitive; any other
/// extension is an IOError and nothing is written).
void write_mesh(const std::filesystem::path& path, const Mesh& mesh);

}  // namespace bodyshape
