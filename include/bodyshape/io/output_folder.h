// An output folder owned by one run. Two runs writing into one folder would mix their files, and
// a fresh run into the folder of an earlier one, killed midway, would leave the earlier
// result.json beside its own partial state, so that the folder looks finished. The owner holds
// an exclusive lock (flock on OUT/.bodyshape.lock) for its lifetime and removes result.json (the
// file whose presence marks a finished run, docs/FIT.md) before anything is written.
#pragma once

#include <filesystem>

namespace bodyshape {

class OutputFolder {
 public:
  enum class Mode {
    kFresh,   ///< the folder must be new or empty (the lock file aside)
    kResume,  ///< an interrupted run in it continues: its files stay
    kForce,   ///< whatever the folder holds is removed first
  };

  /// Creates `path` if needed and takes the lock. IOError naming the folder if it is a file,
  /// cannot be created or written, is locked by another run, or (kFresh) is not empty.
  OutputFolder(const std::filesystem::path& path, Mode mode);
  ~OutputFolder();
  OutputFolder(const OutputFolder&) = delete;
  OutputFolder& operator=(const OutputFolder&) = delete;

  const std::filesystem::path& path() const { return path_; }

  /// Name of the lock file inside the folder.
  static constexpr const char* kLockName = ".bodyshape.lock";

 private:
  std::filesystem::path path_;
  int fd_ = -1;
};

}  // namespace bodyshape
