#include "bodyshape/io/output_folder.h"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <system_error>

#include "bodyshape/core/error.h"

namespace bodyshape {

namespace fs = std::filesystem;

OutputFolder::OutputFolder(const fs::path& path, Mode mode) : path_(path) {
  const std::string name = path.string();
  std::error_code ec;
  if (fs::exists(path, ec) && !fs::is_directory(path, ec))
    throw IOError(name, "exists and is not a folder; choose another --out");
  fs::create_directories(path, ec);
  if (ec) throw IOError(name, "cannot create the output folder (" + ec.message() + ")");
  const fs::path lock = path / kLockName;
  fd_ = ::open(lock.c_str(), O_CREAT | O_RDWR | O_CLOEXEC, 0644);
  if (fd_ < 0)
    throw IOError(name,
                  std::string("cannot write in the output folder (") + std::strerror(errno) + ")");
  if (::flock(fd_, LOCK_EX | LOCK_NB) != 0) {
    const int err = errno;
    ::close(fd_);
    fd_ = -1;
    if (err == EWOULDBLOCK)
      throw IOError(name, "is in use by another bodyshape run (it holds " + lock.string() +
                              "); wait for it or choose another --out");
    throw IOError(name, std::string("cannot lock the output folder (") + std::strerror(err) + ")");
  }
  try {
    bool empty = true;
    for (const fs::directory_entry& e : fs::directory_iterator(path)) {
      if (e.path().filename() == kLockName) continue;
      if (mode == Mode::kForce)
        fs::remove_all(e.path());
      else
        empty = false;
    }
    if (mode == Mode::kFresh && !empty)
      throw IOError(name,
                    "holds files of an earlier run; pass --resume to continue it or --force to "
                    "clear the folder first");
    fs::remove(path / "result.json");
  } catch (const fs::filesystem_error& e) {
    ::close(fd_);
    throw IOError(name, std::string("cannot prepare the output folder (") + e.what() + ")");
  } catch (...) {
    ::close(fd_);
    throw;
  }
}

OutputFolder::~OutputFolder() {
  if (fd_ >= 0) ::close(fd_);  // releases the lock
}

std::string format_bytes(double bytes) {
  static const char* const kUnits[] = {"B", "kB", "MB", "GB", "TB", "PB", "EB"};
  int u = 0;
  while (bytes >= 1000 && u < 6) {
    bytes /= 1000;
    ++u;
  }
  char text[32];
  std::snprintf(text, sizeof text, u == 0 ? "%.0f %s" : "%.1f %s", bytes, kUnits[u]);
  return text;
}

void require_free_space(const fs::path& folder, std::uintmax_t bytes, const std::string& what) {
  fs::path probe = fs::absolute(folder);
  std::error_code ec;
  while (!fs::exists(probe, ec) && probe.has_parent_path() && probe != probe.parent_path())
    probe = probe.parent_path();
  const fs::space_info space = fs::space(probe, ec);
  if (ec)
    throw IOError(folder.string(),
                  "cannot tell the free space of " + probe.string() + " (" + ec.message() + ")");
  if (space.available < bytes)
    throw IOError(folder.string(),
                  "needs about " + format_bytes(double(bytes)) + " for " + what + ", but only " +
                      format_bytes(double(space.available)) +
                      " are free there; choose another --out or make the output smaller");
}

}  // namespace bodyshape
