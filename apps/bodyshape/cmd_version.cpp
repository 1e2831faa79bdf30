// `bodyshape info`: what this build is and which libraries it uses.
#include <iostream>

#include "bodyshape/io/build_info.h"
#include "commands.h"

namespace bodyshape::cli {
namespace {

const CommandRegistrar kInfo(900, [](CLI::App& app) {
  auto* cmd = app.add_subcommand(
      "info", "Print the version, the compiler and every library this build uses, with versions");
  cmd->callback([] {
    std::vector<LibraryVersion> libraries = library_versions();
    libraries.push_back({"CLI11", CLI11_VERSION, "command-line parsing"});
    std::cout << "bodyshape " << BODYSHAPE_VERSION << "\ncompiler " << compiler_version()
              << "\nlibraries:\n";
    for (const LibraryVersion& l : libraries)
      std::cout << "  " << l.name << " " << l.version << ": " << l.use << "\n";
  });
});

}  // namespace
}  // namespace bodyshape::cli
