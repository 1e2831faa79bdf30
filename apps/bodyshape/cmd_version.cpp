// `bodyshape info`: what this build is and which libraries it uses.
#include <iostream>

#include <Eigen/Core>

#include "commands.h"

namespace bodyshape::cli {
namespace {

const CommandRegistrar kInfo(900, [](CLI::App& app) {
  auto* cmd = app.add_subcommand("info", "Print the version and the libraries this build uses");
  cmd->callback([] {
    std::cout << "bodyshape " << BODYSHAPE_VERSION << "\nEigen " << EIGEN_WORLD_VERSION << "."
              << EIGEN_MAJOR_VERSION << "." << EIGEN_MINOR_VERSION << "\n";
  });
});

}  // namespace
}  // namespace bodyshape::cli
