// Atomic file output: write to a temporary file in the target's folder, flush, then rename.
// Every writer of bodyshape (meshes, JSON, CSV, BVH, model files) goes through this, so an
// interrupted or failing write never leaves a half-written file under the target's name.
#pragma once

#include <filesystem>
#include <functional>
#include <ostream>
#include <string_view>

namespace bodyshape {

/// Calls `write` with a binary stream on a temporary file next to `path`, then renames it to
/// `path`. Parent folders are created. If `write` throws or the stream fails, the temporary is
/// removed, `path` is untouched, and IOError (or the thrown exception) propagates.
void write_file_atomic(const std::filesystem::path& path,
                       const std::function<void(std::ostream&)>& write);

/// Writes `text` to `path` atomically.
void write_text_atomic(const std::filesystem::path& path, std::string_view text);

/// Reads a whole file; IOError naming the file if it cannot be opened or read.
std::string read_text_file(const std::filesystem::path& path);

}  // namespace bodyshape
