// Paths that a file of a folder lists (the meshes of database.json, the outputs named in a fit's
// result.json) are confined to that folder: a listed path is followed only if it stays inside,
// so a crafted or damaged file cannot make a reader open files elsewhere.
#pragma once

#include <filesystem>
#include <string>

namespace bodyshape {

/// Whether `path` lies inside `folder` (strictly: not the folder itself) once both are made
/// absolute and normal and their symbolic links are followed (weakly_canonical, so neither
/// needs to exist).
bool is_inside(const std::filesystem::path& path, const std::filesystem::path& folder);

/// `entry`, a path listed in the file `listing` of `folder`, resolved inside `folder`. IOError
/// naming `listing` and the entry if it is empty, absolute, has a ".." component, or leads
/// outside the folder through a symbolic link.
std::filesystem::path path_inside(const std::filesystem::path& folder, const std::string& entry,
                                  const std::filesystem::path& listing);

}  // namespace bodyshape
