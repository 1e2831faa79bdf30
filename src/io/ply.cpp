// Stanford PLY reader and writer: ascii, binary_little_endian and binary_big_endian.
//
// Written by hand rather than with a packaged library: Debian packages no PLY reader for C++
// (rply/happly/miniply are not in the archive) and bodyshape needs every malformed file
// rejected with the file, line or byte offset and the problem, including a header whose
// counts cannot fit the file (checked before anything is allocated).
//
// Reading is one pass over the file held in memory. Any vertex property layout is accepted
// (x y z required; nx ny nz and red green blue optional; other properties, lists included,
// skipped), any face list count/index integer types, and other elements (edges, materials)
// are skipped: by size when all their properties are scalars, by reading the counts otherwise.
//
// One file past 600 lines on purpose: the header grammar, the binary and ASCII sources and the
// body reader are one format's parser, and the writer shares its scalar types.

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <string>
#include <string_view>
#include <vector>

#include "bodyshape/core/error.h"
#include "bodyshape/io/atomic_file.h"
#include "bodyshape/io/mesh_io.h"
#include "io/parse_util.h"

namespace bodyshape {

namespace fs = std::filesystem;
using io_detail::NumberStatus;

namespace {

enum class Scalar { kInt8, kUint8, kInt16, kUint16, kInt32, kUint32, kFloat32, kFloat64 };

std::size_t scalar_size(Scalar t) {
  switch (t) {
    case Scalar::kInt8:
    case Scalar::kUint8:
      return 1;
    case Scalar::kInt16:
    case Scalar::kUint16:
      return 2;
    case Scalar::kInt32:
    case Scalar::kUint32:
    case Scalar::kFloat32:
      return 4;
    case Scalar::kFloat64:
      return 8;
  }
  return 8;
}

bool is_integer(Scalar t) {
  return t != Scalar::kFloat32 && t != Scalar::kFloat64;
}

const char* scalar_name(Scalar t) {
  constexpr std::array<const char*, 8> kNames = {"char", "uchar", "short", "ushort",
                                                 "int",  "uint",  "float", "double"};
  return kNames[static_cast<std::size_t>(t)];
}

/// The PLY type names, with the sized aliases (int8 .. float64) of the PLY 1.0 spec.
bool parse_scalar(std::string_view name, Scalar& out) {
  struct Entry {
    std::string_view name;
    Scalar type;
  };
  static constexpr Entry kTypes[] = {
      {"char", Scalar::kInt8},      {"int8", Scalar::kInt8},       {"uchar", Scalar::kUint8},
      {"uint8", Scalar::kUint8},    {"short", Scalar::kInt16},     {"int16", Scalar::kInt16},
      {"ushort", Scalar::kUint16},  {"uint16", Scalar::kUint16},   {"int", Scalar::kInt32},
      {"int32", Scalar::kInt32},    {"uint", Scalar::kUint32},     {"uint32", Scalar::kUint32},
      {"float", Scalar::kFloat32},  {"float32", Scalar::kFloat32}, {"double", Scalar::kFloat64},
      {"float64", Scalar::kFloat64}};
  for (const Entry& e : kTypes) {
    if (e.name == name) {
      out = e.type;
      return true;
    }
  }
  return false;
}

/// The range of an integer type, for ASCII values that must fit it.
void integer_range(Scalar t, long long& lo, long long& hi) {
  switch (t) {
    case Scalar::kInt8:
      lo = -128, hi = 127;
      return;
    case Scalar::kUint8:
      lo = 0, hi = 255;
      return;
    case Scalar::kInt16:
      lo = -32768, hi = 32767;
      return;
    case Scalar::kUint16:
      lo = 0, hi = 65535;
      return;
    case Scalar::kInt32:
      lo = std::numeric_limits<std::int32_t>::min(), hi = std::numeric_limits<std::int32_t>::max();
      return;
    default:
      lo = 0, hi = std::numeric_limits<std::uint32_t>::max();
      return;
  }
}

struct Property {
  std::string name;
  bool is_list = false;
  Scalar type = Scalar::kFloat32;      // value type (list: item type)
  Scalar count_type = Scalar::kUint8;  // list only
};

struct Element {
  std::string name;
  long long count = 0;
  std::vector<Property> properties;
};

enum class Format { kAscii, kBinaryLittleEndian, kBinaryBigEndian };

struct Header {
  Format format = Format::kAscii;
  std::vector<Element> elements;
  std::size_t data_offset = 0;  // first byte after the end_header line
  long data_line = 0;           // line number of the first data line (ascii)
};

Header parse_header(const std::string& file, std::string_view text, long long limit) {
  if (text.empty()) throw IOError(file, "empty file");
  Header h;
  bool have_format = false;
  std::size_t pos = 0;
  long line_number = 0;
  while (true) {
    if (pos >= text.size()) {
      throw IOError(file, line_number, "the header has no end_header line (truncated file?)");
    }
    ++line_number;
    const std::size_t eol = text.find('\n', pos);
    if (eol == std::string_view::npos) {
      throw IOError(file, line_number, "the header has no end_header line (truncated file?)");
    }
    std::string_view line = text.substr(pos, eol - pos);
    pos = eol + 1;
    const auto fail = [&](const std::string& problem) {
      throw IOError(file, line_number, problem);
    };
    if (line_number == 1) {
      if (io_detail::trim(line) != "ply") fail("not a PLY file (the first line is not 'ply')");
      continue;
    }
    const std::string_view keyword = io_detail::next_token(line);
    if (keyword == "end_header") break;
    if (keyword.empty() || keyword == "comment" || keyword == "obj_info") continue;
    if (keyword == "format") {
      const std::string_view name = io_detail::next_token(line);
      if (name == "ascii") {
        h.format = Format::kAscii;
      } else if (name == "binary_little_endian") {
        h.format = Format::kBinaryLittleEndian;
      } else if (name == "binary_big_endian") {
        h.format = Format::kBinaryBigEndian;
      } else {
        fail("unknown PLY format " + io_detail::quote(name) +
             " (expected ascii, binary_little_endian or binary_big_endian)");
      }
      if (io_detail::next_token(line).empty()) fail("the format line has no version");
      have_format = true;
    } else if (keyword == "element") {
      Element e;
      e.name = std::string(io_detail::next_token(line));
      const std::string_view count = io_detail::next_token(line);
      if (e.name.empty() || count.empty())
        fail("malformed element line (expected: element NAME COUNT)");
      const NumberStatus status = io_detail::parse_integer(count, e.count);
      if (status == NumberStatus::kMalformed) {
        fail("malformed count " + io_detail::quote(count) + " of element '" + e.name + "'");
      }
      if (status == NumberStatus::kOverflow || e.count > limit) {
        fail("element '" + e.name + "' declares " + std::string(count) +
             " items, more than options.max_elements (" + std::to_string(limit) + ")");
      }
      if (e.count < 0) fail("element '" + e.name + "' has a negative count " + std::string(count));
      for (const Element& other : h.elements) {
        if (other.name == e.name) fail("element '" + e.name + "' is declared twice");
      }
      h.elements.push_back(std::move(e));
    } else if (keyword == "property") {
      if (h.elements.empty()) fail("a property line before any element line");
      Property p;
      std::string_view type = io_detail::next_token(line);
      if (type == "list") {
        p.is_list = true;
        const std::string_view count_type = io_detail::next_token(line);
        if (!parse_scalar(count_type, p.count_type)) {
          fail("unknown property type " + io_detail::quote(count_type));
        }
        if (!is_integer(p.count_type)) {
          fail("list count type " + io_detail::quote(count_type) + " is not an integer type");
        }
        type = io_detail::next_token(line);
      }
      if (!parse_scalar(type, p.type)) fail("unknown property type " + io_detail::quote(type));
      p.name = std::string(io_detail::next_token(line));
      if (p.name.empty()) fail("a property line without a name");
      for (const Property& other : h.elements.back().properties) {
        if (other.name == p.name) {
          fail("property '" + p.name + "' is declared twice in element '" + h.elements.back().name +
               "'");
        }
      }
      h.elements.back().properties.push_back(std::move(p));
    } else {
      fail("unknown header line starting with " + io_detail::quote(keyword));
    }
  }
  if (!have_format) throw IOError(file, "the header has no format line");
  h.data_offset = pos;
  h.data_line = line_number + 1;
  return h;
}

/// Reads the binary body: values are memcpy'd from the buffer (no alignment assumptions) and
/// byte-swapped when the file's byte order differs from the machine's.
class BinarySource {
 public:
  BinarySource(const std::string& file, std::string_view data, std::size_t offset, bool big_endian)
      : file_(file),
        data_(data),
        pos_(offset),
        swap_(big_endian != (std::endian::native == std::endian::big)) {}

  /// Sets what is being read, for error messages.
  void at(const Element& e, long long item) {
    element_ = &e;
    item_ = item;
  }

  [[noreturn]] void fail(const std::string& problem) const {
    throw IOError(file_, problem + " (at byte " + std::to_string(pos_) + ")");
  }

  /// Rejects an element whose items cannot all fit the remaining bytes before reading (or
  /// allocating for) any of them: a truncated file or an absurd count.
  void check_fits(const Element& e) const {
    std::size_t min_bytes = 0;
    for (const Property& p : e.properties) {
      min_bytes += p.is_list ? scalar_size(p.count_type) : scalar_size(p.type);
    }
    const std::size_t remaining = data_.size() - pos_;
    if (min_bytes > 0 && static_cast<unsigned long long>(e.count) > remaining / min_bytes) {
      throw IOError(file_, "element '" + e.name + "' declares " + std::to_string(e.count) +
                               " items of at least " + std::to_string(min_bytes) +
                               " bytes but only " + std::to_string(remaining) +
                               " bytes follow the header (truncated file or absurd count)");
    }
  }

  /// Skips `count` items of `e` when they have a fixed size; false if `e` has lists.
  bool skip_fixed(const Element& e) {
    std::size_t size = 0;
    for (const Property& p : e.properties) {
      if (p.is_list) return false;
      size += scalar_size(p.type);
    }
    pos_ += size * static_cast<std::size_t>(e.count);  // fits: check_fits ran first
    return true;
  }

  double value(Scalar t) {
    switch (t) {
      case Scalar::kInt8:
        return get<std::int8_t>();
      case Scalar::kUint8:
        return get<std::uint8_t>();
      case Scalar::kInt16:
        return get<std::int16_t>();
      case Scalar::kUint16:
        return get<std::uint16_t>();
      case Scalar::kInt32:
        return get<std::int32_t>();
      case Scalar::kUint32:
        return get<std::uint32_t>();
      case Scalar::kFloat32:
        return static_cast<double>(get<float>());
      case Scalar::kFloat64:
        return get<double>();
    }
    return 0.0;
  }

  /// An integer of integer type `t` (list counts and indices).
  long long integer(Scalar t) {
    switch (t) {
      case Scalar::kInt8:
        return get<std::int8_t>();
      case Scalar::kUint8:
        return get<std::uint8_t>();
      case Scalar::kInt16:
        return get<std::int16_t>();
      case Scalar::kUint16:
        return get<std::uint16_t>();
      case Scalar::kInt32:
        return get<std::int32_t>();
      default:
        return get<std::uint32_t>();
    }
  }

  /// Skips a list of `n` items of type `t` (its count already read).
  void skip_list(long long n, Scalar t) {
    if (n < 0) fail("a list of negative length in " + element_->name + " " + std::to_string(item_));
    const std::size_t size = scalar_size(t);
    if (static_cast<unsigned long long>(n) > (data_.size() - pos_) / size) truncated();
    pos_ += static_cast<std::size_t>(n) * size;
  }

  void skip(Scalar t) {
    const std::size_t size = scalar_size(t);
    if (data_.size() - pos_ < size) truncated();
    pos_ += size;
  }

  void finish() const {
    if (pos_ != data_.size()) {
      throw IOError(file_, std::to_string(data_.size() - pos_) +
                               " bytes follow the last element (the header's counts are wrong?)");
    }
  }

 private:
  template <class T>
  T get() {
    if (data_.size() - pos_ < sizeof(T)) truncated();
    std::array<char, sizeof(T)> bytes;
    std::memcpy(bytes.data(), data_.data() + pos_, sizeof(T));
    if (swap_) std::reverse(bytes.begin(), bytes.end());
    pos_ += sizeof(T);
    return std::bit_cast<T>(bytes);
  }

  [[noreturn]] void truncated() const {
    fail("truncated: the file ends in " + element_->name + " " + std::to_string(item_) +
         " of the " + std::to_string(element_->count) + " the header declares");
  }

  const std::string& file_;
  std::string_view data_;
  std::size_t pos_;
  bool swap_;
  const Element* element_ = nullptr;
  long long item_ = 0;
};

/// Reads the ascii body token by token, counting lines for error messages.
class AsciiSource {
 public:
  AsciiSource(const std::string& file, std::string_view data, std::size_t offset, long first_line)
      : file_(file), data_(data), pos_(offset), line_(first_line) {}

  void at(const Element& e, long long item) {
    element_ = &e;
    item_ = item;
  }

  [[noreturn]] void fail(const std::string& problem) const { throw IOError(file_, line_, problem); }

  /// Every value takes at least one character and a separator, so a count the remaining bytes
  /// cannot hold is rejected before anything is allocated.
  void check_fits(const Element& e) const {
    const auto values = static_cast<unsigned long long>(e.properties.size());
    const std::size_t remaining = data_.size() - pos_;
    if (values > 0 && static_cast<unsigned long long>(e.count) > (remaining + 1) / (2 * values)) {
      throw IOError(file_, line_,
                    "element '" + e.name + "' declares " + std::to_string(e.count) + " items of " +
                        std::to_string(values) + " values but only " + std::to_string(remaining) +
                        " bytes follow the header (truncated file or absurd count)");
    }
  }

  bool skip_fixed(const Element&) { return false; }  // text has no fixed item size

  double value(Scalar t) {
    if (is_integer(t)) return static_cast<double>(integer(t));
    const std::string_view token = next();
    double v = 0.0;
    const NumberStatus status = io_detail::parse_double(token, v);
    if (status == NumberStatus::kMalformed)
      fail("malformed number " + io_detail::quote(token) + context());
    if (status == NumberStatus::kOverflow) {
      fail("number " + io_detail::quote(token) + " too large for a double" + context());
    }
    return v;
  }

  long long integer(Scalar t) {
    const std::string_view token = next();
    long long v = 0;
    if (io_detail::parse_integer(token, v) != NumberStatus::kOk) {
      fail("malformed " + std::string(scalar_name(t)) + " " + io_detail::quote(token) + context());
    }
    long long lo = 0, hi = 0;
    integer_range(t, lo, hi);
    if (v < lo || v > hi) {
      fail("value " + io_detail::quote(token) + " does not fit its type " + scalar_name(t) +
           context());
    }
    return v;
  }

  void skip_list(long long n, Scalar t) {
    if (n < 0) fail("a list of negative length" + context());
    for (long long i = 0; i < n; ++i) value(t);
  }

  void skip(Scalar t) { value(t); }

  void finish() {
    const std::string_view token = next_or_empty();
    if (!token.empty()) {
      fail("unexpected data " + io_detail::quote(token) +
           " after the last element (the header's counts are wrong?)");
    }
  }

 private:
  std::string context() const { return " in " + element_->name + " " + std::to_string(item_); }

  std::string_view next_or_empty() {
    while (pos_ < data_.size() && (io_detail::is_space(data_[pos_]) || data_[pos_] == '\n')) {
      if (data_[pos_] == '\n') ++line_;
      ++pos_;
    }
    const std::size_t begin = pos_;
    while (pos_ < data_.size() && !io_detail::is_space(data_[pos_]) && data_[pos_] != '\n') ++pos_;
    return data_.substr(begin, pos_ - begin);
  }

  std::string_view next() {
    const std::string_view token = next_or_empty();
    if (token.empty()) {
      fail("truncated: the file ends in " + element_->name + " " + std::to_string(item_) +
           " of the " + std::to_string(element_->count) + " the header declares");
    }
    return token;
  }

  const std::string& file_;
  std::string_view data_;
  std::size_t pos_;
  long line_;
  const Element* element_ = nullptr;
  long long item_ = 0;
};

int find_property(const Element& e, std::string_view name) {
  for (std::size_t i = 0; i < e.properties.size(); ++i) {
    if (e.properties[i].name == name) return static_cast<int>(i);
  }
  return -1;
}

/// A colour channel as 0..255: integer types as they are (must lie in 0..255), float types
/// as fractions 0..1.
template <class Source>
std::uint8_t colour_value(Source& src, const Property& p) {
  const double v = src.value(p.type);
  const double byte = is_integer(p.type) ? v : std::round(v * 255.0);
  if (!(byte >= 0.0 && byte <= 255.0)) {
    src.fail("colour '" + p.name + "' value " + std::to_string(v) + " is outside " +
             (is_integer(p.type) ? "0..255" : "0..1"));
  }
  return static_cast<std::uint8_t>(byte);
}

template <class Source>
Mesh read_body(Source& src, const Header& h, const std::string& file,
               const MeshReadOptions& options) {
  const long long limit = io_detail::element_limit(options);
  const Element* vertex = nullptr;
  const Element* face = nullptr;
  for (const Element& e : h.elements) {
    if (e.name == "vertex") vertex = &e;
    if (e.name == "face") face = &e;
  }
  if (vertex == nullptr) throw IOError(file, "no vertex element in the header");
  if (vertex->count == 0) throw IOError(file, "the vertex element has 0 vertices");

  // Where each attribute of interest sits in a vertex; -1 when absent.
  std::array<int, 9> slot;
  const char* kNames[9] = {"x", "y", "z", "nx", "ny", "nz", "red", "green", "blue"};
  for (int k = 0; k < 9; ++k) {
    slot[k] = find_property(*vertex, kNames[k]);
    if (slot[k] >= 0 && vertex->properties[slot[k]].is_list) {
      throw IOError(file, std::string("vertex property '") + kNames[k] + "' is a list");
    }
  }
  for (int k = 0; k < 3; ++k) {
    if (slot[k] < 0) {
      throw IOError(file, std::string("the vertex element has no '") + kNames[k] + "' property");
    }
  }
  const bool has_normals = slot[3] >= 0 && slot[4] >= 0 && slot[5] >= 0;
  const bool has_colors = slot[6] >= 0 && slot[7] >= 0 && slot[8] >= 0;
  // role[p]: 0..2 position, 3..5 normal, 6..8 colour, -1 skipped.
  std::vector<int> role(vertex->properties.size(), -1);
  for (int k = 0; k < 9; ++k) {
    if (slot[k] >= 0 && (k < 3 || (k < 6 && has_normals) || (k >= 6 && has_colors))) {
      role[slot[k]] = k;
    }
  }

  int index_list = -1;
  if (face != nullptr && face->count > 0) {
    index_list = find_property(*face, "vertex_indices");
    if (index_list < 0) index_list = find_property(*face, "vertex_index");
    if (index_list < 0 || !face->properties[index_list].is_list) {
      throw IOError(file, "the face element has no vertex_indices (or vertex_index) list");
    }
    if (!is_integer(face->properties[index_list].type)) {
      throw IOError(file, std::string("face vertex indices have the non-integer type ") +
                              scalar_name(face->properties[index_list].type));
    }
  }

  const long long nv = vertex->count;
  Mesh mesh;
  std::vector<int> triangles;
  for (const Element& e : h.elements) {
    src.at(e, 0);
    src.check_fits(e);
    if (&e == vertex) {
      mesh.V.resize(static_cast<Eigen::Index>(nv), 3);
      if (has_normals) mesh.N.resize(static_cast<Eigen::Index>(nv), 3);
      if (has_colors) mesh.C.resize(static_cast<Eigen::Index>(nv), 3);
      for (long long i = 0; i < nv; ++i) {
        src.at(e, i);
        const auto v = static_cast<Eigen::Index>(i);
        for (std::size_t p = 0; p < e.properties.size(); ++p) {
          const Property& prop = e.properties[p];
          const int r = role[p];
          if (prop.is_list) {
            src.skip_list(src.integer(prop.count_type), prop.type);
            continue;
          }
          if (r < 0) {
            src.skip(prop.type);
          } else if (r < 6) {
            const double value = src.value(prop.type);
            if (!std::isfinite(value)) {
              src.fail("vertex " + std::to_string(i) + " has a non-finite " + prop.name + " (" +
                       std::to_string(value) + ")");
            }
            if (r < 3) {
              mesh.V(v, r) = value * options.scale;
              if (!std::isfinite(mesh.V(v, r))) {
                src.fail("vertex " + std::to_string(i) + " is not finite after scaling by " +
                         std::to_string(options.scale));
              }
            } else {
              mesh.N(v, r - 3) = value;
            }
          } else {
            mesh.C(v, r - 6) = colour_value(src, prop);
          }
        }
      }
    } else if (&e == face) {
      triangles.reserve(static_cast<std::size_t>(std::min(e.count, limit)) * 3);
      for (long long i = 0; i < e.count; ++i) {
        src.at(e, i);
        for (std::size_t p = 0; p < e.properties.size(); ++p) {
          const Property& prop = e.properties[p];
          if (!prop.is_list) {
            src.skip(prop.type);
            continue;
          }
          const long long n = src.integer(prop.count_type);
          if (static_cast<int>(p) != index_list) {
            src.skip_list(n, prop.type);
            continue;
          }
          if (n != 3 && n != 4) {
            src.fail("face " + std::to_string(i) + " has " + std::to_string(n) +
                     " vertices; only triangles and quads are supported");
          }
          int corner[4];
          for (long long c = 0; c < n; ++c) {
            const long long index = src.integer(prop.type);
            if (index < 0 || index >= nv) {
              src.fail("face " + std::to_string(i) + " references vertex " + std::to_string(index) +
                       " but the file has " + std::to_string(nv) + " vertices");
            }
            corner[c] = static_cast<int>(index);
          }
          // Quads split along the diagonal v0–v2: (v0 v1 v2), (v0 v2 v3).
          triangles.insert(triangles.end(), {corner[0], corner[1], corner[2]});
          if (n == 4) triangles.insert(triangles.end(), {corner[0], corner[2], corner[3]});
          if (static_cast<long long>(triangles.size() / 3) > limit) {
            src.fail("more than " + std::to_string(limit) + " triangles (options.max_elements)");
          }
        }
      }
    } else if (!src.skip_fixed(e)) {
      for (long long i = 0; i < e.count; ++i) {
        src.at(e, i);
        for (const Property& prop : e.properties) {
          if (!prop.is_list) {
            src.skip(prop.type);
            continue;
          }
          const long long n = src.integer(prop.count_type);
          src.skip_list(n, prop.type);
        }
      }
    }
  }
  src.finish();
  mesh.F =
      Eigen::Map<const Faces>(triangles.data(), static_cast<Eigen::Index>(triangles.size() / 3), 3);
  return mesh;
}

/// Appends `value` to `out` in little-endian byte order.
template <class T>
void append_le(std::string& out, T value) {
  auto bytes = std::bit_cast<std::array<char, sizeof(T)>>(value);
  if constexpr (std::endian::native == std::endian::big) std::reverse(bytes.begin(), bytes.end());
  out.append(bytes.data(), bytes.size());
}

}  // namespace

Mesh read_ply(const fs::path& path, const MeshReadOptions& options) {
  io_detail::check_read_options(options, "read_ply");
  const std::string file = path.string();
  const std::string data = read_text_file(path);
  const Header h = parse_header(file, data, io_detail::element_limit(options));
  if (h.format == Format::kAscii) {
    AsciiSource src(file, data, h.data_offset, h.data_line);
    return read_body(src, h, file, options);
  }
  BinarySource src(file, data, h.data_offset, h.format == Format::kBinaryBigEndian);
  return read_body(src, h, file, options);
}

void write_ply(const fs::path& path, const Mesh& mesh, PlyFormat format) {
  io_detail::check_mesh_for_writing(mesh, "write_ply", path.string());
  const bool normals = mesh.N.rows() > 0;
  const bool colors = mesh.C.rows() > 0;
  const bool binary = format == PlyFormat::kBinaryLittleEndian;
  std::string out = "ply\nformat ";
  out += binary ? "binary_little_endian" : "ascii";
  out += " 1.0\ncomment written by bodyshape\nelement vertex " + std::to_string(mesh.V.rows()) +
         "\nproperty double x\nproperty double y\nproperty double z\n";
  if (normals) out += "property double nx\nproperty double ny\nproperty double nz\n";
  if (colors) out += "property uchar red\nproperty uchar green\nproperty uchar blue\n";
  out += "element face " + std::to_string(mesh.F.rows()) +
         "\nproperty list uchar int vertex_indices\nend_header\n";

  const auto nv = static_cast<std::size_t>(mesh.V.rows());
  const auto nf = static_cast<std::size_t>(mesh.F.rows());
  if (binary) {
    out.reserve(out.size() + nv * (24 + (normals ? 24 : 0) + (colors ? 3 : 0)) + nf * 13);
    for (Eigen::Index v = 0; v < mesh.V.rows(); ++v) {
      for (int k = 0; k < 3; ++k) append_le(out, mesh.V(v, k));
      if (normals) {
        for (int k = 0; k < 3; ++k) append_le(out, mesh.N(v, k));
      }
      if (colors) {
        for (int k = 0; k < 3; ++k) append_le(out, mesh.C(v, k));
      }
    }
    for (Eigen::Index f = 0; f < mesh.F.rows(); ++f) {
      append_le(out, std::uint8_t{3});
      for (int k = 0; k < 3; ++k) append_le(out, std::int32_t{mesh.F(f, k)});
    }
  } else {
    out.reserve(out.size() + nv * (normals ? 140 : 70) + nf * 24);
    for (Eigen::Index v = 0; v < mesh.V.rows(); ++v) {
      for (int k = 0; k < 3; ++k) {
        if (k > 0) out += ' ';
        io_detail::append_double(out, mesh.V(v, k));
      }
      for (int k = 0; normals && k < 3; ++k) {
        out += ' ';
        io_detail::append_double(out, mesh.N(v, k));
      }
      for (int k = 0; colors && k < 3; ++k) {
        out += ' ';
        io_detail::append_int(out, mesh.C(v, k));
      }
      out += '\n';
    }
    for (Eigen::Index f = 0; f < mesh.F.rows(); ++f) {
      out += '3';
      for (int k = 0; k < 3; ++k) {
        out += ' ';
        io_detail::append_int(out, mesh.F(f, k));
      }
      out += '\n';
    }
  }
  write_text_atomic(path, out);
}

}  // namespace bodyshape
