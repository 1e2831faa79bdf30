// Shared helpers of the test suite.
#pragma once

#include <Eigen/Core>
#include <Eigen/SparseCore>
#include <filesystem>
#include <string>

namespace bodyshape::testing {

/// The MakeHuman assets folder the tests use: $BODYSHAPE_ASSETS, else ../shared/makehuman
/// beside the source tree. Tests that need assets fail (not skip) when it is missing, so a
/// broken checkout cannot pass silently.
std::filesystem::path makehuman_dir();

/// A fresh empty folder under the system temp dir, removed when the object dies.
class TempDir {
 public:
  TempDir();
  ~TempDir();
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  const std::filesystem::path& path() const { return path_; }
  std::filesystem::path operator/(const std::string& name) const { return path_ / name; }

 private:
  std::filesystem::path path_;
};

/// Runs the built CLI with `args` (a shell-quoted string); returns its exit code, and its
/// combined stdout+stderr in `output` if given.
int run_cli(const std::string& args, std::string* output = nullptr);
/// Runs `command` with /bin/sh; its exit code, and its stdout and stderr in `output`.
int run_shell(const std::string& command, std::string* output = nullptr);

/// A row-major sparse matrix (skinning weights, joint regressors) as a dense one, for exact
/// comparisons.
inline Eigen::MatrixXd dense(const Eigen::SparseMatrix<double, Eigen::RowMajor>& m) {
  return Eigen::MatrixXd(m);
}

}  // namespace bodyshape::testing
