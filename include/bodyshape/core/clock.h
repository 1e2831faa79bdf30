// Wall-clock timing of the pipeline's stages (the seconds in every result struct).
#pragma once

#include <chrono>

namespace bodyshape {

using Clock = std::chrono::steady_clock;

/// Wall seconds since t0.
inline double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

}  // namespace bodyshape
