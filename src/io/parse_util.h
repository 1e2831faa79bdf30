// Private helpers of the mesh readers and writers: whitespace tokenising, strict number
// parsing with std::from_chars (locale-independent and fast), shortest round-trip number
// formatting with std::to_chars, and the checks every reader and writer shares.
#pragma once

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <string>
#include <string_view>
#include <system_error>
#include <vector>

#include "bodyshape/core/error.h"
#include "bodyshape/io/mesh_io.h"

namespace bodyshape::io_detail {

inline bool is_space(char c) {
  return c == ' ' || c == '\t' || c == '\r' || c == '\v' || c == '\f';
}

/// Pops the next token (separated by spaces, tabs or '\r') off the front of `s`; empty when
/// `s` holds no more tokens.
inline std::string_view next_token(std::string_view& s) {
  std::size_t i = 0;
  while (i < s.size() && is_space(s[i])) ++i;
  std::size_t j = i;
  while (j < s.size() && !is_space(s[j])) ++j;
  const std::string_view token = s.substr(i, j - i);
  s.remove_prefix(j);
  return token;
}

/// `s` without leading and trailing whitespace.
inline std::string_view trim(std::string_view s) {
  while (!s.empty() && is_space(s.front())) s.remove_prefix(1);
  while (!s.empty() && is_space(s.back())) s.remove_suffix(1);
  return s;
}

/// The tokens of a line (see next_token).
inline std::vector<std::string_view> split_tokens(std::string_view line) {
  std::vector<std::string_view> out;
  for (std::string_view t = next_token(line); !t.empty(); t = next_token(line)) out.push_back(t);
  return out;
}

/// Parses the whole of `s` as a number of type T with std::from_chars (a leading '+' allowed);
/// false if malformed, partial or out of range. For the MakeHuman text formats (.target,
/// .mhclo, .proxy) whose readers report their own messages.
template <typename T>
bool parse_number(std::string_view s, T& value) {
  if (!s.empty() && s.front() == '+') s.remove_prefix(1);
  const char* end = s.data() + s.size();
  const auto res = std::from_chars(s.data(), end, value);
  return res.ec == std::errc() && res.ptr == end;
}

enum class NumberStatus { kOk, kMalformed, kOverflow };

/// Parses the whole of `token` as a double ("nan" and "inf" parse: the callers reject them
/// with a message of their own). A leading '+' is accepted. Values too small for a double
/// become the nearest representable value (subnormal or zero), as strtod does; values too
/// large are kOverflow.
inline NumberStatus parse_double(std::string_view token, double& out) {
  if (!token.empty() && token.front() == '+') token.remove_prefix(1);
  if (token.empty() || token.front() == '+') return NumberStatus::kMalformed;
  const char* end = token.data() + token.size();
  const auto [ptr, ec] = std::from_chars(token.data(), end, out);
  if (ec == std::errc::result_out_of_range && ptr == end) {
    // from_chars reports underflow and overflow alike; strtod tells them apart. Rare path,
    // so the copy into a NUL-terminated buffer does not matter.
    const std::string copy(token);
    errno = 0;
    const double v = std::strtod(copy.c_str(), nullptr);
    if (std::isinf(v)) return NumberStatus::kOverflow;
    out = v;
    return NumberStatus::kOk;
  }
  if (ec != std::errc() || ptr != end) return NumberStatus::kMalformed;
  return NumberStatus::kOk;
}

/// Parses the whole of `token` as a decimal integer (leading '+' or '-' allowed).
inline NumberStatus parse_integer(std::string_view token, long long& out) {
  if (!token.empty() && token.front() == '+') token.remove_prefix(1);
  if (token.empty() || token.front() == '+') return NumberStatus::kMalformed;
  const char* end = token.data() + token.size();
  const auto [ptr, ec] = std::from_chars(token.data(), end, out);
  if (ec == std::errc::result_out_of_range) return NumberStatus::kOverflow;
  if (ec != std::errc() || ptr != end) return NumberStatus::kMalformed;
  return NumberStatus::kOk;
}

/// Shows a token in an error message: quoted, and cut short if it is long.
inline std::string quote(std::string_view token) {
  constexpr std::size_t kMax = 40;
  std::string s = "'";
  s.append(token.substr(0, kMax));
  if (token.size() > kMax) s += "...";
  s += "'";
  return s;
}

/// Appends `v` in the shortest form that parses back to exactly the same double
/// (std::to_chars without a precision guarantees the round trip, like max_digits10 does,
/// with fewer digits).
inline void append_double(std::string& out, double v) {
  char buf[32];
  const auto [ptr, ec] = std::to_chars(buf, buf + sizeof(buf), v);
  out.append(buf, ec == std::errc() ? ptr : buf);
}

inline void append_int(std::string& out, long long v) {
  char buf[24];
  const auto [ptr, ec] = std::to_chars(buf, buf + sizeof(buf), v);
  out.append(buf, ec == std::errc() ? ptr : buf);
}

/// The largest element count a reader accepts: options.max_elements, and never more than an
/// Eigen/int index can address (face indices are int).
inline long long element_limit(const MeshReadOptions& options) {
  return std::min<long long>(options.max_elements, std::numeric_limits<int>::max() / 2);
}

/// Rejects reader options that make no sense (InvalidInput: the caller's fault, not the file's).
inline void check_read_options(const MeshReadOptions& options, const char* function) {
  if (!std::isfinite(options.scale) || options.scale == 0.0) {
    throw InvalidInput(std::string(function) + ": options.scale must be finite and non-zero, got " +
                       std::to_string(options.scale));
  }
  if (options.max_elements < 0) {
    throw InvalidInput(std::string(function) + ": options.max_elements must be >= 0, got " +
                       std::to_string(options.max_elements));
  }
}

/// Validates a mesh before it is written (InvalidInput naming the writer, the file and the
/// problem), so a broken mesh never reaches the disk.
void check_mesh_for_writing(const Mesh& mesh, const std::string& function, const std::string& path);

}  // namespace bodyshape::io_detail
