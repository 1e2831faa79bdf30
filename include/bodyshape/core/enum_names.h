// One table of names per enumeration, read both ways: to_string for files and messages, parse for
// command-line options and files.
#pragma once

#include <array>
#include <cstddef>
#include <string>
#include <string_view>
#include <utility>

#include "bodyshape/core/error.h"

namespace bodyshape {

template <class E, std::size_t N>
using EnumNames = std::array<std::pair<E, const char*>, N>;

/// The name of `e` in `names`; "unknown" for a value the table lacks.
template <class E, std::size_t N>
constexpr const char* enum_name(const EnumNames<E, N>& names, E e) {
  for (const auto& [value, name] : names)
    if (value == e) return name;
  return "unknown";
}

/// The value called `name` (ASCII letter case ignored). InvalidInput names `what` and every
/// accepted name otherwise, e.g. `unknown fit mode "x" (expected sequence or postures)`.
template <class E, std::size_t N>
E parse_enum(const EnumNames<E, N>& names, std::string_view name, std::string_view what) {
  const auto lower = [](char c) { return c >= 'A' && c <= 'Z' ? char(c - 'A' + 'a') : c; };
  for (const auto& [value, candidate] : names) {
    const std::string_view c(candidate);
    bool same = c.size() == name.size();
    for (std::size_t i = 0; same && i < c.size(); ++i) same = lower(c[i]) == lower(name[i]);
    if (same) return value;
  }
  std::string expected;
  for (std::size_t i = 0; i < N; ++i)
    expected += std::string(i == 0 ? "" : i + 1 == N ? " or " : ", ") + names[i].second;
  throw InvalidInput("unknown " + std::string(what) + " \"" + std::string(name) + "\" (expected " +
                     expected + ")");
}

}  // namespace bodyshape
