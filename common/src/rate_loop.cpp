#include "hdrac/common/rate_loop.hpp"

#include <algorithm>
#include <cerrno>
#include <stdexcept>

#include "hdrac/common/clock.hpp"

namespace hdrac::common {

RateLoop::RateLoop(int64_t period_ns) : period_ns_(period_ns) {
  if (period_ns <= 0) throw std::invalid_argument("RateLoop: the period must be positive");
}

void RateLoop::start(int64_t first_delay_ns) {
  start_ns_ = mono_ns();
  next_ns_ = start_ns_ + (first_delay_ns < 0 ? period_ns_ : first_delay_ns);
  next_slot_ = 1;
  overruns_ = ticks_ = max_lateness_ns_ = phase_ns_ = 0;
}

RateLoop::Tick RateLoop::wait() {
  Tick t;
  const timespec ts = to_timespec(next_ns_);
  int rc = clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr);
  const int64_t now = mono_ns();
  if (rc == EINTR && now < next_ns_) {
    t.interrupted = true;
    t.deadline_ns = next_ns_;
    t.slot = next_slot_;
    return t;
  }
  t.deadline_ns = next_ns_;
  t.lateness_ns = now - next_ns_;
  // Slots whose deadline has passed entirely (a whole period late or more) are skipped, not bursted.
  const int64_t missed = t.lateness_ns >= period_ns_ ? t.lateness_ns / period_ns_ : 0;
  t.missed = missed;
  t.slot = next_slot_ + missed;
  overruns_ += missed;
  next_slot_ = t.slot + 1;
  next_ns_ += (missed + 1) * period_ns_;
  ++ticks_;
  if (t.lateness_ns > max_lateness_ns_) max_lateness_ns_ = t.lateness_ns;
  return t;
}

PhaseLock::PhaseLock(int64_t period_ns, int64_t lag_ns)
    : period_ns_(period_ns), lag_ns_(std::clamp<int64_t>(lag_ns, 0, period_ns / 2)) {}

int64_t PhaseLock::correction(int64_t deadline_ns, int64_t arrival_ns) const {
  if (lag_ns_ <= 0) return 0;
  const int64_t err = (deadline_ns - arrival_ns) - lag_ns_;
  const int64_t bound = period_ns_ / 16;
  return std::clamp<int64_t>(-err / 10, -bound, bound);
}

}  // namespace hdrac::common
