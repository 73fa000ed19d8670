#include "hdrac/runtime/rate_loop.hpp"

#include <algorithm>

namespace hdrac::common {

template class BasicRateLoop<MonotonicClock>;

PhaseLock::PhaseLock(int64_t period_ns, int64_t lag_ns)
    : period_ns_(period_ns), lag_ns_(std::clamp<int64_t>(lag_ns, 0, period_ns / 2)) {}

int64_t PhaseLock::correction(int64_t deadline_ns, int64_t arrival_ns) const {
  if (lag_ns_ <= 0) return 0;
  const int64_t err = (deadline_ns - arrival_ns) - lag_ns_;
  const int64_t bound = period_ns_ / 16;
  return std::clamp<int64_t>(-err / 10, -bound, bound);
}

}  // namespace hdrac::common
