// Clocks of the daemons. CLOCK_MONOTONIC drives deadlines and staleness; CLOCK_REALTIME gives the
// epoch utime that real-time mode stamps on messages (lockstep stamps simulation time instead).
#pragma once

#include <cstdint>
#include <ctime>

namespace hdrac::common {

constexpr int64_t kNsPerSec = 1000000000;

// Monotonic time, ns.
inline int64_t mono_ns() {
  timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return int64_t(ts.tv_sec) * kNsPerSec + ts.tv_nsec;
}

// Wall time since the epoch, microseconds (LCM's utime convention).
inline int64_t wall_utime() {
  timespec ts;
  clock_gettime(CLOCK_REALTIME, &ts);
  return int64_t(ts.tv_sec) * 1000000 + ts.tv_nsec / 1000;
}

inline timespec to_timespec(int64_t ns) {
  timespec ts;
  ts.tv_sec = time_t(ns / kNsPerSec);
  ts.tv_nsec = long(ns % kNsPerSec);
  return ts;
}

}  // namespace hdrac::common
