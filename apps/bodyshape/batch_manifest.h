// The manifest of `bodyshape batch` (docs/BATCH.md): one fit per CSV line or JSON array element,
// each read into a FitRequest, or into the reason it cannot run. A bad entry never stops the
// others; only a manifest that cannot be read at all (not CSV or JSON, a broken header) does.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "fit_command.h"

namespace bodyshape::cli {

struct BatchEntry {
  std::string id;     ///< as given (empty if it is missing or not a string)
  long line = 0;      ///< CSV: the line number (the header is line 1); JSON: the array index
  std::string where;  ///< "FILE:LINE" (CSV) or "FILE[INDEX]" (JSON), to start messages with
  /// The fit to run, its `out` left empty (the batch sets it to DIR/ID). Paths are absolute.
  FitRequest request;
  std::string error;  ///< why the entry cannot run; empty: it can
};

/// The manifest's field names, in the order the docs and messages list them.
const std::vector<std::string>& batch_manifest_fields();

/// Reads the manifest: `.json` (or a file starting with '[') as a JSON array of objects,
/// anything else as CSV with a header line. Relative paths and glob patterns are resolved
/// against the manifest's folder; every file is checked to exist, every value to be in range.
/// IOError naming the file (and line) if the manifest as a whole cannot be read.
std::vector<BatchEntry> read_batch_manifest(const std::filesystem::path& file);

/// The files that `pattern` (absolute; `*`, `?` and `[...]` in any path component) matches,
/// sorted by name; a pattern without those characters is returned as is.
std::vector<std::filesystem::path> expand_glob(const std::filesystem::path& pattern);

}  // namespace bodyshape::cli
