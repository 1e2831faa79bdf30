// Progress output of long-running commands: a bar on a terminal, a line every ~10 % otherwise;
// nothing with --quiet. Always on stderr so stdout stays machine-readable.
#pragma once

#include <chrono>
#include <string>

namespace bodyshape::cli {

class Progress {
 public:
  Progress(std::string label, int total);
  ~Progress();
  /// Reports `done` of `total` (throttled to ~10 updates a second).
  void update(int done, const std::string& note = {});
  /// Ends the bar with a final line.
  void finish(const std::string& note = {});

 private:
  std::string label_;
  int total_;
  int last_decile_ = -1;
  bool tty_, quiet_, finished_ = false;
  std::chrono::steady_clock::time_point start_, last_;
};

}  // namespace bodyshape::cli
