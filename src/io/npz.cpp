#include "bodyshape/io/npz.h"

#include <zip.h>

#include <cstring>
#include <memory>
#include <sstream>

#include "bodyshape/core/error.h"
#include "bodyshape/io/atomic_file.h"

namespace bodyshape {

namespace {

size_t dtype_size(const std::string& dtype) {
  if (dtype == "<f8" || dtype == "<i8") return 8;
  if (dtype == "<f4" || dtype == "<i4") return 4;
  if (dtype == "|u1") return 1;
  return 0;
}

std::string shape_literal(const std::vector<std::int64_t>& shape) {
  std::string s = "(";
  for (size_t i = 0; i < shape.size(); ++i) {
    s += std::to_string(shape[i]);
    if (shape.size() == 1 || i + 1 < shape.size()) s += ",";
    if (i + 1 < shape.size()) s += " ";
  }
  return s + ")";
}

template <typename T>
T read_scalar(const std::uint8_t* p) {
  T v;
  std::memcpy(&v, p, sizeof(T));
  return v;
}

}  // namespace

std::int64_t NpyArray::size() const {
  std::int64_t n = 1;
  for (auto d : shape) n *= d;
  return n;
}

Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> NpyArray::to_double() const {
  if (shape.size() > 2)
    throw InvalidInput("npy: arrays of more than 2 dimensions are not supported");
  const Eigen::Index rows = shape.empty() ? 1 : shape[0];
  const Eigen::Index cols = shape.size() == 2 ? shape[1] : 1;
  Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> m(rows, cols);
  const size_t es = dtype_size(dtype);
  for (Eigen::Index k = 0; k < rows * cols; ++k) {
    const std::uint8_t* p = data.data() + static_cast<size_t>(k) * es;
    double v = 0;
    if (dtype == "<f8")
      v = read_scalar<double>(p);
    else if (dtype == "<f4")
      v = read_scalar<float>(p);
    else if (dtype == "<i8")
      v = static_cast<double>(read_scalar<std::int64_t>(p));
    else if (dtype == "<i4")
      v = read_scalar<std::int32_t>(p);
    else if (dtype == "|u1")
      v = *p;
    m.data()[k] = v;
  }
  return m;
}

Eigen::Matrix<std::int64_t, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> NpyArray::to_int()
    const {
  if (dtype != "<i4" && dtype != "<i8" && dtype != "|u1") {
    throw InvalidInput("npy: integer array expected, found dtype " + dtype);
  }
  const auto d = to_double();
  return d.cast<std::int64_t>();
}

std::vector<std::uint8_t> encode_npy(const NpyArray& a) {
  const size_t es = dtype_size(a.dtype);
  if (es == 0) throw InvalidInput("npy: unsupported dtype " + a.dtype);
  if (a.data.size() != static_cast<size_t>(a.size()) * es) {
    throw InvalidInput("npy: data size does not match the shape");
  }
  std::string header = "{'descr': '" + a.dtype +
                       "', 'fortran_order': False, 'shape': " + shape_literal(a.shape) + ", }";
  // Pad with spaces so magic (6) + version (2) + length (2) + header + '\n' is a multiple of 64.
  const size_t total = 10 + header.size() + 1;
  header.append((64 - total % 64) % 64, ' ');
  header += '\n';
  std::vector<std::uint8_t> out = {0x93, 'N', 'U', 'M', 'P', 'Y', 1, 0};
  const auto len = static_cast<std::uint16_t>(header.size());
  out.push_back(static_cast<std::uint8_t>(len & 0xff));
  out.push_back(static_cast<std::uint8_t>(len >> 8));
  out.insert(out.end(), header.begin(), header.end());
  out.insert(out.end(), a.data.begin(), a.data.end());
  return out;
}

NpyArray decode_npy(const std::vector<std::uint8_t>& b, const std::string& source) {
  static const std::uint8_t kMagic[6] = {0x93, 'N', 'U', 'M', 'P', 'Y'};
  if (b.size() < 10 || std::memcmp(b.data(), kMagic, 6) != 0) {
    throw IOError(source, "not a .npy array (bad magic)");
  }
  size_t hlen, off;
  if (b[6] == 1) {
    hlen = b[8] | (size_t(b[9]) << 8);
    off = 10;
  } else if (b[6] == 2 || b[6] == 3) {
    if (b.size() < 12) throw IOError(source, "truncated .npy header");
    hlen = b[8] | (size_t(b[9]) << 8) | (size_t(b[10]) << 16) | (size_t(b[11]) << 24);
    off = 12;
  } else {
    throw IOError(source, "unsupported .npy version " + std::to_string(b[6]));
  }
  if (off + hlen > b.size()) throw IOError(source, "truncated .npy header");
  const std::string h(reinterpret_cast<const char*>(b.data() + off), hlen);
  auto field = [&](const std::string& key) {
    const auto k = h.find("'" + key + "'");
    if (k == std::string::npos) throw IOError(source, ".npy header has no '" + key + "'");
    return h.find(':', k) + 1;
  };
  NpyArray a;
  size_t p = h.find('\'', field("descr"));
  const size_t q = h.find('\'', p + 1);
  if (p == std::string::npos || q == std::string::npos) throw IOError(source, "bad .npy descr");
  a.dtype = h.substr(p + 1, q - p - 1);
  if (dtype_size(a.dtype) == 0) throw IOError(source, "unsupported .npy dtype " + a.dtype);
  if (h.find("True", field("fortran_order")) < h.find(',', field("fortran_order"))) {
    throw IOError(source, "Fortran-order .npy arrays are not supported");
  }
  p = h.find('(', field("shape"));
  const size_t e = h.find(')', p);
  if (p == std::string::npos || e == std::string::npos) throw IOError(source, "bad .npy shape");
  std::stringstream ss(h.substr(p + 1, e - p - 1));
  std::string tok;
  while (std::getline(ss, tok, ',')) {
    if (tok.find_first_not_of(' ') == std::string::npos) continue;
    try {
      const long long d = std::stoll(tok);
      if (d < 0 || d > (1LL << 40)) throw IOError(source, "absurd .npy dimension " + tok);
      a.shape.push_back(d);
    } catch (const std::logic_error&) {
      throw IOError(source, "bad .npy shape entry \"" + tok + "\"");
    }
  }
  const size_t need = static_cast<size_t>(a.size()) * dtype_size(a.dtype);
  if (b.size() - off - hlen != need) {
    throw IOError(source, "array data has " + std::to_string(b.size() - off - hlen) +
                              " bytes, the header says " + std::to_string(need) + " (truncated?)");
  }
  a.data.assign(b.begin() + static_cast<std::ptrdiff_t>(off + hlen), b.end());
  return a;
}

void NpzWriter::add_raw(const std::string& name, NpyArray array) {
  if (name.empty() || name.find('/') != std::string::npos) {
    throw InvalidInput("npz: bad array name \"" + name + "\"");
  }
  encode_npy(array);  // validates
  arrays_[name] = std::move(array);
}

void NpzWriter::add_int(
    const std::string& name,
    const Eigen::Matrix<int, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>& m, bool as_vector) {
  NpyArray a;
  a.dtype = "<i4";
  if (as_vector)
    a.shape = {static_cast<std::int64_t>(m.size())};
  else
    a.shape = {static_cast<std::int64_t>(m.rows()), static_cast<std::int64_t>(m.cols())};
  a.data.resize(static_cast<size_t>(m.size()) * 4);
  std::memcpy(a.data.data(), m.data(), a.data.size());
  add_raw(name, std::move(a));
}

void NpzWriter::add_text(const std::string& member, const std::string& text) {
  texts_[member] = text;
}

void NpzWriter::write(const std::filesystem::path& path) const {
  // Build the archive in memory with libzip, then hand the bytes to write_file_atomic.
  zip_error_t err;
  zip_error_init(&err);
  zip_source_t* src = zip_source_buffer_create(nullptr, 0, 0, &err);
  if (!src) throw IOError(path.string(), std::string("libzip: ") + zip_error_strerror(&err));
  zip_t* za = zip_open_from_source(src, ZIP_TRUNCATE, &err);
  if (!za) {
    zip_source_free(src);
    throw IOError(path.string(), std::string("libzip: ") + zip_error_strerror(&err));
  }
  zip_source_keep(src);
  std::vector<std::vector<std::uint8_t>> keep;  // buffers must live until zip_close
  auto add = [&](const std::string& member, std::vector<std::uint8_t> bytes) {
    keep.push_back(std::move(bytes));
    zip_source_t* s = zip_source_buffer(za, keep.back().data(), keep.back().size(), 0);
    if (!s || zip_file_add(za, member.c_str(), s, ZIP_FL_OVERWRITE | ZIP_FL_ENC_UTF_8) < 0) {
      if (s) zip_source_free(s);
      throw IOError(path.string(), "libzip: cannot add " + member + ": " + zip_strerror(za));
    }
  };
  try {
    keep.reserve(arrays_.size() + texts_.size());
    for (const auto& [name, a] : arrays_) add(name + ".npy", encode_npy(a));
    for (const auto& [member, t] : texts_)
      add(member, std::vector<std::uint8_t>(t.begin(), t.end()));
  } catch (...) {
    zip_discard(za);
    zip_source_free(src);
    throw;
  }
  if (zip_close(za) < 0) {
    const std::string msg = zip_strerror(za);
    zip_discard(za);
    zip_source_free(src);
    throw IOError(path.string(), "libzip: " + msg);
  }
  // Read the finished archive back out of the buffer source.
  std::vector<char> bytes;
  if (zip_source_open(src) == 0) {
    zip_source_seek(src, 0, SEEK_END);
    const zip_int64_t n = zip_source_tell(src);
    zip_source_seek(src, 0, SEEK_SET);
    bytes.resize(static_cast<size_t>(std::max<zip_int64_t>(n, 0)));
    if (n > 0 && zip_source_read(src, bytes.data(), static_cast<zip_uint64_t>(n)) != n)
      bytes.clear();
    zip_source_close(src);
  }
  zip_source_free(src);
  if (bytes.empty()) throw IOError(path.string(), "libzip: could not retrieve the archive");
  write_file_atomic(
      path, [&](std::ostream& out) { out.write(bytes.data(), std::streamsize(bytes.size())); });
}

NpzReader::NpzReader(const std::filesystem::path& path) : path_(path) {
  const std::string where = path.string();
  if (!std::filesystem::exists(path)) throw IOError(where, "no such file");
  int code = 0;
  zip_t* za = zip_open(where.c_str(), ZIP_RDONLY | ZIP_CHECKCONS, &code);
  if (!za) {
    zip_error_t err;
    zip_error_init_with_code(&err, code);
    const std::string msg = zip_error_strerror(&err);
    zip_error_fini(&err);
    throw IOError(where, "not a readable model/npz archive (" + msg + "; truncated or corrupt?)");
  }
  std::unique_ptr<zip_t, decltype(&zip_discard)> guard(za, &zip_discard);
  const zip_int64_t n = zip_get_num_entries(za, 0);
  for (zip_int64_t i = 0; i < n; ++i) {
    zip_stat_t st;
    if (zip_stat_index(za, static_cast<zip_uint64_t>(i), 0, &st) != 0) {
      throw IOError(where, "cannot stat archive member " + std::to_string(i));
    }
    const std::string name = st.name;
    if (st.size > (1ULL << 34)) throw IOError(where, "member " + name + " has an absurd size");
    zip_file_t* zf = zip_fopen_index(za, static_cast<zip_uint64_t>(i), 0);
    if (!zf) throw IOError(where, "cannot open member " + name + ": " + zip_strerror(za));
    std::vector<std::uint8_t> bytes(static_cast<size_t>(st.size));
    const zip_int64_t got = zip_fread(zf, bytes.data(), st.size);
    // libzip compares the CRC only when a read reaches the end of the member, so read once more:
    // that read must return 0 (end) — -1 is a CRC mismatch, > 0 more data than the header says.
    // Without it a flipped byte that still inflates to the stated size would go unnoticed.
    std::uint8_t extra = 0;
    std::string damage;  // empty: the member is intact
    // libzip's text for the member's error; it can be "No error" when the inflated stream
    // merely ends early, which says nothing.
    const auto zip_reason = [zf] {
      const std::string e = zip_file_strerror(zf);
      return e.empty() || e == "No error" ? std::string("its compressed data is damaged") : e;
    };
    if (got < 0) {
      damage = zip_reason();
    } else if (got != static_cast<zip_int64_t>(st.size)) {
      damage = "it holds " + std::to_string(got) + " of the " + std::to_string(st.size) +
               " bytes its header states";
    } else {
      const zip_int64_t more = zip_fread(zf, &extra, 1);
      if (more < 0)
        damage = zip_reason();
      else if (more > 0)
        damage = "it holds more bytes than its header states";
    }
    zip_fclose(zf);
    if (!damage.empty())
      throw IOError(where, "member " + name + " is corrupt (" + damage +
                               "); the file is damaged: write it again or copy it anew");
    if (name.size() > 4 && name.substr(name.size() - 4) == ".npy") {
      arrays_[name.substr(0, name.size() - 4)] = decode_npy(bytes, where + ":" + name);
    } else {
      texts_[name] = std::string(bytes.begin(), bytes.end());
    }
  }
}

const NpyArray& NpzReader::array(const std::string& name) const {
  auto it = arrays_.find(name);
  if (it == arrays_.end()) throw IOError(path_.string(), "array \"" + name + "\" missing");
  return it->second;
}

const std::string& NpzReader::text(const std::string& member) const {
  auto it = texts_.find(member);
  if (it == texts_.end()) throw IOError(path_.string(), "member \"" + member + "\" missing");
  return it->second;
}

std::vector<std::string> NpzReader::array_names() const {
  std::vector<std::string> out;
  for (const auto& [k, v] : arrays_) out.push_back(k);
  return out;
}

}  // namespace bodyshape
