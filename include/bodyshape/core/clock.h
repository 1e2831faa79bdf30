// Wall-clock timing of the pipeline's stages (the seconds in every result struct) and the UTC
// time stamps of the files it writes.
#pragma once

#include <chrono>
#include <ctime>
#include <string>

namespace bodyshape {

using Clock = std::chrono::steady_clock;

/// Wall seconds since t0.
inline double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

/// The current UTC time as ISO 8601, e.g. "2026-12-20T00:32:07Z".
inline std::string utc_now() {
  const std::time_t t = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

}  // namespace bodyshape
