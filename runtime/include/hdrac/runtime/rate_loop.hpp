// A fixed-rate loop on absolute deadlines (CLOCK_MONOTONIC, clock_nanosleep TIMER_ABSTIME).
//
//   RateLoop loop(3'000'000);           // 3 ms
//   loop.start();                       // first deadline one period from now
//   while (!stop_requested()) {
//     bus.handle_until(loop.deadline_ns());   // serve LCM until the deadline (optional)
//     RateLoop::Tick t = loop.wait();         // sleep to the deadline; t.lateness_ns, t.missed
//     if (stop_requested()) break;
//     ... one tick of work ...
//   }
//
// Deadlines advance by whole periods from the start time, so there is no drift. When a wake-up comes a
// full period or more after its deadline, the slots in between are missed: they are counted as overruns
// and skipped (the next deadline is the first one still in the future), never run in a burst to catch up.
// No allocation, no system call beyond clock_gettime and clock_nanosleep.
//
// The clock is a template parameter: RateLoop is BasicRateLoop<MonotonicClock> (inline calls of
// clock_gettime and clock_nanosleep, nothing virtual); a test passes a simulated clock and drives the slot
// arithmetic through the same wait().
#pragma once

#include <cerrno>
#include <cstdint>
#include <stdexcept>

#include "hdrac/runtime/clock.hpp"

namespace hdrac::common {

// The clock of a RateLoop: now and an absolute sleep (0, or EINTR when a signal interrupted it).
struct MonotonicClock {
  int64_t now_ns() const { return mono_ns(); }
  int sleep_until_ns(int64_t t) const {
    const timespec ts = to_timespec(t);
    return clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr);
  }
};

struct RateTick {
  int64_t slot = 0;        // index of this tick's slot since start() (1 = first deadline); skips missed slots
  int64_t deadline_ns = 0; // the deadline waited for (monotonic ns)
  int64_t lateness_ns = 0; // wake-up time minus that deadline, ns (>= 0)
  int64_t missed = 0;      // = lateness / period: whole slots skipped (overruns added by this tick)
  bool interrupted = false;  // the sleep was interrupted by a signal before the deadline
};

template <class Clock>
class BasicRateLoop {
 public:
  using Tick = RateTick;

  explicit BasicRateLoop(int64_t period_ns, Clock clock = Clock()) : period_ns_(period_ns), clock_(clock) {
    if (period_ns <= 0) throw std::invalid_argument("RateLoop: the period must be positive");
  }

  // Starts the clock: the first deadline is `first_delay_ns` (default one period) from now.
  void start(int64_t first_delay_ns = -1) {
    start_ns_ = clock_.now_ns();
    next_ns_ = start_ns_ + (first_delay_ns < 0 ? period_ns_ : first_delay_ns);
    next_slot_ = 1;
    overruns_ = ticks_ = max_lateness_ns_ = phase_ns_ = 0;
  }

  // Sleeps until the next deadline and advances it. An interrupted sleep (a stop signal) returns at once
  // with interrupted = true and leaves the deadline in place.
  Tick wait() {
    Tick t;
    const int rc = clock_.sleep_until_ns(next_ns_);
    const int64_t now = clock_.now_ns();
    t.deadline_ns = next_ns_;
    if (rc == EINTR && now < next_ns_) {
      t.interrupted = true;
      t.slot = next_slot_;
      return t;
    }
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

  // Moves every future deadline by `ns` (the phase; the period is unchanged). The caller bounds the step:
  // a phase-locked loop nudges by a small fraction of a period per tick, so it never bursts nor stalls.
  void shift(int64_t ns) {
    next_ns_ += ns;
    phase_ns_ += ns;
  }

  // Until when to serve I/O (poll) before wait(): shortly before the deadline, so that the last stretch is
  // slept in clock_nanosleep, which wakes on time where a timed-out ppoll wakes some 30 us late
  // (docs/benchmarks.md). kServeMarginNs, at most a quarter period; what arrives in it is read after wait().
  static constexpr int64_t kServeMarginNs = 100'000;
  int64_t serve_until_ns() const { return next_ns_ - (period_ns_ / 4 < kServeMarginNs ? period_ns_ / 4 : kServeMarginNs); }

  int64_t period_ns() const { return period_ns_; }
  int64_t phase_ns() const { return phase_ns_; }    // the sum of all shifts since start()
  int64_t deadline_ns() const { return next_ns_; }  // the next deadline (absolute, monotonic)
  int64_t overruns() const { return overruns_; }    // missed slots since start()
  int64_t ticks() const { return ticks_; }          // ticks returned by wait() (not interrupted)
  int64_t max_lateness_ns() const { return max_lateness_ns_; }
  Clock& clock() { return clock_; }

 private:
  int64_t period_ns_;
  Clock clock_;
  int64_t start_ns_ = 0;
  int64_t next_ns_ = 0;
  int64_t next_slot_ = 1;
  int64_t overruns_ = 0;
  int64_t ticks_ = 0;
  int64_t max_lateness_ns_ = 0;
  int64_t phase_ns_ = 0;
};

using RateLoop = BasicRateLoop<MonotonicClock>;
extern template class BasicRateLoop<MonotonicClock>;

// Locks a RateLoop's phase to an outside clock: the ticks come `lag` after the event each one uses (for the
// controller, the arrival of the state it answers). Two loops at one rate otherwise keep whatever relative
// phase they started with. Each correction is a tenth of the phase error, at most 1/16 period: the rate
// stays fixed (no burst, no stall), the phase converges in some 20-40 ticks and then follows the other
// clock; the jitter of single events moves it by a tenth of theirs.
//
//   PhaseLock lock(period_ns, lag_ns);
//   RateLoop::Tick t = loop.wait();  ... use the newest event, received at arrival_ns ...
//   loop.shift(lock.correction(t.deadline_ns, arrival_ns));
class PhaseLock {
 public:
  // lag_ns is clamped to [0, period/2]; 0 disables the lock (every correction is 0).
  PhaseLock(int64_t period_ns, int64_t lag_ns);
  int64_t correction(int64_t deadline_ns, int64_t arrival_ns) const;
  int64_t lag_ns() const { return lag_ns_; }

 private:
  int64_t period_ns_, lag_ns_;
};

}  // namespace hdrac::common
