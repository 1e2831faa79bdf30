#include "test_util.h"

#include <sys/wait.h>
#include <array>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <stdexcept>

namespace bodyshape::testing {

std::filesystem::path makehuman_dir() {
  if (const char* env = std::getenv("BODYSHAPE_ASSETS"); env && *env) return env;
  return std::filesystem::path(BODYSHAPE_SOURCE_DIR) / ".." / "shared" / "makehuman";
}

TempDir::TempDir() {
  std::random_device rd;
  for (int attempt = 0; attempt < 100; ++attempt) {
    auto p = std::filesystem::temp_directory_path() /
             ("bodyshape-test-" + std::to_string(rd()) + std::to_string(rd()));
    if (std::filesystem::create_directory(p)) {
      path_ = p;
      return;
    }
  }
  throw std::runtime_error("cannot create a temporary directory");
}

TempDir::~TempDir() {
  std::error_code ec;
  std::filesystem::remove_all(path_, ec);
}

int run_cli(const std::string& args, std::string* output) {
  return run_shell(std::string("\"") + BODYSHAPE_CLI_PATH + "\" " + args, output);
}

int run_shell(const std::string& command, std::string* output) {
  const std::string cmd = command + " 2>&1";
  FILE* pipe = popen(cmd.c_str(), "r");
  if (!pipe) throw std::runtime_error("popen failed for: " + cmd);
  std::array<char, 4096> buf{};
  std::string out;
  size_t n;
  while ((n = fread(buf.data(), 1, buf.size(), pipe)) > 0) out.append(buf.data(), n);
  const int status = pclose(pipe);
  if (output) *output = out;
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

}  // namespace bodyshape::testing
