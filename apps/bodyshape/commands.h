// Sub-command registry of the CLI. Each cmd_*.cpp registers its sub-command with a static
// CommandRegistrar, so adding a command touches no shared file. Commands stay thin: parse flags
// into the library's Options structs, call the library, print the result.
#pragma once

#include <CLI/CLI.hpp>
#include <cmath>
#include <functional>
#include <sstream>
#include <string>
#include <vector>

namespace bodyshape::cli {

/// Adds a sub-command to `app`; called once by main before parsing.
using CommandFactory = std::function<void(CLI::App& app)>;

struct CommandRegistrar {
  CommandRegistrar(int order, CommandFactory factory);
};

/// The registered factories, sorted by their order (the order `--help` lists them in).
std::vector<CommandFactory> registered_commands();

/// Global flags every command sees.
struct GlobalFlags {
  bool quiet = false;  ///< no progress bars
};
GlobalFlags& global_flags();

/// A check for floating-point options: a finite number in [lo, hi]. CLI::Range alone lets NaN
/// through (every comparison with NaN is false), so "nan" and "inf" are refused here by name.
inline CLI::Validator finite_range(double lo, double hi) {
  std::ostringstream description;
  description << "FLOAT in [" << lo << " - " << hi << "]";
  return CLI::Validator(
      [lo, hi](std::string& input) -> std::string {
        double v = 0;
        if (!CLI::detail::lexical_cast(input, v)) return "'" + input + "' is not a number";
        if (!std::isfinite(v)) return "'" + input + "' is not a finite number";
        if (v < lo || v > hi) {
          std::ostringstream m;
          m << "value " << input << " is not in [" << lo << ", " << hi << "]";
          return m.str();
        }
        return {};
      },
      description.str());
}

/// A check for `--decimate N`: 0 (no decimation) or a vertex count in [100, 10 000 000].
inline CLI::Validator decimation_target() {
  return CLI::Validator(
      [](std::string& input) -> std::string {
        int n = -1;
        if (!CLI::detail::lexical_cast(input, n) || !(n == 0 || (n >= 100 && n <= 10000000)))
          return "'" + input + "' is neither 0 nor a vertex count in [100, 10000000]";
        return {};
      },
      "0 or INT in [100 - 10000000]");
}

}  // namespace bodyshape::cli
