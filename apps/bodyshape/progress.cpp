#include "progress.h"

#include <unistd.h>

#include <cstdio>

#include "commands.h"

namespace bodyshape::cli {

Progress::Progress(std::string label, int total)
    : label_(std::move(label)),
      total_(total > 0 ? total : 1),
      tty_(isatty(STDERR_FILENO) != 0),
      quiet_(global_flags().quiet),
      start_(std::chrono::steady_clock::now()),
      last_(start_) {}

Progress::~Progress() {
  if (!finished_ && tty_ && !quiet_) std::fputc('\n', stderr);
}

void Progress::update(int done, const std::string& note) {
  if (quiet_) return;
  const auto now = std::chrono::steady_clock::now();
  const double elapsed = std::chrono::duration<double>(now - start_).count();
  const double frac = static_cast<double>(done) / total_;
  if (tty_) {
    if (done < total_ && now - last_ < std::chrono::milliseconds(100)) return;
    last_ = now;
    const int width = 30, fill = static_cast<int>(frac * width);
    const double eta = done > 0 ? elapsed * (total_ - done) / done : 0;
    std::fprintf(stderr, "\r%s [%.*s%*s] %d/%d %.0fs elapsed, ~%.0fs left %s\033[K", label_.c_str(),
                 fill, "##############################", width - fill, "", done, total_, elapsed,
                 eta, note.c_str());
    std::fflush(stderr);
  } else {
    const int decile = static_cast<int>(frac * 10);
    if (decile == last_decile_) return;
    last_decile_ = decile;
    std::fprintf(stderr, "%s: %d/%d (%.0f s) %s\n", label_.c_str(), done, total_, elapsed,
                 note.c_str());
  }
}

void Progress::finish(const std::string& note) {
  if (finished_) return;
  finished_ = true;
  if (quiet_) return;
  const double elapsed =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  if (tty_) std::fputc('\r', stderr);
  std::fprintf(stderr, "%s: done in %.1f s %s%s\n", label_.c_str(), elapsed, note.c_str(),
               tty_ ? "\033[K" : "");
}

}  // namespace bodyshape::cli
