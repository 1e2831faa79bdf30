// Arrays in NumPy's .npz format: a zip archive of .npy files (plus any text members such as
// JSON metadata), so every model file bodyshape writes opens with `numpy.load` alone.
// The zip container is libzip (Debian libzip-dev); the .npy header (format 1.0, a Python dict
// literal) is a few lines and written here.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

namespace bodyshape {

/// One array: a dtype ("<f8", "<f4", "<i4", "<i8", "|u1"), a shape (C order) and raw bytes.
struct NpyArray {
  std::string dtype;
  std::vector<std::int64_t> shape;
  std::vector<std::uint8_t> data;

  std::int64_t size() const;  ///< number of elements
  /// The array as a row-major matrix of doubles (1-D arrays become a column); converts from
  /// any supported dtype. InvalidInput for arrays of more than 2 dimensions.
  Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> to_double() const;
  Eigen::Matrix<std::int64_t, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> to_int() const;
};

/// Builds an archive in memory, then writes it atomically.
class NpzWriter {
 public:
  /// Adds a 2-D array of doubles ("<f8"), shape (rows, cols) in row-major order; a
  /// `as_vector` of true stores a 1-D array (rows·cols elements).
  template <typename Derived>
  void add(const std::string& name, const Eigen::DenseBase<Derived>& m, bool as_vector = false);
  void add_int(const std::string& name,
               const Eigen::Matrix<int, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>& m,
               bool as_vector = false);
  void add_raw(const std::string& name, NpyArray array);
  /// A non-array member (e.g. "meta.json"), stored under exactly this name.
  void add_text(const std::string& member, const std::string& text);
  /// Writes the archive (deflate-compressed) to a temporary and renames it over `path`.
  void write(const std::filesystem::path& path) const;

 private:
  std::map<std::string, NpyArray> arrays_;
  std::map<std::string, std::string> texts_;
};

/// Reads a whole archive; IOError naming the file for a missing, truncated or corrupt archive
/// or member (CRC errors are detected by libzip).
class NpzReader {
 public:
  explicit NpzReader(const std::filesystem::path& path);
  bool has(const std::string& name) const { return arrays_.count(name) > 0; }
  bool has_text(const std::string& member) const { return texts_.count(member) > 0; }
  /// The array `name` (stored as name.npy); IOError if absent.
  const NpyArray& array(const std::string& name) const;
  const std::string& text(const std::string& member) const;
  std::vector<std::string> array_names() const;
  const std::filesystem::path& path() const { return path_; }

 private:
  std::filesystem::path path_;
  std::map<std::string, NpyArray> arrays_;
  std::map<std::string, std::string> texts_;
};

/// Encodes/decodes one .npy file (format version 1.0/2.0, little-endian, C order).
std::vector<std::uint8_t> encode_npy(const NpyArray& a);
NpyArray decode_npy(const std::vector<std::uint8_t>& bytes, const std::string& source);

template <typename Derived>
void NpzWriter::add(const std::string& name, const Eigen::DenseBase<Derived>& m, bool as_vector) {
  NpyArray a;
  a.dtype = "<f8";
  if (as_vector)
    a.shape = {static_cast<std::int64_t>(m.size())};
  else
    a.shape = {static_cast<std::int64_t>(m.rows()), static_cast<std::int64_t>(m.cols())};
  a.data.resize(static_cast<size_t>(m.size()) * sizeof(double));
  auto* out = reinterpret_cast<double*>(a.data.data());
  for (Eigen::Index i = 0; i < m.rows(); ++i) {
    for (Eigen::Index j = 0; j < m.cols(); ++j) *out++ = static_cast<double>(m.derived()(i, j));
  }
  add_raw(name, std::move(a));
}

}  // namespace bodyshape
