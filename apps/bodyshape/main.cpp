// bodyshape: body shape and posture under clothing (Wuhrer et al., CVIU 2014).
// main only collects the registered sub-commands, parses, and turns exceptions into one clear
// line on stderr and a non-zero exit code.
#include <iostream>
#include <map>

#include "bodyshape/core/error.h"
#include "commands.h"

namespace bodyshape::cli {

namespace {
std::multimap<int, CommandFactory>& registry() {
  static std::multimap<int, CommandFactory> r;
  return r;
}
}  // namespace

CommandRegistrar::CommandRegistrar(int order, CommandFactory factory) {
  registry().emplace(order, std::move(factory));
}

std::vector<CommandFactory> registered_commands() {
  std::vector<CommandFactory> out;
  for (auto& [order, f] : registry()) out.push_back(f);
  return out;
}

GlobalFlags& global_flags() {
  static GlobalFlags flags;
  return flags;
}

}  // namespace bodyshape::cli

int main(int argc, char** argv) {
  using namespace bodyshape::cli;
  CLI::App app{
      "bodyshape " BODYSHAPE_VERSION
      " - estimate the body shape and posture of a dressed person from 3D scans\n"
      "(Wuhrer, Pishchulin, Brunton, Shu, Lang: Estimation of Human Body Shape and Posture "
      "Under Clothing, CVIU 2014)"};
  app.require_subcommand(1);
  app.set_version_flag("--version", BODYSHAPE_VERSION);
  app.add_flag("-q,--quiet", global_flags().quiet, "No progress output");
  for (auto& factory : registered_commands()) factory(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  } catch (const bodyshape::Error& e) {
    std::cerr << "bodyshape: error: " << e.what() << "\n";
    return 1;
  } catch (const std::exception& e) {
    std::cerr << "bodyshape: internal error: " << e.what() << "\n";
    return 2;
  }
  return 0;
}
