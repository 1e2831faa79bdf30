// Private to io/assets.cpp: the manifest's entries and their download (libcurl, one easy handle
// per worker thread, which is libcurl's thread-safety rule), checked against the SHA-256 list.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>
#include <unordered_map>
#include <vector>

#include "bodyshape/io/assets.h"

namespace bodyshape::asset_detail {

struct ManifestEntry {
  std::string local_path;  // relative to the asset folder
  std::string repo;        // owner/name on GitHub
  std::string commit;      // 40 hex digits
  std::string repo_path;   // path inside the repository
};

struct DownloadReport {
  size_t files = 0;
  std::uint64_t bytes = 0;
  std::vector<std::string> failures;  // "path: reason"
  std::string fatal;                  // the transport failure that stopped the download
  size_t not_attempted = 0;
};

/// SHA-256 of the bytes, 64 lower-case hex digits (OpenSSL EVP; defined in assets.cpp, which
/// hashes the lists and the folder with it).
std::string sha256_bytes(std::string_view data);

/// Downloads every entry of `todo` into `cache` (its local_path), each checked against
/// expected[local_path] before it is written (atomically); `o.download_threads` workers.
DownloadReport download(const std::vector<const ManifestEntry*>& todo,
                        const std::unordered_map<std::string, std::string>& expected,
                        const std::filesystem::path& cache, const AssetsOptions& o);

}  // namespace bodyshape::asset_detail
