// `bodyshape assets`: find, verify and (if needed) download the MakeHuman assets.
// Thin: flags -> AssetsOptions -> locate_assets / verify_assets -> a short report on stdout,
// progress on stderr.
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <iostream>
#include <memory>
#include <string>

#include "bodyshape/io/assets.h"
#include "commands.h"

namespace bodyshape::cli {
namespace {

struct AssetsFlags {
  std::string dir;
  std::string cache;
  bool no_download = false;
  bool verify_only = false;
};

std::string mb(std::uint64_t bytes) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.1f MB", double(bytes) / 1e6);
  return buf;
}

// Progress on stderr: an updating line on a terminal, otherwise (logs) one line per stage.
std::function<void(const AssetsProgress&)> progress_printer() {
  struct State {
    bool tty = isatty(STDERR_FILENO) != 0;
    std::chrono::steady_clock::time_point last{};
  };
  auto state = std::make_shared<State>();
  return [state](const AssetsProgress& p) {
    const bool download = p.stage == AssetsProgress::Stage::Download;
    const bool done = p.files_done == p.files_total;
    const auto now = std::chrono::steady_clock::now();
    if (!state->tty) {
      if (done) {
        std::cerr << (download ? "downloaded " : "checked ") << p.files_done << " files ("
                  << mb(p.bytes_done) << (download ? ")\n" : " hashed)\n");
      }
      return;
    }
    if (!done && now - state->last < std::chrono::milliseconds(100)) return;
    state->last = now;
    std::cerr << "\r\033[K" << (download ? "downloading " : "checking ") << p.files_done << "/"
              << p.files_total << " files, " << mb(p.bytes_done);
    if (p.bytes_total > 0) std::cerr << " of " << mb(p.bytes_total);
    if (download && !done) std::cerr << "  " << p.file;
    if (done) std::cerr << "\n";
    std::cerr.flush();
  };
}

const CommandRegistrar kAssets(10, [](CLI::App& app) {
  auto flags = std::make_shared<AssetsFlags>();
  auto* cmd =
      app.add_subcommand("assets", "Find, verify and if needed download the MakeHuman assets");
  cmd->footer(
      "Looks for the MakeHuman CC0 assets in this order, and uses the first folder whose files\n"
      "all match data/makehuman/SHA256SUMS:\n"
      "  1. --assets DIR          (an error if it does not verify)\n"
      "  2. $BODYSHAPE_ASSETS     (an error if it does not verify)\n"
      "  3. ../shared/makehuman   beside the source tree\n"
      "  4. the per-user cache    ($XDG_CACHE_HOME or ~/.cache)/bodyshape/makehuman, or --cache\n"
      "If none verifies, the files of data/makehuman/MANIFEST.tsv that the cache lacks are\n"
      "downloaded from their GitHub repositories at the pinned commits, each checked against its\n"
      "SHA-256 before it is stored. Prints the folder found; other commands use the same search.\n"
      "See docs/ASSETS.md.\n");
  cmd->add_option("--assets", flags->dir, "Use this asset folder (no search, no download)")
      ->type_name("DIR");
  cmd->add_option("--cache", flags->cache,
                  "Download/cache folder (default $XDG_CACHE_HOME/bodyshape/makehuman or "
                  "~/.cache/bodyshape/makehuman)")
      ->type_name("DIR");
  cmd->add_flag("--no-download", flags->no_download, "Never download; fail if no folder verifies");
  cmd->add_flag("--verify-only", flags->verify_only,
                "Hash every file again (ignore the 'unchanged since verified' stamp) and never "
                "download");
  cmd->callback([flags] {
    AssetsOptions opts;
    opts.dir = flags->dir;
    opts.cache_dir = flags->cache;
    opts.download = !(flags->no_download || flags->verify_only);
    opts.use_stamp = !flags->verify_only;
    if (!global_flags().quiet) opts.progress = progress_printer();
    const AssetsResult r = locate_assets(opts);
    for (const auto& c : r.checked) {
      if (c.dir != r.dir || !c.ok()) {
        std::cout << "looked at " << c.origin << " " << c.dir.string() << ": " << c.summary()
                  << "\n";
      }
    }
    if (r.files_downloaded > 0) {
      std::cout << "downloaded " << r.files_downloaded << " files (" << mb(r.bytes_downloaded)
                << ") into " << r.dir.string() << "\n";
    }
    const AssetsCheck& last = r.checked.back();
    std::cout << "assets: " << r.dir.string() << " (" << r.origin << ")\n"
              << last.summary() << "\n";
  });
});

}  // namespace
}  // namespace bodyshape::cli
