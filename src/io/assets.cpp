// Asset location and verification; see include/bodyshape/io/assets.h and docs/ASSETS.md. SHA-256
// comes from OpenSSL (EVP), hashing of the folder is parallel with OpenMP; the download is in
// asset_download.cpp. Nothing is hand-written here that those libraries do.
#include "bodyshape/io/assets.h"

#include <openssl/evp.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <fstream>
#include <memory>
#include <mutex>
#include <set>
#include <sstream>
#include <string_view>
#include <unordered_map>

#include "bodyshape/core/error.h"
#include "bodyshape/io/atomic_file.h"
#include "io/asset_download.h"

namespace bodyshape {

namespace fs = std::filesystem;
using asset_detail::DownloadReport;
using asset_detail::ManifestEntry;
using asset_detail::sha256_bytes;

namespace {

// ---------------------------------------------------------------------------------------------
// The two lists.

struct SumEntry {
  std::string path;    // relative to the asset folder
  std::string sha256;  // 64 lower-case hex digits
};

struct Checksums {
  fs::path file;
  std::string content_sha256;  // of the list itself: a stamp is only valid for the same list
  std::vector<SumEntry> entries;
};

fs::path default_list(const char* name) {
  return fs::path(BODYSHAPE_SOURCE_DIR) / "data" / "makehuman" / name;
}

bool is_hex(std::string_view s) {
  return std::all_of(s.begin(), s.end(), [](char c) {
    return (c >= '0' && c <= '9') || (c >= 'a' && c <= 'f') || (c >= 'A' && c <= 'F');
  });
}

std::string lower(std::string s) {
  for (char& c : s) c = char(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

// A relative path that stays inside the folder it is joined to: downloads write to
// cache_dir / path, so "..", absolute paths and empty segments are rejected.
std::string check_relative_path(std::string_view p) {
  if (p.empty()) return "empty path";
  if (p.front() == '/') return "absolute path '" + std::string(p) + "'";
  if (p.find('\\') != std::string_view::npos) return "backslash in path '" + std::string(p) + "'";
  for (char c : p) {
    if (static_cast<unsigned char>(c) < 0x20) return "control character in path";
  }
  size_t start = 0;
  while (start <= p.size()) {
    const size_t end = std::min(p.find('/', start), p.size());
    const std::string_view seg = p.substr(start, end - start);
    if (seg.empty() || seg == "." || seg == "..") {
      return "path '" + std::string(p) + "' has an empty, '.' or '..' segment";
    }
    start = end + 1;
  }
  return {};
}

std::vector<std::string_view> split_lines(std::string_view text) {
  std::vector<std::string_view> lines;
  size_t start = 0;
  while (start < text.size()) {
    size_t end = text.find('\n', start);
    if (end == std::string_view::npos) end = text.size();
    std::string_view line = text.substr(start, end - start);
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    lines.push_back(line);
    start = end + 1;
  }
  return lines;
}

std::string sha256_hex(const unsigned char* digest, unsigned len) {
  static const char* kHex = "0123456789abcdef";
  std::string out(2 * len, '0');
  for (unsigned i = 0; i < len; ++i) {
    out[2 * i] = kHex[digest[i] >> 4];
    out[2 * i + 1] = kHex[digest[i] & 15];
  }
  return out;
}

}  // namespace

std::string asset_detail::sha256_bytes(std::string_view data) {
  unsigned char digest[EVP_MAX_MD_SIZE];
  unsigned len = 0;
  if (EVP_Digest(data.data(), data.size(), digest, &len, EVP_sha256(), nullptr) != 1) {
    throw Error("OpenSSL EVP_Digest(SHA-256) failed");
  }
  return sha256_hex(digest, len);
}

namespace {

// `sha256sum` format: "<64 hex> <space or *><path>", paths relative to the asset folder.
Checksums read_checksums(const fs::path& file) {
  Checksums sums;
  sums.file = file;
  const std::string text = read_text_file(file);
  sums.content_sha256 = sha256_bytes(text);
  std::set<std::string> seen;
  long line_no = 0;
  for (std::string_view line : split_lines(text)) {
    ++line_no;
    if (line.empty()) continue;
    if (line.size() < 67 || !is_hex(line.substr(0, 64)) || line[64] != ' ' ||
        (line[65] != ' ' && line[65] != '*')) {
      throw IOError(file.string(), line_no,
                    "not a sha256sum line (expected 64 hex digits, two spaces, a path)");
    }
    SumEntry e{std::string(line.substr(66)), lower(std::string(line.substr(0, 64)))};
    if (const std::string bad = check_relative_path(e.path); !bad.empty()) {
      throw IOError(file.string(), line_no, bad);
    }
    if (!seen.insert(e.path).second) {
      throw IOError(file.string(), line_no, "duplicate entry for '" + e.path + "'");
    }
    sums.entries.push_back(std::move(e));
  }
  if (sums.entries.empty()) throw IOError(file.string(), "no checksums in the list");
  return sums;
}

// MANIFEST.tsv: a header "local_path repository commit path_in_repository" (tab-separated),
// then one file per line.
std::vector<ManifestEntry> read_manifest(const fs::path& file) {
  const std::string text = read_text_file(file);
  const auto lines = split_lines(text);
  if (lines.empty() || lines[0] != "local_path\trepository\tcommit\tpath_in_repository") {
    throw IOError(file.string(), 1,
                  "expected the header 'local_path<TAB>repository<TAB>commit<TAB>"
                  "path_in_repository'");
  }
  std::vector<ManifestEntry> out;
  for (size_t i = 1; i < lines.size(); ++i) {
    const long line_no = long(i) + 1;
    if (lines[i].empty()) continue;
    std::vector<std::string> f;
    std::string_view rest = lines[i];
    for (size_t tab; (tab = rest.find('\t')) != std::string_view::npos;
         rest.remove_prefix(tab + 1)) {
      f.emplace_back(rest.substr(0, tab));
    }
    f.emplace_back(rest);
    if (f.size() != 4) {
      throw IOError(file.string(), line_no,
                    "expected 4 tab-separated fields, found " + std::to_string(f.size()));
    }
    if (const std::string bad = check_relative_path(f[0]); !bad.empty()) {
      throw IOError(file.string(), line_no, bad);
    }
    if (f[1].find('/') == std::string::npos || !check_relative_path(f[1]).empty()) {
      throw IOError(file.string(), line_no, "repository '" + f[1] + "' is not owner/name");
    }
    if (f[2].size() != 40 || !is_hex(f[2])) {
      throw IOError(file.string(), line_no, "commit '" + f[2] + "' is not 40 hex digits");
    }
    if (const std::string bad = check_relative_path(f[3]); !bad.empty()) {
      throw IOError(file.string(), line_no, bad);
    }
    out.push_back({f[0], f[1], f[2], f[3]});
  }
  return out;
}

fs::path checksums_path(const AssetsOptions& o) {
  return o.checksums.empty() ? default_list("SHA256SUMS") : o.checksums;
}
fs::path manifest_path(const AssetsOptions& o) {
  return o.manifest.empty() ? default_list("MANIFEST.tsv") : o.manifest;
}
fs::path cache_path(const AssetsOptions& o) {
  return o.cache_dir.empty() ? default_assets_cache_dir() : o.cache_dir;
}

std::string format_bytes(std::uint64_t b) {
  std::ostringstream s;
  s.precision(1);
  s << std::fixed << double(b) / 1e6 << " MB";
  return s.str();
}

std::string list_some(const std::vector<std::string>& v, size_t n = 3) {
  std::string s;
  for (size_t i = 0; i < v.size() && i < n; ++i) s += (i ? ", " : "") + v[i];
  if (v.size() > n) s += ", ...";
  return s;
}

// ---------------------------------------------------------------------------------------------
// The "verified" stamp: sizes and modification times of every listed file at the time the
// folder last verified by hashing, for the same checksum list. Any change (a file touched,
// replaced, resized, removed; a different list) makes the stamp stale and the folder is hashed
// again. Stamps live in the cache folder (the shared folder is read-only input).

// Returns the listing, or "" if a listed file is missing (then no stamp can match).
std::string stamp_listing(const fs::path& dir, const Checksums& sums) {
  std::string s = "bodyshape assets stamp 1\nsums " + sums.content_sha256 + "\n";
  for (const auto& e : sums.entries) {
    std::error_code ec;
    const fs::path p = dir / e.path;
    const auto size = fs::file_size(p, ec);
    if (ec) return {};
    const auto mtime = fs::last_write_time(p, ec);
    if (ec) return {};
    s += std::to_string(size) + " " + std::to_string(mtime.time_since_epoch().count()) + " " +
         e.path + "\n";
  }
  return s;
}

fs::path stamp_file(const fs::path& dir, const AssetsOptions& o) {
  std::error_code ec;
  fs::path canon = fs::weakly_canonical(dir, ec);
  if (ec) canon = fs::absolute(dir);
  // One stamp per folder, named by a hash of its canonical path.
  const std::string key = sha256_bytes(canon.string()).substr(0, 16);
  return cache_path(o) / (".verified-" + key);
}

std::uint64_t listed_bytes(const fs::path& dir, const Checksums& sums) {
  std::uint64_t total = 0;
  for (const auto& e : sums.entries) {
    std::error_code ec;
    const auto size = fs::file_size(dir / e.path, ec);
    if (!ec) total += size;
  }
  return total;
}

AssetsCheck verify_with(const fs::path& dir, const Checksums& sums, const AssetsOptions& o) {
  AssetsCheck check;
  check.dir = dir;
  check.files_total = sums.entries.size();

  fs::path stamp;
  std::string listing_before;
  if (o.use_stamp) {
    try {
      stamp = stamp_file(dir, o);
    } catch (const Error&) {
      // No cache location (no HOME): verify without a stamp.
    }
    if (!stamp.empty()) {
      listing_before = stamp_listing(dir, sums);
      std::error_code ec;
      if (!listing_before.empty() && fs::exists(stamp, ec)) {
        std::string stored;
        try {
          stored = read_text_file(stamp);
        } catch (const Error&) {
        }
        if (stored ==
            "dir " + fs::absolute(dir).lexically_normal().string() + "\n" + listing_before) {
          check.files_ok = check.files_total;
          check.bytes = listed_bytes(dir, sums);
          check.from_stamp = true;
          return check;
        }
      }
    }
  }

  const size_t n = sums.entries.size();
  std::vector<std::uint64_t> sizes(n, 0);
  std::vector<char> exists(n, 0);
  std::uint64_t bytes_total = 0;
  for (size_t i = 0; i < n; ++i) {
    std::error_code ec;
    const fs::path p = dir / sums.entries[i].path;
    if (fs::is_regular_file(p, ec)) {
      exists[i] = 1;
      sizes[i] = fs::file_size(p, ec);
      bytes_total += sizes[i];
    }
  }
  check.bytes = bytes_total;

  // 0 = ok, 1 = missing, 2 = mismatched (unreadable files count as mismatched).
  std::vector<char> state(n, 0);
  std::mutex progress_mutex;
  AssetsProgress progress{AssetsProgress::Stage::Verify, 0, n, 0, bytes_total, {}};
#pragma omp parallel for schedule(dynamic, 4)
  for (long i = 0; i < long(n); ++i) {
    const SumEntry& e = sums.entries[size_t(i)];
    if (!exists[size_t(i)]) {
      state[size_t(i)] = 1;
    } else {
      try {
        state[size_t(i)] = sha256_file(dir / e.path) == e.sha256 ? 0 : 2;
      } catch (const std::exception&) {
        state[size_t(i)] = 2;
      }
    }
    if (o.progress) {
      std::lock_guard<std::mutex> lock(progress_mutex);
      ++progress.files_done;
      progress.bytes_done += sizes[size_t(i)];
      progress.file = e.path;
      try {
        o.progress(progress);
      } catch (...) {
        // An exception must not leave an OpenMP region; progress is only a report.
      }
    }
  }
  for (size_t i = 0; i < n; ++i) {
    if (state[i] == 0) ++check.files_ok;
    if (state[i] == 1) check.missing.push_back(sums.entries[i].path);
    if (state[i] == 2) check.mismatched.push_back(sums.entries[i].path);
  }
  std::sort(check.missing.begin(), check.missing.end());
  std::sort(check.mismatched.begin(), check.mismatched.end());

  // Stamp only a folder that verified and did not change while it was hashed.
  if (check.ok() && !stamp.empty() && !listing_before.empty() &&
      stamp_listing(dir, sums) == listing_before) {
    try {
      write_text_atomic(
          stamp, "dir " + fs::absolute(dir).lexically_normal().string() + "\n" + listing_before);
    } catch (const std::exception&) {
      // A read-only cache only costs the next call a re-hash.
    }
  }
  return check;
}

std::string fix_hint(bool network) {
  return std::string("Fix: ") +
         (network ? "connect to the internet and run `bodyshape assets` again, or point "
                  : "point ") +
         "--assets DIR (or $BODYSHAPE_ASSETS) at a folder holding the MakeHuman assets "
         "(docs/ASSETS.md).";
}

std::string looked_at(const std::vector<AssetsCheck>& checked) {
  std::string s = "Looked at:";
  for (const auto& c : checked) s += "\n  " + c.origin + " " + c.dir.string() + ": " + c.summary();
  return s;
}

AssetsCheck check_candidate(const fs::path& dir, const std::string& origin, const Checksums& sums,
                            const AssetsOptions& o) {
  AssetsCheck c = verify_with(dir, sums, o);
  c.origin = origin;
  return c;
}

}  // namespace

// ---------------------------------------------------------------------------------------------

std::string AssetsCheck::summary() const {
  if (ok()) {
    return std::to_string(files_ok) + " of " + std::to_string(files_total) + " files verified (" +
           format_bytes(bytes) + (from_stamp ? ", unchanged since the last verification)" : ")");
  }
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) return "no such folder";
  std::string s;
  if (!missing.empty()) {
    s += std::to_string(missing.size()) + " of " + std::to_string(files_total) +
         " files missing (" + list_some(missing) + ")";
  }
  if (!mismatched.empty()) {
    s += std::string(s.empty() ? "" : ", ") + std::to_string(mismatched.size()) +
         " with the wrong checksum (" + list_some(mismatched) + ")";
  }
  return s;
}

fs::path default_assets_cache_dir() {
  if (const char* xdg = std::getenv("XDG_CACHE_HOME"); xdg && *xdg && fs::path(xdg).is_absolute()) {
    return fs::path(xdg) / "bodyshape" / "makehuman";
  }
  if (const char* home = std::getenv("HOME"); home && *home) {
    return fs::path(home) / ".cache" / "bodyshape" / "makehuman";
  }
  throw Error(
      "no cache folder for the MakeHuman assets: neither $XDG_CACHE_HOME nor $HOME is "
      "set; give one with --cache DIR (AssetsOptions::cache_dir)");
}

std::string sha256_file(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in)
    throw IOError(file.string(), fs::exists(file) ? "cannot open for reading" : "no such file");
  std::unique_ptr<EVP_MD_CTX, decltype(&EVP_MD_CTX_free)> ctx(EVP_MD_CTX_new(), EVP_MD_CTX_free);
  if (!ctx || EVP_DigestInit_ex(ctx.get(), EVP_sha256(), nullptr) != 1) {
    throw Error("OpenSSL EVP_DigestInit_ex(SHA-256) failed");
  }
  std::vector<char> buf(size_t(1) << 20);
  while (in) {
    in.read(buf.data(), std::streamsize(buf.size()));
    const std::streamsize got = in.gcount();
    if (got > 0 && EVP_DigestUpdate(ctx.get(), buf.data(), size_t(got)) != 1) {
      throw Error("OpenSSL EVP_DigestUpdate failed");
    }
  }
  if (in.bad()) throw IOError(file.string(), "read failed");
  unsigned char digest[EVP_MAX_MD_SIZE];
  unsigned len = 0;
  if (EVP_DigestFinal_ex(ctx.get(), digest, &len) != 1)
    throw Error("OpenSSL EVP_DigestFinal_ex failed");
  return sha256_hex(digest, len);
}

AssetsCheck verify_assets(const fs::path& dir, const AssetsOptions& options) {
  return verify_with(dir, read_checksums(checksums_path(options)), options);
}

AssetsResult locate_assets(const AssetsOptions& o) {
  const Checksums sums = read_checksums(checksums_path(o));
  AssetsResult result;
  auto accept = [&](const AssetsCheck& c) {
    result.dir = c.dir;
    result.origin = c.origin;
    result.files_verified = c.files_ok;
    return result;
  };
  auto explicit_failure = [&](const AssetsCheck& c, const std::string& how) {
    return IOError(c.dir.string(),
                   "the asset folder given by " + how + " does not verify against " +
                       sums.file.string() + ": " + c.summary() + ". Point " + how +
                       " at a complete copy of the MakeHuman assets, or leave it unset to search "
                       "the default places and download (docs/ASSETS.md).");
  };

  // 1. and 2.: explicit folders; no fallback, so a typo is not silently replaced by a download.
  if (!o.dir.empty()) {
    result.checked.push_back(check_candidate(o.dir, "--assets", sums, o));
    if (result.checked.back().ok()) return accept(result.checked.back());
    throw explicit_failure(result.checked.back(), "--assets");
  }
  if (o.search) {
    if (const char* env = std::getenv("BODYSHAPE_ASSETS"); env && *env) {
      result.checked.push_back(check_candidate(env, "$BODYSHAPE_ASSETS", sums, o));
      if (result.checked.back().ok()) return accept(result.checked.back());
      throw explicit_failure(result.checked.back(), "$BODYSHAPE_ASSETS");
    }
    // 3. The shared folder beside the source tree.
    const fs::path shared =
        (fs::path(BODYSHAPE_SOURCE_DIR) / ".." / "shared" / "makehuman").lexically_normal();
    result.checked.push_back(check_candidate(shared, "source tree", sums, o));
    if (result.checked.back().ok()) return accept(result.checked.back());
  }

  // 4. The per-user cache, completed by a download.
  const fs::path cache = cache_path(o);
  result.checked.push_back(check_candidate(cache, "cache", sums, o));
  const AssetsCheck cache_check = result.checked.back();
  if (cache_check.ok()) return accept(cache_check);

  const std::string head = "MakeHuman assets missing: no folder verifies against " +
                           sums.file.string() + " (" + std::to_string(sums.entries.size()) +
                           " files).\n" + looked_at(result.checked) + "\n";
  if (!o.download) {
    throw Error(head + "Download into " + cache.string() + " is disabled (--no-download).\n" +
                fix_hint(false));
  }

  // Exactly the files of the manifest that the cache lacks (missing or wrong checksum).
  const fs::path manifest_file = manifest_path(o);
  const std::vector<ManifestEntry> manifest = read_manifest(manifest_file);
  std::unordered_map<std::string, const ManifestEntry*> by_path;
  for (const auto& e : manifest) by_path.emplace(e.local_path, &e);
  std::unordered_map<std::string, std::string> expected;
  for (const auto& e : sums.entries) expected.emplace(e.path, e.sha256);
  std::vector<const ManifestEntry*> todo;
  for (const auto* list : {&cache_check.missing, &cache_check.mismatched}) {
    for (const auto& p : *list) {
      const auto it = by_path.find(p);
      if (it == by_path.end()) {
        throw IOError(manifest_file.string(), "no origin listed for '" + p + "', which " +
                                                  sums.file.string() + " requires");
      }
      todo.push_back(it->second);
    }
  }
  std::sort(todo.begin(), todo.end(),
            [](auto* a, auto* b) { return a->local_path < b->local_path; });

  const DownloadReport report = asset_detail::download(todo, expected, cache, o);
  result.files_downloaded = report.files;
  result.bytes_downloaded = report.bytes;
  if (!report.fatal.empty() || !report.failures.empty()) {
    std::string why = head + "Download into " + cache.string() + " failed for " +
                      std::to_string(todo.size() - report.files) + " of " +
                      std::to_string(todo.size()) + " files:";
    if (!report.fatal.empty()) why += "\n  " + report.fatal;
    for (size_t i = 0; i < report.failures.size() && i < 5; ++i) why += "\n  " + report.failures[i];
    if (report.failures.size() > 5) {
      why += "\n  ... and " + std::to_string(report.failures.size() - 5) + " more";
    }
    if (report.not_attempted > 0) {
      why += "\n  " + std::to_string(report.not_attempted) + " files not attempted";
    }
    throw Error(why + "\n" + fix_hint(!report.fatal.empty()));
  }

  // Every file was checked before it was renamed into place; hash the whole folder once more
  // anyway (and stamp it), so the folder returned is verified as a whole.
  AssetsCheck final_check = verify_with(cache, sums, o);
  final_check.origin = "cache";
  if (!final_check.ok()) {
    throw Error("MakeHuman assets in " + cache.string() + " do not verify after the download: " +
                final_check.summary() + " (was the folder changed meanwhile?)");
  }
  result.checked.push_back(final_check);
  return accept(final_check);
}

fs::path assets_dir(const AssetsOptions& options) {
  return locate_assets(options).dir;
}

}  // namespace bodyshape
