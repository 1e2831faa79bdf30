// Locating, verifying and downloading the MakeHuman CC0 assets (docs/ASSETS.md).
//
// The assets are never part of the repository. The project carries two plain lists instead,
// data/makehuman/MANIFEST.tsv (local path, origin repository, pinned commit, path there) and
// data/makehuman/SHA256SUMS (`sha256sum` format, paths relative to the asset folder). A folder
// is usable only if every file of SHA256SUMS is present with that checksum.
//
// Search order (first folder that verifies wins):
//   1. AssetsOptions::dir (the CLI's --assets DIR): explicit, so a failure is an error;
//   2. $BODYSHAPE_ASSETS: explicit too, a failure is an error;
//   3. <source tree>/../shared/makehuman (BODYSHAPE_SOURCE_DIR);
//   4. the per-user cache, AssetsOptions::cache_dir; files missing there are downloaded from
//      their origin repositories at the pinned commits (unless download is off), each checked
//      against its SHA-256 before it is renamed into place.
#pragma once

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

namespace bodyshape {

/// GitHub's raw-file URL; {repo}, {commit} and {path} are replaced by the MANIFEST.tsv columns
/// repository, commit and path_in_repository (the path URL-escaped per segment).
inline constexpr const char* kGitHubRawUrlTemplate =
    "https://raw.githubusercontent.com/{repo}/{commit}/{path}";
/// GitHub's URL for the content of a Git LFS file (the raw URL only serves the LFS pointer).
inline constexpr const char* kGitHubLfsUrlTemplate =
    "https://media.githubusercontent.com/media/{repo}/{commit}/{path}";

/// A progress report. Calls are serialised (never concurrent) but may come from worker threads.
struct AssetsProgress {
  enum class Stage { Verify, Download };
  Stage stage = Stage::Verify;
  std::size_t files_done = 0;
  std::size_t files_total = 0;
  std::uint64_t bytes_done = 0;   ///< bytes hashed (Verify) or received (Download)
  std::uint64_t bytes_total = 0;  ///< total bytes to hash; 0 when unknown (Download)
  std::string file;               ///< the file just finished, relative to the asset folder
};

struct AssetsOptions {
  /// Asset folder given explicitly (--assets). Empty: search ($BODYSHAPE_ASSETS, source tree,
  /// cache). If it does not verify, locate_assets throws; nothing else is tried.
  std::filesystem::path dir;
  /// Download the missing files into cache_dir when no folder verifies.
  bool download = true;
  /// Download / cache folder. Empty: $XDG_CACHE_HOME/bodyshape/makehuman, else
  /// ~/.cache/bodyshape/makehuman (default_assets_cache_dir()).
  std::filesystem::path cache_dir;
  /// Also try $BODYSHAPE_ASSETS and <source>/../shared/makehuman when dir is empty. Tests turn
  /// this off to be independent of the machine.
  bool search = true;
  /// Trust a folder whose files have the same sizes and modification times as when it last
  /// verified (a stamp file in cache_dir), instead of hashing it again. false = always hash.
  bool use_stamp = true;
  /// The lists. Empty: <source>/data/makehuman/MANIFEST.tsv and .../SHA256SUMS.
  std::filesystem::path manifest;
  std::filesystem::path checksums;
  /// Where files are fetched from (see kGitHubRawUrlTemplate); tests use file:// mirrors.
  std::string url_template = kGitHubRawUrlTemplate;
  /// Where a file is fetched from when url_template served a Git LFS pointer.
  std::string lfs_url_template = kGitHubLfsUrlTemplate;
  /// Parallel downloads (I/O bound, so more than the core count pays).
  int download_threads = 6;
  /// Seconds to wait for a connection; a stalled transfer (< 1 byte/s) aborts after
  /// stall_timeout_s.
  long connect_timeout_s = 15;
  long stall_timeout_s = 30;
  /// Attempts per file for transient failures (HTTP 5xx / 429, dropped connections).
  int attempts = 3;
  /// Optional progress callback (see AssetsProgress).
  std::function<void(const AssetsProgress&)> progress;
};

/// The verification of one folder against SHA256SUMS.
struct AssetsCheck {
  std::filesystem::path dir;
  std::string origin;                   ///< "--assets", "$BODYSHAPE_ASSETS", "source tree", "cache"
  std::size_t files_total = 0;          ///< entries of SHA256SUMS
  std::size_t files_ok = 0;             ///< present with the right checksum
  std::uint64_t bytes = 0;              ///< total size of the files that are present
  std::vector<std::string> missing;     ///< relative paths, sorted
  std::vector<std::string> mismatched;  ///< relative paths, sorted
  bool from_stamp = false;              ///< answered from an up-to-date stamp, not by hashing
  bool ok() const { return files_total > 0 && files_ok == files_total; }
  /// "981 of 981 files verified" or "3 missing (base/base.obj, ...), 1 mismatched (...)".
  std::string summary() const;
};

struct AssetsResult {
  std::filesystem::path dir;           ///< the verified asset folder
  std::string origin;                  ///< which candidate it is (as AssetsCheck::origin)
  std::size_t files_verified = 0;      ///< entries of SHA256SUMS, all verified
  std::size_t files_downloaded = 0;    ///< fetched by this call
  std::uint64_t bytes_downloaded = 0;  ///< payload bytes fetched by this call
  std::vector<AssetsCheck> checked;    ///< every folder looked at, in search order
};

/// ~/.cache-style default of AssetsOptions::cache_dir: $XDG_CACHE_HOME/bodyshape/makehuman if
/// XDG_CACHE_HOME is an absolute path, else $HOME/.cache/bodyshape/makehuman. Error if neither
/// is set.
std::filesystem::path default_assets_cache_dir();

/// Lower-case hex SHA-256 of a file's contents (OpenSSL EVP). IOError if unreadable.
std::string sha256_file(const std::filesystem::path& file);

/// Verifies `dir` against the checksum list of `options` (hashing in parallel; the stamp is
/// used and refreshed if options.use_stamp). Never throws for a bad folder (that is the
/// result); throws IOError if the checksum list itself is unreadable or malformed.
AssetsCheck verify_assets(const std::filesystem::path& dir, const AssetsOptions& options = {});

/// Finds (and if needed downloads) a verified asset folder; see the search order above.
/// Throws IOError when an explicit folder fails verification, and Error when nothing verifies
/// and the download is off or fails: the message says what is missing, where it looked, why
/// the download failed (curl's reason) and how to fix it.
AssetsResult locate_assets(const AssetsOptions& options = {});

/// locate_assets(options).dir: the verified folder other modules read the assets from. Cheap
/// once a folder has verified (stamp check: one stat per file).
std::filesystem::path assets_dir(const AssetsOptions& options = {});

}  // namespace bodyshape
