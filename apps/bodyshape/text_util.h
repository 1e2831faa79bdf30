// Small text helpers shared by the batch manifest reader and the Slurm scripts.
#pragma once

#include <string>

namespace bodyshape::cli {

/// `s` without leading and trailing spaces, tabs and line breaks.
inline std::string trim(const std::string& s) {
  const size_t b = s.find_first_not_of(" \t\r\n");
  if (b == std::string::npos) return {};
  return s.substr(b, s.find_last_not_of(" \t\r\n") - b + 1);
}

}  // namespace bodyshape::cli
