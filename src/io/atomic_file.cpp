#include "bodyshape/io/atomic_file.h"

#include <unistd.h>
#include <fstream>
#include <random>
#include <sstream>
#include <string>

#include "bodyshape/core/error.h"

namespace bodyshape {

namespace fs = std::filesystem;

void write_file_atomic(const fs::path& path, const std::function<void(std::ostream&)>& write) {
  if (path.empty()) throw IOError("<empty path>", "no output file name given");
  const fs::path parent = path.has_parent_path() ? path.parent_path() : fs::path(".");
  std::error_code ec;
  // Checked before anything is written: the rename would fail only after all the work.
  if (fs::is_directory(path, ec))
    throw IOError(path.string(), "is a folder, not a file; give the name of a file to write");
  if (fs::exists(parent, ec) && !fs::is_directory(parent, ec))
    throw IOError(path.string(),
                  "cannot be written: " + parent.string() + " is a file, not a folder");
  fs::create_directories(parent, ec);
  if (ec)
    throw IOError(path.string(), "cannot create folder " + parent.string() + ": " + ec.message());
  // A unique temporary in the same folder, so the rename is atomic (same file system).
  std::random_device rd;
  // (Built piecewise: GCC 12 warns falsely (-Wrestrict) on "." + std::string.)
  std::string tmp_name = ".";
  tmp_name += path.filename().string();
  tmp_name += ".tmp" + std::to_string(getpid()) + "-" + std::to_string(rd());
  const fs::path tmp = parent / tmp_name;
  try {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw IOError(path.string(), "cannot open for writing");
    write(out);
    out.flush();
    if (!out) throw IOError(path.string(), "write failed (disk full?)");
    out.close();
    if (out.fail()) throw IOError(path.string(), "closing the file failed");
    fs::rename(tmp, path, ec);
    if (ec)
      throw IOError(path.string(),
                    "cannot be replaced (" + ec.message() + "); the new contents were not written");
  } catch (...) {
    fs::remove(tmp, ec);
    throw;
  }
}

void write_text_atomic(const fs::path& path, std::string_view text) {
  write_file_atomic(
      path, [&](std::ostream& out) { out.write(text.data(), std::streamsize(text.size())); });
}

std::string read_text_file(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    throw IOError(path.string(), fs::exists(path) ? "cannot open for reading" : "no such file");
  }
  std::ostringstream ss;
  ss << in.rdbuf();
  if (in.bad()) throw IOError(path.string(), "read failed");
  return ss.str();
}

}  // namespace bodyshape
