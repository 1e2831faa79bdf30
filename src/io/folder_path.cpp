#include "bodyshape/io/folder_path.h"

#include <algorithm>
#include <system_error>

#include "bodyshape/core/error.h"

namespace bodyshape {

namespace fs = std::filesystem;

bool is_inside(const fs::path& path, const fs::path& folder) {
  std::error_code ec;
  const fs::path p = fs::weakly_canonical(fs::absolute(path), ec);
  if (ec) return false;
  const fs::path f = fs::weakly_canonical(fs::absolute(folder), ec);
  if (ec) return false;
  // Component-wise prefix: "/a/bc" is not inside "/a/b". A trailing separator of `f` is an
  // empty last component, which is skipped.
  auto fi = f.begin(), pi = p.begin();
  for (; fi != f.end(); ++fi, ++pi) {
    if (fi->empty() && std::next(fi) == f.end()) break;
    if (pi == p.end() || *pi != *fi) return false;
  }
  return pi != p.end() && !pi->empty();
}

fs::path path_inside(const fs::path& folder, const std::string& entry, const fs::path& listing) {
  const auto refuse = [&](const std::string& why) {
    throw IOError(listing.string(), "lists the path \"" + entry + "\", which " + why +
                                        "; paths in it must stay inside " + folder.string());
  };
  if (entry.empty()) refuse("is empty");
  const fs::path p(entry);
  if (p.is_absolute() || p.has_root_name() || p.has_root_directory()) refuse("is absolute");
  for (const fs::path& part : p)
    if (part == "..") refuse("climbs out with \"..\"");
  const fs::path resolved = folder / p;
  if (!is_inside(resolved, folder)) refuse("leads outside through a symbolic link");
  return resolved;
}

}  // namespace bodyshape
