// What this build of bodyshape is made of: its version and every library it uses, with the
// version each reports (run time where the library can say, else that of its headers).
#pragma once

#include <string>
#include <vector>

namespace bodyshape {

struct LibraryVersion {
  std::string name;     ///< e.g. "Eigen"
  std::string version;  ///< e.g. "3.4.0"; "unversioned" for headers that carry none
  std::string use;      ///< what bodyshape uses it for
};

/// The libraries the bodyshape library is built with, in a fixed order. The command-line
/// tool adds its own (CLI11).
std::vector<LibraryVersion> library_versions();

/// The compiler and C++ standard of this build, e.g. "GCC 12.2.0, C++20".
std::string compiler_version();

}  // namespace bodyshape
