// Sub-command registry of the CLI. Each cmd_*.cpp registers its sub-command with a static
// CommandRegistrar, so adding a command touches no shared file. Commands stay thin: parse flags
// into the library's Options structs, call the library, print the result.
#pragma once

#include <CLI/CLI.hpp>
#include <functional>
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

}  // namespace bodyshape::cli
