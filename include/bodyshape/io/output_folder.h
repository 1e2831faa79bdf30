// An output folder owned by one run. Two runs writing into one folder would mix their files, and
// a fresh run into the folder of an earlier one, killed midway, would leave the earlier
// result.json beside its own partial state, so that the folder looks finished. The owner holds
// an exclusive lock (flock on OUT/.bodyshape.lock) for its lifetime and removes result.json (the
// file whose presence marks a finished run, docs/FIT.md) before anything is written.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>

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

/// Refuses an output that the disk cannot hold: IOError naming `folder` if the file system it
/// is on (that of its nearest existing ancestor) has fewer than `bytes` bytes available. `what`
/// says what needs the space, e.g. "520 meshes of 1605 vertices".
void require_free_space(const std::filesystem::path& folder, std::uintmax_t bytes,
                        const std::string& what);

/// A byte count for people: "812 B", "3.4 MB", "5.1 TB" (powers of 1000).
std::string format_bytes(double bytes);

}  // namespace bodyshape
