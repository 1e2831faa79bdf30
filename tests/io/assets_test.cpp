#include "bodyshape/io/assets.h"

#include <gtest/gtest.h>

#include <cstdlib>
#include <fstream>
#include <map>
#include <random>
#include <set>
#include <sstream>

#include "bodyshape/core/error.h"
#include "bodyshape/io/atomic_file.h"
#include "test_util.h"

namespace bodyshape {
namespace {

namespace fs = std::filesystem;

const fs::path kSums = fs::path(BODYSHAPE_SOURCE_DIR) / "data/makehuman/SHA256SUMS";
const fs::path kManifest = fs::path(BODYSHAPE_SOURCE_DIR) / "data/makehuman/MANIFEST.tsv";

void write_file(const fs::path& p, const std::string& content) {
  fs::create_directories(p.parent_path());
  std::ofstream out(p, std::ios::binary | std::ios::trunc);
  out.write(content.data(), std::streamsize(content.size()));
  ASSERT_TRUE(out.good()) << p;
}

bool contains(const std::string& text, const std::string& part) {
  return text.find(part) != std::string::npos;
}

// The committed checksum list as path -> line.
std::map<std::string, std::string> real_sum_lines() {
  std::map<std::string, std::string> lines;
  std::istringstream in(read_text_file(kSums));
  for (std::string line; std::getline(in, line);) lines[line.substr(66)] = line;
  return lines;
}

// A temp copy of a few real asset files with the matching subset of SHA256SUMS.
struct RealSubset {
  testing::TempDir tmp;
  fs::path dir = tmp / "assets";
  fs::path sums = tmp / "SHA256SUMS";
  std::vector<std::string> files = {"LICENSE.md", "base/base.obj", "rigs/default.mhskel"};
  RealSubset() {
    const auto lines = real_sum_lines();
    std::string text;
    for (const auto& f : files) {
      fs::create_directories((dir / f).parent_path());
      fs::copy_file(testing::makehuman_dir() / f, dir / f);
      fs::permissions(dir / f, fs::perms::owner_read | fs::perms::owner_write);
      text += lines.at(f) + "\n";
    }
    write_text_atomic(sums, text);
  }
  AssetsOptions options(bool use_stamp = false) const {
    AssetsOptions o;
    o.checksums = sums;
    o.cache_dir = tmp / "cache";
    o.search = false;
    o.download = false;
    o.use_stamp = use_stamp;
    return o;
  }
  // Flips one byte in the middle of `file` (same size).
  void corrupt(const std::string& file) const {
    std::string content = read_text_file(dir / file);
    content[content.size() / 2] ^= 0x20;
    const auto mtime = fs::last_write_time(dir / file);
    write_file(dir / file, content);
    // Make the change visible to the stamp even on file systems with coarse timestamps.
    fs::last_write_time(dir / file, mtime + std::chrono::seconds(2));
  }
};

TEST(Assets, Sha256MatchesReferenceVectors) {
  testing::TempDir tmp;
  // FIPS 180-2 test vectors.
  write_file(tmp / "abc", "abc");
  EXPECT_EQ(sha256_file(tmp / "abc"),
            "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  write_file(tmp / "empty", "");
  EXPECT_EQ(sha256_file(tmp / "empty"),
            "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
  write_file(tmp / "million_a", std::string(1000000, 'a'));
  EXPECT_EQ(sha256_file(tmp / "million_a"),
            "cdc76e5c9914fb9281a1c7e284d73e67f1809a48a497200e046d39ccc7112cd0");
  // base.obj (1.7 MB, more than one read buffer) against the list made by sha256sum.
  EXPECT_EQ(sha256_file(testing::makehuman_dir() / "base/base.obj"),
            real_sum_lines().at("base/base.obj").substr(0, 64));
  EXPECT_THROW(sha256_file(tmp / "nonexistent"), IOError);
}

TEST(Assets, CommittedListsAgree) {
  // Every checksummed file has an origin in the manifest and vice versa: the download fetches
  // exactly the files verification requires.
  std::set<std::string> sums, manifest;
  for (const auto& [path, line] : real_sum_lines()) sums.insert(path);
  std::istringstream in(read_text_file(kManifest));
  std::string line;
  std::getline(in, line);
  EXPECT_EQ(line, "local_path\trepository\tcommit\tpath_in_repository");
  while (std::getline(in, line)) manifest.insert(line.substr(0, line.find('\t')));
  EXPECT_EQ(sums, manifest);
  EXPECT_EQ(sums.size(), 981u);
}

TEST(Assets, RealSharedFolderVerifies) {
  AssetsOptions o;
  o.use_stamp = false;
  const AssetsCheck c = verify_assets(testing::makehuman_dir(), o);
  EXPECT_TRUE(c.ok()) << c.summary();
  EXPECT_EQ(c.files_total, real_sum_lines().size());
  EXPECT_EQ(c.files_ok, c.files_total);
  EXPECT_TRUE(c.missing.empty());
  EXPECT_TRUE(c.mismatched.empty());
  EXPECT_FALSE(c.from_stamp);
  EXPECT_GT(c.bytes, 100'000'000u);  // the set is about 145 MB
}

TEST(Assets, LocateExplicitFolderAndStampIt) {
  testing::TempDir tmp;
  AssetsOptions o;
  o.dir = testing::makehuman_dir();
  o.cache_dir = tmp / "cache";
  o.download = false;
  const AssetsResult first = locate_assets(o);
  EXPECT_EQ(first.dir, o.dir);
  EXPECT_EQ(first.origin, "--assets");
  EXPECT_EQ(first.files_verified, 981u);
  EXPECT_EQ(first.files_downloaded, 0u);
  ASSERT_EQ(first.checked.size(), 1u);
  EXPECT_FALSE(first.checked[0].from_stamp);
  // The second call is answered by the stamp (the folder did not change).
  const AssetsResult second = locate_assets(o);
  EXPECT_EQ(second.dir, o.dir);
  EXPECT_TRUE(second.checked[0].from_stamp);
  EXPECT_EQ(assets_dir(o), o.dir);
}

TEST(Assets, ChangedByteIsReportedAsMismatchNamingTheFile) {
  RealSubset s;
  const AssetsCheck good = verify_assets(s.dir, s.options());
  ASSERT_TRUE(good.ok()) << good.summary();
  EXPECT_EQ(good.files_ok, 3u);

  s.corrupt("base/base.obj");
  const AssetsCheck bad = verify_assets(s.dir, s.options());
  EXPECT_FALSE(bad.ok());
  EXPECT_EQ(bad.files_ok, 2u);
  EXPECT_TRUE(bad.missing.empty());
  EXPECT_EQ(bad.mismatched, std::vector<std::string>{"base/base.obj"});
  EXPECT_TRUE(contains(bad.summary(), "base/base.obj")) << bad.summary();

  // An explicit folder that fails is an error naming the folder, the file and the fix.
  AssetsOptions o = s.options();
  o.dir = s.dir;
  try {
    locate_assets(o);
    FAIL() << "no exception";
  } catch (const IOError& e) {
    const std::string m = e.what();
    EXPECT_TRUE(contains(m, s.dir.string())) << m;
    EXPECT_TRUE(contains(m, "base/base.obj")) << m;
    EXPECT_TRUE(contains(m, "wrong checksum")) << m;
    EXPECT_TRUE(contains(m, "--assets")) << m;
  }
}

TEST(Assets, MissingFileIsReported) {
  RealSubset s;
  fs::remove(s.dir / "rigs/default.mhskel");
  const AssetsCheck c = verify_assets(s.dir, s.options());
  EXPECT_FALSE(c.ok());
  EXPECT_EQ(c.missing, std::vector<std::string>{"rigs/default.mhskel"});
  EXPECT_TRUE(c.mismatched.empty());
  EXPECT_EQ(c.files_ok, 2u);
  EXPECT_TRUE(contains(c.summary(), "1 of 3 files missing (rigs/default.mhskel)")) << c.summary();

  const AssetsCheck none = verify_assets(s.tmp / "nonexistent", s.options());
  EXPECT_EQ(none.missing.size(), 3u);
  EXPECT_EQ(none.summary(), "no such folder");
}

TEST(Assets, StampIsNeverStale) {
  RealSubset s;
  const AssetsOptions o = s.options(/*use_stamp=*/true);
  EXPECT_FALSE(verify_assets(s.dir, o).from_stamp);
  EXPECT_TRUE(verify_assets(s.dir, o).from_stamp);

  // A changed file (new mtime) is hashed again and caught.
  s.corrupt("LICENSE.md");
  const AssetsCheck changed = verify_assets(s.dir, o);
  EXPECT_FALSE(changed.from_stamp);
  EXPECT_EQ(changed.mismatched, std::vector<std::string>{"LICENSE.md"});

  // Restore it: verifies (by hashing), then stamped again.
  fs::remove(s.dir / "LICENSE.md");
  fs::copy_file(testing::makehuman_dir() / "LICENSE.md", s.dir / "LICENSE.md");
  EXPECT_TRUE(verify_assets(s.dir, o).ok());
  EXPECT_TRUE(verify_assets(s.dir, o).from_stamp);

  // A different checksum list invalidates the stamp.
  const std::string original_sums = read_text_file(s.sums);
  std::string sums = original_sums;
  sums[0] = sums[0] == '0' ? '1' : '0';
  write_text_atomic(s.sums, sums);
  const AssetsCheck other_list = verify_assets(s.dir, o);
  EXPECT_FALSE(other_list.from_stamp);
  EXPECT_EQ(other_list.mismatched.size(), 1u);

  // A removed file is never answered from the stamp.
  write_text_atomic(s.sums, original_sums);
  EXPECT_TRUE(verify_assets(s.dir, o).ok());
  fs::remove(s.dir / "rigs/default.mhskel");
  const AssetsCheck removed = verify_assets(s.dir, o);
  EXPECT_FALSE(removed.from_stamp);
  EXPECT_EQ(removed.missing, std::vector<std::string>{"rigs/default.mhskel"});
}

// ---------------------------------------------------------------------------------------------
// Download, against a local file:// mirror laid out like GitHub's raw and LFS URLs.

struct MirrorFile {
  std::string local_path, repo, commit, repo_path;
  std::string content;  // what the file must contain (its SHA-256 goes into SHA256SUMS)
  bool lfs = false;     // the raw URL serves an LFS pointer, the LFS URL the content
  std::string served;   // if set, the raw URL serves this instead of content
};

std::string sha256_of(const testing::TempDir& tmp, const std::string& content) {
  write_file(tmp / "hash.tmp", content);
  const std::string h = sha256_file(tmp / "hash.tmp");
  fs::remove(tmp / "hash.tmp");
  return h;
}

struct Mirror {
  testing::TempDir tmp;
  std::vector<MirrorFile> files;

  Mirror() {
    std::mt19937_64 rng(20140101);
    std::string binary(300000, '\0');
    for (char& c : binary) c = char(rng() & 0xff);
    const std::string c1(40, '1'), c2(40, '2');
    files = {
        {"a.txt", "owner/one", c1, "data/a.txt", "alpha\n"},
        // A space in the repository path: the URL must escape it.
        {"sub/dir/b.bin", "owner/two", c2, "assets/b file.bin", binary},
        {"c.obj", "owner/two", c2, "objs/c.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n", true},
    };
  }

  fs::path url_root() const { return tmp / "mirror"; }

  // Writes the mirror, MANIFEST.tsv and SHA256SUMS; returns options using them.
  AssetsOptions build() {
    std::string manifest = "local_path\trepository\tcommit\tpath_in_repository\n";
    std::string sums;
    for (const auto& f : files) {
      manifest += f.local_path + "\t" + f.repo + "\t" + f.commit + "\t" + f.repo_path + "\n";
      sums += sha256_of(tmp, f.content) + "  " + f.local_path + "\n";
      const fs::path raw = url_root() / "raw" / f.repo / f.commit / f.repo_path;
      const fs::path lfs = url_root() / "lfs" / f.repo / f.commit / f.repo_path;
      if (f.lfs) {
        write_file(raw, "version https://git-lfs.github.com/spec/v1\noid sha256:" +
                            sha256_of(tmp, f.content) + "\nsize " +
                            std::to_string(f.content.size()) + "\n");
        write_file(lfs, f.content);
      } else {
        write_file(raw, f.served.empty() ? f.content : f.served);
      }
    }
    write_file(tmp / "MANIFEST.tsv", manifest);
    write_file(tmp / "SHA256SUMS", sums);
    AssetsOptions o;
    o.search = false;
    o.manifest = tmp / "MANIFEST.tsv";
    o.checksums = tmp / "SHA256SUMS";
    o.cache_dir = tmp / "cache";
    o.url_template = "file://" + (url_root() / "raw").string() + "/{repo}/{commit}/{path}";
    o.lfs_url_template = "file://" + (url_root() / "lfs").string() + "/{repo}/{commit}/{path}";
    return o;
  }
  fs::path cache() const { return tmp / "cache"; }
};

// Files under `dir` other than stamps, relative paths.
std::set<std::string> files_in(const fs::path& dir) {
  std::set<std::string> out;
  if (!fs::exists(dir)) return out;
  for (const auto& e : fs::recursive_directory_iterator(dir)) {
    const std::string name = e.path().filename().string();
    if (e.is_regular_file() && name.rfind(".verified-", 0) != 0) {
      out.insert(fs::relative(e.path(), dir).string());
    }
  }
  return out;
}

TEST(Assets, DownloadsFromMirrorIncludingLfsAndVerifies) {
  Mirror m;
  AssetsOptions o = m.build();
  std::vector<AssetsProgress> reports;
  o.progress = [&](const AssetsProgress& p) { reports.push_back(p); };

  const AssetsResult r = locate_assets(o);
  EXPECT_EQ(r.dir, m.cache());
  EXPECT_EQ(r.origin, "cache");
  EXPECT_EQ(r.files_verified, 3u);
  EXPECT_EQ(r.files_downloaded, 3u);
  std::uint64_t bytes = 0;
  for (const auto& f : m.files) {
    EXPECT_EQ(read_text_file(m.cache() / f.local_path), f.content) << f.local_path;
    bytes += f.content.size();
  }
  EXPECT_EQ(r.bytes_downloaded, bytes);  // the LFS content, not its pointer
  EXPECT_EQ(files_in(m.cache()), (std::set<std::string>{"a.txt", "sub/dir/b.bin", "c.obj"}));

  // Progress: download reports count up to 3 of 3 files and all bytes.
  size_t downloads = 0;
  for (const auto& p : reports) {
    if (p.stage != AssetsProgress::Stage::Download) continue;
    ++downloads;
    EXPECT_EQ(p.files_total, 3u);
    EXPECT_EQ(p.files_done, downloads);
  }
  EXPECT_EQ(downloads, 3u);
  ASSERT_FALSE(reports.empty());
  EXPECT_EQ(reports.back().stage, AssetsProgress::Stage::Verify);  // the final re-verification

  // Second call: the cache verifies (from its stamp), nothing downloaded.
  o.progress = nullptr;
  const AssetsResult again = locate_assets(o);
  EXPECT_EQ(again.dir, m.cache());
  EXPECT_EQ(again.files_downloaded, 0u);
  EXPECT_TRUE(again.checked.back().from_stamp);
}

TEST(Assets, DownloadsOnlyTheFilesTheCacheLacks) {
  Mirror m;
  const AssetsOptions o = m.build();
  ASSERT_EQ(locate_assets(o).files_downloaded, 3u);
  fs::remove(m.cache() / "a.txt");
  write_file(m.cache() / "c.obj", "damaged");
  const AssetsResult r = locate_assets(o);
  EXPECT_EQ(r.files_downloaded, 2u);
  EXPECT_EQ(r.files_verified, 3u);
  EXPECT_EQ(read_text_file(m.cache() / "c.obj"), m.files[2].content);
  ASSERT_GE(r.checked.size(), 1u);
  EXPECT_EQ(r.checked.front().missing, std::vector<std::string>{"a.txt"});
  EXPECT_EQ(r.checked.front().mismatched, std::vector<std::string>{"c.obj"});
}

TEST(Assets, ChecksumMismatchFailsAndLeavesNoBadFile) {
  Mirror m;
  m.files[1].served = m.files[1].content;
  m.files[1].served[1000] ^= 1;  // one bit off
  const AssetsOptions o = m.build();
  try {
    locate_assets(o);
    FAIL() << "no exception";
  } catch (const Error& e) {
    const std::string msg = e.what();
    EXPECT_TRUE(contains(msg, "sub/dir/b.bin: checksum mismatch")) << msg;
    EXPECT_TRUE(contains(msg, "b%20file.bin")) << msg;  // the URL, escaped
    EXPECT_TRUE(contains(msg, "failed for 1 of 3 files")) << msg;
  }
  // The good files are kept, the bad one (and any temporary) is not in the cache.
  EXPECT_EQ(files_in(m.cache()), (std::set<std::string>{"a.txt", "c.obj"}));
}

TEST(Assets, FileMissingOnMirrorIsReportedPerFile) {
  Mirror m;
  const AssetsOptions o = m.build();
  fs::remove(m.url_root() / "raw/owner/one" / std::string(40, '1') / "data/a.txt");
  try {
    locate_assets(o);
    FAIL() << "no exception";
  } catch (const Error& e) {
    const std::string msg = e.what();
    EXPECT_TRUE(contains(msg, "a.txt: ")) << msg;
    EXPECT_TRUE(contains(msg, "failed for 1 of 3 files")) << msg;
  }
  EXPECT_EQ(files_in(m.cache()), (std::set<std::string>{"sub/dir/b.bin", "c.obj"}));
}

TEST(Assets, OfflineGivesAClearError) {
  Mirror m;
  AssetsOptions o = m.build();
  // Port 9 (discard) on the loopback: nothing listens, the connection is refused at once.
  o.url_template = "http://127.0.0.1:9/{repo}/{commit}/{path}";
  // One download thread: the first network failure stops the rest deterministically (with
  // several threads all files may already be in flight when it does).
  o.download_threads = 1;
  try {
    locate_assets(o);
    FAIL() << "no exception";
  } catch (const Error& e) {
    const std::string msg = e.what();
    EXPECT_TRUE(contains(msg, "MakeHuman assets missing")) << msg;
    EXPECT_TRUE(contains(msg, "cache " + m.cache().string() + ": no such folder")) << msg;
    EXPECT_TRUE(contains(msg, "Download into " + m.cache().string() + " failed")) << msg;
    bool proxy = false;  // a proxy would answer instead of the closed port
    for (const char* var : {"http_proxy", "all_proxy", "ALL_PROXY"}) {
      const char* v = std::getenv(var);
      proxy = proxy || (v && *v);
    }
    if (!proxy) {
      EXPECT_TRUE(contains(msg, "Couldn't connect to server")) << msg;
      EXPECT_TRUE(contains(msg, "not attempted")) << msg;  // it stops at the first failure
    }
    EXPECT_TRUE(contains(msg, "--assets DIR")) << msg;
    EXPECT_TRUE(contains(msg, "$BODYSHAPE_ASSETS")) << msg;
  }
  EXPECT_TRUE(files_in(m.cache()).empty());
}

TEST(Assets, NoDownloadSaysSo) {
  Mirror m;
  AssetsOptions o = m.build();
  o.download = false;
  try {
    locate_assets(o);
    FAIL() << "no exception";
  } catch (const Error& e) {
    const std::string msg = e.what();
    EXPECT_TRUE(contains(msg, "MakeHuman assets missing")) << msg;
    EXPECT_TRUE(contains(msg, "disabled (--no-download)")) << msg;
  }
  EXPECT_FALSE(fs::exists(m.cache() / "a.txt"));
}

TEST(Assets, EnvironmentFolderIsExplicit) {
  RealSubset s;
  s.corrupt("LICENSE.md");
  AssetsOptions o = s.options();
  o.search = true;
  const char* old = std::getenv("BODYSHAPE_ASSETS");
  const std::string saved = old ? old : "";
  setenv("BODYSHAPE_ASSETS", s.dir.c_str(), 1);
  try {
    locate_assets(o);
    ADD_FAILURE() << "no exception";
  } catch (const IOError& e) {
    EXPECT_TRUE(contains(e.what(), "$BODYSHAPE_ASSETS")) << e.what();
    EXPECT_TRUE(contains(e.what(), "LICENSE.md")) << e.what();
  }
  if (old) {
    setenv("BODYSHAPE_ASSETS", saved.c_str(), 1);
  } else {
    unsetenv("BODYSHAPE_ASSETS");
  }
}

TEST(Assets, MalformedListsNameTheFileAndLine) {
  Mirror m;
  AssetsOptions o = m.build();
  const std::string good_sums = read_text_file(o.checksums);

  write_file(o.checksums, good_sums + "xyz  d.txt\n");
  try {
    verify_assets(m.cache(), o);
    FAIL() << "no exception";
  } catch (const IOError& e) {
    EXPECT_TRUE(contains(e.what(), o.checksums.string() + ":4: not a sha256sum line")) << e.what();
  }
  write_file(o.checksums, good_sums + std::string(64, 'a') + "  ../escape.txt\n");
  try {
    verify_assets(m.cache(), o);
    FAIL() << "no exception";
  } catch (const IOError& e) {
    EXPECT_TRUE(contains(e.what(), ":4: path '../escape.txt'")) << e.what();
  }

  // The manifest must not send a download outside the cache, and must list every file.
  write_file(o.checksums, good_sums);
  const std::string good_manifest = read_text_file(o.manifest);
  write_file(o.manifest,
             good_manifest + "/etc/passwd\towner/one\t" + std::string(40, '1') + "\tx\n");
  try {
    locate_assets(o);
    FAIL() << "no exception";
  } catch (const IOError& e) {
    EXPECT_TRUE(contains(e.what(), o.manifest.string() + ":5: absolute path")) << e.what();
  }
  write_file(o.manifest, good_manifest.substr(0, good_manifest.find("\nc.obj\t") + 1));
  try {
    locate_assets(o);
    FAIL() << "no exception";
  } catch (const IOError& e) {
    EXPECT_TRUE(contains(e.what(), "no origin listed for 'c.obj'")) << e.what();
  }
  EXPECT_TRUE(files_in(m.cache()).empty());
}

TEST(Assets, CliReportsTheFolder) {
  testing::TempDir tmp;
  const std::string dir = testing::makehuman_dir().string();
  std::string out;
  EXPECT_EQ(testing::run_cli(
                "assets --assets '" + dir + "' --cache '" + tmp.path().string() + "' --no-download",
                &out),
            0)
      << out;
  EXPECT_TRUE(contains(out, "assets: " + dir + " (--assets)")) << out;
  EXPECT_TRUE(contains(out, "981 of 981 files verified")) << out;
  EXPECT_TRUE(contains(out, "checked 981 files")) << out;  // progress (stderr, not a terminal)

  // --quiet: no progress lines on stderr.
  EXPECT_EQ(testing::run_cli("-q assets --verify-only --assets '" + dir + "' --cache '" +
                                 tmp.path().string() + "'",
                             &out),
            0)
      << out;
  EXPECT_FALSE(contains(out, "checked 981 files")) << out;
  EXPECT_TRUE(contains(out, "981 of 981 files verified")) << out;

  EXPECT_EQ(testing::run_cli("assets --no-download --assets '" + (tmp / "none").string() +
                                 "' --cache '" + tmp.path().string() + "'",
                             &out),
            1)
      << out;
  EXPECT_TRUE(contains(out, "bodyshape: error: ")) << out;
  EXPECT_TRUE(contains(out, "no such folder")) << out;
}

}  // namespace
}  // namespace bodyshape
