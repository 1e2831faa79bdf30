// Wavefront OBJ reader and writer.
//
// Written by hand rather than with a packaged loader (tinyobjloader, assimp): those accept
// malformed files silently (out-of-range indices, NaN, truncated lines), deduplicate or
// reorder vertices by (v, vt, vn) combination, and report no line numbers. bodyshape needs
// the file's vertex order untouched (registered meshes share it), the `g` group of every
// triangle (the MakeHuman body group), and an IOError naming the file, line and problem.
//
// The file is read at once and parsed with std::from_chars, which keeps base.obj
// (≈ 60 000 lines) in the low milliseconds.

#include <algorithm>
#include <cmath>
#include <cstring>
#include <string>
#include <string_view>
#include <unordered_map>
#include <vector>

#include "bodyshape/core/error.h"
#include "bodyshape/io/atomic_file.h"
#include "bodyshape/io/mesh_io.h"
#include "io/parse_util.h"

namespace bodyshape {

namespace fs = std::filesystem;
using io_detail::NumberStatus;

namespace {

std::string plural(const char* what) {
  const std::string w(what);
  return w == "vertex" ? "vertices" : w + "s";
}

/// The parse state of one OBJ file. Faces are kept as raw polygons until the end, because a
/// positive index may legally refer to a vertex defined further down the file; indices are
/// validated once the vertex count is known.
class ObjParser {
 public:
  ObjParser(std::string file, const MeshReadOptions& options)
      : file_(std::move(file)), options_(options), limit_(io_detail::element_limit(options)) {}

  ObjData parse(std::string_view text);

 private:
  [[noreturn]] void fail(const std::string& problem) const { throw IOError(file_, line_, problem); }

  void parse_vertex(std::string_view rest);
  void parse_normal(std::string_view rest);
  void parse_face(std::string_view rest);
  void set_group(std::string_view name);
  int resolve(long long index, long long count, const char* what, long long face) const;
  void check_references(long long nv, long long nvt, long long nn) const;
  ObjData assemble();

  double parse_coordinate(std::string_view token, const char* what, long long item);

  std::string file_;
  MeshReadOptions options_;
  long long limit_;
  long line_ = 0;

  std::vector<double> positions_;  // 3 per v line
  std::vector<double> normals_;    // 3 per vn line
  long long num_texcoords_ = 0;

  // Polygons: corners [face_begin_[f], face_begin_[f + 1]) of corner_v_ / corner_vt_ / corner_vn_
  // (0-based, -1 when absent; positive references are not yet range-checked).
  std::vector<int> corner_v_, corner_vt_, corner_vn_;
  std::vector<int> face_begin_{0};
  std::vector<long> face_line_;  // line number of each f line, for late error messages
  std::vector<int> face_group_;  // group of each f line
  long long num_triangles_ = 0;

  std::vector<std::string> group_names_;
  std::unordered_map<std::string, int> group_index_;
  int current_group_ = -1;  // -1: no g/o line yet (group "" on first use)
};

double ObjParser::parse_coordinate(std::string_view token, const char* what, long long item) {
  double value = 0.0;
  switch (io_detail::parse_double(token, value)) {
    case NumberStatus::kOk:
      break;
    case NumberStatus::kMalformed:
      fail(std::string("malformed number ") + io_detail::quote(token) + " in " + what + " " +
           std::to_string(item));
    case NumberStatus::kOverflow:
      fail(std::string(what) + " " + std::to_string(item) + " has a coordinate " +
           io_detail::quote(token) + " too large for a double");
  }
  if (!std::isfinite(value)) {
    fail(std::string(what) + " " + std::to_string(item) + " has a non-finite coordinate " +
         io_detail::quote(token));
  }
  return value;
}

void ObjParser::parse_vertex(std::string_view rest) {
  const long long item = static_cast<long long>(positions_.size() / 3) + 1;
  if (item > limit_) {
    fail("more than " + std::to_string(limit_) + " vertices (options.max_elements)");
  }
  for (int k = 0; k < 3; ++k) {
    const std::string_view token = io_detail::next_token(rest);
    if (token.empty()) {
      fail("vertex " + std::to_string(item) + " has " + std::to_string(k) +
           " coordinates, expected 3 (truncated line?)");
    }
    const double value = parse_coordinate(token, "vertex", item) * options_.scale;
    if (!std::isfinite(value)) {
      fail("vertex " + std::to_string(item) + " is not finite after scaling by " +
           std::to_string(options_.scale));
    }
    positions_.push_back(value);
  }
  // Optional w, or the common "x y z r g b" colour extension: numbers, otherwise ignored.
  for (std::string_view token = io_detail::next_token(rest); !token.empty();
       token = io_detail::next_token(rest)) {
    double ignored = 0.0;
    if (io_detail::parse_double(token, ignored) == NumberStatus::kMalformed) {
      fail("malformed number " + io_detail::quote(token) + " in vertex " + std::to_string(item));
    }
  }
}

void ObjParser::parse_normal(std::string_view rest) {
  const long long item = static_cast<long long>(normals_.size() / 3) + 1;
  if (item > limit_)
    fail("more than " + std::to_string(limit_) + " normals (options.max_elements)");
  for (int k = 0; k < 3; ++k) {
    const std::string_view token = io_detail::next_token(rest);
    if (token.empty()) {
      fail("normal " + std::to_string(item) + " has " + std::to_string(k) +
           " components, expected 3 (truncated line?)");
    }
    normals_.push_back(parse_coordinate(token, "normal", item));
  }
  if (!io_detail::next_token(rest).empty()) {
    fail("normal " + std::to_string(item) + " has more than 3 components");
  }
}

/// Turns an OBJ index (1-based, or negative = relative to the `count` items read so far) into
/// a 0-based one. Positive indices are range-checked later (forward references are legal).
int ObjParser::resolve(long long index, long long count, const char* what, long long face) const {
  if (index == 0) {
    fail("face " + std::to_string(face) + " has " + what +
         " index 0 (OBJ indices start at 1; negative ones count back)");
  }
  if (index < 0) {
    if (count + index < 0) {
      fail("face " + std::to_string(face) + " references " + what + " " + std::to_string(index) +
           " but only " + std::to_string(count) + " " + plural(what) + " precede it");
    }
    return static_cast<int>(count + index);
  }
  if (index > limit_) {
    fail("face " + std::to_string(face) + " references " + what + " " + std::to_string(index) +
         ", more than options.max_elements (" + std::to_string(limit_) + ")");
  }
  return static_cast<int>(index - 1);
}

void ObjParser::parse_face(std::string_view rest) {
  const long long face = static_cast<long long>(face_line_.size()) + 1;  // 1-based, as in the file
  const long long nv = static_cast<long long>(positions_.size() / 3);
  const long long nn = static_cast<long long>(normals_.size() / 3);
  int corners = 0;
  for (std::string_view token = io_detail::next_token(rest); !token.empty();
       token = io_detail::next_token(rest)) {
    // v, v/vt, v//vn or v/vt/vn.
    std::string_view parts[3];
    int num_parts = 0;
    while (true) {
      const std::size_t slash = token.find('/');
      if (num_parts == 3) fail("malformed face corner in face " + std::to_string(face));
      parts[num_parts++] = token.substr(0, slash);
      if (slash == std::string_view::npos) break;
      token.remove_prefix(slash + 1);
    }
    long long index[3] = {0, 0, 0};
    for (int p = 0; p < num_parts; ++p) {
      if (p == 1 && parts[p].empty() && num_parts == 3) continue;  // v//vn
      if (io_detail::parse_integer(parts[p], index[p]) != NumberStatus::kOk) {
        fail("malformed index " + io_detail::quote(parts[p]) + " in face " + std::to_string(face));
      }
    }
    corner_v_.push_back(resolve(index[0], nv, "vertex", face));
    corner_vt_.push_back(num_parts >= 2 && !parts[1].empty()
                             ? resolve(index[1], num_texcoords_, "texture coordinate", face)
                             : -1);
    corner_vn_.push_back(num_parts == 3 ? resolve(index[2], nn, "normal", face) : -1);
    ++corners;
  }
  if (corners != 3 && corners != 4) {
    fail("face " + std::to_string(face) + " has " + std::to_string(corners) +
         " vertices; only triangles and quads are supported");
  }
  num_triangles_ += corners - 2;
  if (num_triangles_ > limit_) {
    fail("more than " + std::to_string(limit_) + " triangles (options.max_elements)");
  }
  face_begin_.push_back(static_cast<int>(corner_v_.size()));
  face_line_.push_back(line_);
  if (current_group_ < 0) set_group("");
  face_group_.push_back(current_group_);
}

void ObjParser::set_group(std::string_view name) {
  const auto [it, inserted] =
      group_index_.try_emplace(std::string(name), static_cast<int>(group_names_.size()));
  if (inserted) group_names_.emplace_back(name);
  current_group_ = it->second;
}

void ObjParser::check_references(long long nv, long long nvt, long long nn) const {
  const std::size_t num_faces = face_line_.size();
  for (std::size_t f = 0; f < num_faces; ++f) {
    for (int c = face_begin_[f]; c < face_begin_[f + 1]; ++c) {
      const auto report = [&](long long index, long long count, const char* what) {
        throw IOError(file_, face_line_[f],
                      "face " + std::to_string(f + 1) + " references " + what + " " +
                          std::to_string(index + 1) + " but the file has " + std::to_string(count) +
                          " " + plural(what));
      };
      if (corner_v_[c] >= nv) report(corner_v_[c], nv, "vertex");
      if (corner_vt_[c] >= nvt) report(corner_vt_[c], nvt, "texture coordinate");
      if (corner_vn_[c] >= nn) report(corner_vn_[c], nn, "normal");
    }
  }
}

ObjData ObjParser::assemble() {
  const long long nv = static_cast<long long>(positions_.size() / 3);
  const long long nn = static_cast<long long>(normals_.size() / 3);
  if (nv == 0) throw IOError(file_, "no vertices (no 'v' lines)");
  check_references(nv, num_texcoords_, nn);

  ObjData out;
  Mesh& mesh = out.mesh;
  mesh.V = Eigen::Map<const Vertices>(positions_.data(), static_cast<Eigen::Index>(nv), 3);

  // Per-vertex normals only when the vertex → normal map is complete (every vertex gets one)
  // and unique (no vertex gets two different normals); otherwise they are face-corner normals
  // that a per-vertex mesh cannot represent, and are dropped. The common layout "one vn per v,
  // every corner v//v" (what write_obj writes) is taken as is, so vertices no face uses keep
  // their normals too.
  bool identity = nn == nv;
  for (std::size_t c = 0; identity && c < corner_v_.size(); ++c) {
    identity = corner_vn_[c] == corner_v_[c];
  }
  if (identity) {
    mesh.N = Eigen::Map<const Normals>(normals_.data(), static_cast<Eigen::Index>(nn), 3);
  } else if (nn > 0) {
    std::vector<int> normal_of(static_cast<std::size_t>(nv), -1);
    bool ok = true;
    for (std::size_t c = 0; ok && c < corner_v_.size(); ++c) {
      const int n = corner_vn_[c];
      int& assigned = normal_of[static_cast<std::size_t>(corner_v_[c])];
      if (n < 0) {
        ok = false;
      } else if (assigned < 0) {
        assigned = n;
      } else if (assigned != n && !std::equal(&normals_[3 * std::size_t(assigned)],
                                              &normals_[3 * std::size_t(assigned) + 3],
                                              &normals_[3 * std::size_t(n)])) {
        ok = false;
      }
    }
    ok = ok && std::find(normal_of.begin(), normal_of.end(), -1) == normal_of.end();
    if (ok) {
      mesh.N.resize(static_cast<Eigen::Index>(nv), 3);
      for (Eigen::Index v = 0; v < mesh.N.rows(); ++v) {
        for (int k = 0; k < 3; ++k) {
          mesh.N(v, k) = normals_[3 * static_cast<std::size_t>(normal_of[std::size_t(v)]) + k];
        }
      }
    }
  }

  // Quads split along the diagonal v0–v2: (v0 v1 v2), (v0 v2 v3).
  const auto nt = static_cast<Eigen::Index>(num_triangles_);
  mesh.F.resize(nt, 3);
  out.face_group.resize(nt);
  out.face_source.resize(nt);
  Eigen::Index t = 0;
  for (std::size_t f = 0; f < face_line_.size(); ++f) {
    const int* v = &corner_v_[static_cast<std::size_t>(face_begin_[f])];
    const int n = face_begin_[f + 1] - face_begin_[f];
    for (int k = 1; k + 1 < n; ++k, ++t) {
      mesh.F.row(t) << v[0], v[k], v[k + 1];
      out.face_group[t] = face_group_[f];
      out.face_source[t] = static_cast<int>(f);
    }
  }
  out.group_names = std::move(group_names_);
  return out;
}

ObjData ObjParser::parse(std::string_view text) {
  if (text.empty()) throw IOError(file_, "empty file");
  if (std::memchr(text.data(), '\0', text.size()) != nullptr) {
    throw IOError(file_, "contains NUL bytes: not a text OBJ file");
  }
  while (!text.empty()) {
    ++line_;
    const std::size_t eol = text.find('\n');
    std::string_view line = text.substr(0, eol);
    text.remove_prefix(eol == std::string_view::npos ? text.size() : eol + 1);
    if (const std::size_t hash = line.find('#'); hash != std::string_view::npos) {
      line = line.substr(0, hash);
    }
    const std::string_view keyword = io_detail::next_token(line);
    if (keyword.empty()) continue;
    if (keyword == "v") {
      parse_vertex(line);
    } else if (keyword == "f") {
      parse_face(line);
    } else if (keyword == "vt") {
      ++num_texcoords_;  // only counted, so v/vt references can be range-checked
    } else if (keyword == "vn") {
      parse_normal(line);
    } else if (keyword == "g" || keyword == "o") {
      set_group(io_detail::trim(line));
    }
    // Everything else (usemtl, mtllib, s, l, p, vp, curves) does not affect the triangle mesh.
  }
  return assemble();
}

}  // namespace

ObjData read_obj(const fs::path& path, const MeshReadOptions& options) {
  io_detail::check_read_options(options, "read_obj");
  const std::string text = read_text_file(path);
  return ObjParser(path.string(), options).parse(text);
}

void write_obj(const fs::path& path, const Mesh& mesh) {
  io_detail::check_mesh_for_writing(mesh, "write_obj", path.string());
  const bool normals = mesh.N.rows() > 0;
  std::string out;
  out.reserve(static_cast<std::size_t>(mesh.V.rows()) * (normals ? 140 : 70) +
              static_cast<std::size_t>(mesh.F.rows()) * (normals ? 60 : 30) + 64);
  out += "# bodyshape mesh: " + std::to_string(mesh.V.rows()) + " vertices, " +
         std::to_string(mesh.F.rows()) + " triangles\n";
  const auto rows = [&](const char* keyword, const Vertices& X) {
    for (Eigen::Index i = 0; i < X.rows(); ++i) {
      out += keyword;
      for (int k = 0; k < 3; ++k) {
        out += ' ';
        io_detail::append_double(out, X(i, k));
      }
      out += '\n';
    }
  };
  rows("v", mesh.V);
  if (normals) rows("vn", mesh.N);
  for (Eigen::Index f = 0; f < mesh.F.rows(); ++f) {
    out += 'f';
    for (int k = 0; k < 3; ++k) {
      const long long index = mesh.F(f, k) + 1LL;
      out += ' ';
      io_detail::append_int(out, index);
      if (normals) {
        out += "//";
        io_detail::append_int(out, index);
      }
    }
    out += '\n';
  }
  write_text_atomic(path, out);
}

}  // namespace bodyshape
