// Check suites of hdrac_runtime: the command line, the fixed-rate loop (on the real clock, and its slot
// arithmetic exactly on a simulated one: deadlines, overruns skipped not bursted, interrupts, shifts), the
// receive queue (bounds and drop counts), the joint-message codec (hostile num_joints, fingerprints,
// truncation), stop handling, and the LCM bus end to end (in a netns).
#include "alloc_count.h"
#include "check_main.h"
#include <sched.h>
#include <signal.h>
#include <unistd.h>

#include <lcm/lcm.h>
#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>

#include <algorithm>
#include <cerrno>
#include <initializer_list>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <string>
#include <thread>
#include <vector>

#include <hdrac/channels.hpp>
#include "hdrac/runtime/bus.hpp"
#include "hdrac/runtime/cli.hpp"
#include "hdrac/runtime/clock.hpp"
#include "hdrac/runtime/joint_codec.hpp"
#include "hdrac/runtime/memory_transport.hpp"
#include "hdrac/runtime/rate_loop.hpp"
#include "hdrac/runtime/shutdown.hpp"
#include "hdrac/runtime/udpm_receiver.hpp"
#include "hdrac/runtime/udpm_sender.hpp"

using namespace hdrac::common;

namespace {
struct Argv {
  std::vector<std::string> s;
  std::vector<char*> p;
  // p points into s, so it is rebuilt on every use: a copied Argv must not point into the original's strings.
  Argv(std::initializer_list<const char*> a) {
    s.push_back("prog");
    for (auto x : a) s.push_back(x);
  }
  int argc() const { return int(s.size()); }
  char** argv() {
    p.clear();
    for (auto& x : s) p.push_back(x.data());
    return p.data();
  }
};
}  // namespace

// ---- cli ------------------------------------------------------------------------------------------------
START_TEST(cli_defaults_and_flags) {
  CommonOptions o;
  std::string err;
  Argv a0{};
  ck_assert(parse_cli(a0.argc(), a0.argv(), o, err));
  ck_assert_str_eq(o.lcm_url.c_str(), "udpm://239.255.76.67:7667?ttl=0");
  ck_assert(o.channel_prefix.empty() && o.config_file.empty() && o.sets.empty());
  ck_assert(o.mode == Mode::Default && !o.help);
  ck_assert(o.transport == kDefaultTransport);
  Argv t{"--transport", "lcm"}, t2{"--transport=udpm"};
  ck_assert_msg(parse_cli(t.argc(), t.argv(), o, err), "%s", err.c_str());
  ck_assert(o.transport == TransportKind::Lcm);
  ck_assert_msg(parse_cli(t2.argc(), t2.argv(), o, err), "%s", err.c_str());
  ck_assert(o.transport == TransportKind::Udpm);
  ck_assert(usage("prog", "x").find("--transport T") != std::string::npos);

  std::vector<CliOption> extra = {{"--duration", "S", "stop after S", "", false}, {"--verbose", "", "more", "", false}};
  Argv a{"--lcm-url", "udpm://239.255.76.67:7701?ttl=0", "--channel-prefix=A_", "--set", "plant.payload=1",
         "--set=controller.kp=9", "--realtime", "--duration", "2.5", "--verbose", "scen.yaml"};
  ck_assert_msg(parse_cli(a.argc(), a.argv(), o, err, &extra), "%s", err.c_str());
  ck_assert_str_eq(o.lcm_url.c_str(), "udpm://239.255.76.67:7701?ttl=0");
  ck_assert_str_eq(o.channel_prefix.c_str(), "A_");
  ck_assert_int_eq(o.sets.size(), 2);
  ck_assert_str_eq(o.sets[0].c_str(), "plant.payload=1");
  ck_assert_str_eq(o.sets[1].c_str(), "controller.kp=9");
  ck_assert(o.mode == Mode::Realtime);
  ck_assert(extra[0].given && extra[0].value == "2.5");
  ck_assert(extra[1].given);
  ck_assert_str_eq(o.config_file.c_str(), "scen.yaml");
  const std::string u = usage("prog", "does things", &extra);
  ck_assert(u.find("--duration S") != std::string::npos && u.find("--channel-prefix P") != std::string::npos);
}
END_TEST

START_TEST(cli_errors_are_one_line) {
  const std::vector<std::pair<Argv, const char*>> bad = {
      {Argv{"--bogus"}, "unknown option --bogus"},
      {Argv{"--lcm-url"}, "--lcm-url needs a value"},
      {Argv{"--set", "novalue"}, "--set wants key=value, got 'novalue'"},
      {Argv{"--lockstep", "--realtime"}, "--lockstep and --realtime exclude each other"},
      {Argv{"a.yaml", "b.yaml"}, "unexpected argument 'b.yaml' (one configuration file only)"},
      {Argv{"--help=3"}, "--help takes no value"},
      {Argv{"--transport", "zmq"}, "--transport wants udpm or lcm, got 'zmq'"},
      {Argv{"--transport", "memory"}, "--transport memory joins buses within one process (tests of whole nodes); a "
                                      "daemon speaks to other processes: use udpm or lcm"},
      {Argv{"--transport"}, "--transport needs a value"},
  };
  for (auto [a, want] : bad) {
    CommonOptions o;
    std::string err;
    ck_assert(!parse_cli(a.argc(), a.argv(), o, err));
    ck_assert_str_eq(err.c_str(), want);
    ck_assert(err.find('\n') == std::string::npos);
  }
}
END_TEST

START_TEST(cli_print_config_and_a_program_without_scenario) {
  CommonOptions o;
  std::string err;
  Argv a{"--print-config", "--set", "duration=2", "s.yaml"};
  ck_assert_msg(parse_cli(a.argc(), a.argv(), o, err), "%s", err.c_str());
  ck_assert(o.print_config && o.config_file == "s.yaml" && o.positional == "s.yaml");
  ck_assert(usage("prog", "x").find("--print-config") != std::string::npos);
  ck_assert(!o.print_schema);
  Argv s{"--print-schema"};
  ck_assert_msg(parse_cli(s.argc(), s.argv(), o, err), "%s", err.c_str());
  ck_assert(o.print_schema && !o.print_config && usage("prog", "x").find("--print-schema") != std::string::npos);
  Argv sv{"--print-schema=1"};
  ck_assert(!parse_cli(sv.argc(), sv.argv(), o, err));
  ck_assert_str_eq(err.c_str(), "--print-schema takes no value");

  // A program that takes no scenario and no mode: its positional argument is its own, --config is unknown.
  const CliShape logger{false, false, "LOG"};
  Argv b{"--print-config", "run.lcmlog"};
  ck_assert_msg(parse_cli(b.argc(), b.argv(), o, err, nullptr, logger), "%s", err.c_str());
  ck_assert(o.print_config && o.positional == "run.lcmlog" && o.config_file.empty());
  for (const char* flag : {"--config", "--set", "--lockstep", "--realtime", "--print-schema"}) {
    Argv c{flag, "x=1"};
    ck_assert(!parse_cli(c.argc(), c.argv(), o, err, nullptr, logger));
    const std::string want = std::string("unknown option ") + flag;  // named: check keeps the pointer
    ck_assert_str_eq(err.c_str(), want.c_str());
  }
  Argv d{"a.lcmlog", "b.lcmlog"};
  ck_assert(!parse_cli(d.argc(), d.argv(), o, err, nullptr, logger));
  ck_assert_str_eq(err.c_str(), "unexpected argument 'b.lcmlog' (one LOG only)");
  const std::string u = usage("hdrac-logger", "logs", nullptr, logger);
  ck_assert(u.find("usage: hdrac-logger [options] LOG\n") == 0);
  ck_assert(u.find("--set") == std::string::npos && u.find("--lockstep") == std::string::npos &&
            u.find("--print-schema") == std::string::npos);
}
END_TEST

// ---- rate_loop ------------------------------------------------------------------------------------------
START_TEST(rate_loop_keeps_absolute_deadlines) {
  const int64_t period = 2'000'000;  // 2 ms
  RateLoop loop(period);
  loop.start();
  const int64_t t0 = loop.deadline_ns();
  int64_t worst = 0;
  for (int i = 1; i <= 200; ++i) {
    RateLoop::Tick t = loop.wait();
    ck_assert(!t.interrupted);
    ck_assert_int_ge(t.lateness_ns, 0);
    if (t.missed == 0) ck_assert_int_eq(t.deadline_ns, t0 + (t.slot - 1) * period);
    worst = std::max(worst, t.lateness_ns);
  }
  // No drift: after 200 ticks the next deadline is exactly start + (slots + 1) periods.
  ck_assert_int_eq(loop.deadline_ns(), t0 + (loop.ticks() + loop.overruns()) * period);
  ck_assert_int_eq(loop.max_lateness_ns(), worst);
}
END_TEST

START_TEST(rate_loop_skips_missed_slots) {
  const int64_t period = 1'000'000;  // 1 ms
  RateLoop loop(period);
  loop.start();
  loop.wait();
  const int64_t before = loop.overruns();
  // A 5.5 ms stall: the next wait wakes at least 4.5 periods late and skips at least 4 slots.
  const timespec stall = to_timespec(5'500'000);
  nanosleep(&stall, nullptr);
  const RateLoop::Tick late = loop.wait();
  const int64_t woke = late.deadline_ns + late.lateness_ns;
  ck_assert_int_ge(late.missed, 4);
  ck_assert_int_eq(late.missed, late.lateness_ns / period);
  ck_assert_int_eq(loop.overruns() - before, late.missed);
  // No burst: the next deadline is the first slot after the wake-up, not one of the skipped ones.
  ck_assert_int_eq(loop.deadline_ns(), late.deadline_ns + (late.missed + 1) * period);
  ck_assert_int_gt(loop.deadline_ns(), woke);
  ck_assert_int_le(loop.deadline_ns() - woke, period);
  const RateLoop::Tick next = loop.wait();
  ck_assert_int_eq(next.slot, late.slot + 1 + next.missed);  // (next.missed > 0 only on a loaded machine)
  ck_assert_int_eq(next.deadline_ns, late.deadline_ns + (late.missed + 1) * period);
}
END_TEST

// ---- rate_loop on a simulated clock: the slot arithmetic exactly, through the same wait() ------------------
// now_ns() is the simulated time; sleep_until_ns() jumps to the deadline (never back) and then `oversleep`
// further (a late wake-up, once), or returns EINTR at once when `interrupt` is set (once).
struct SimClock {
  int64_t t = 7'000'000'000;
  int64_t oversleep = 0;
  bool interrupt = false;
  int64_t sleeps = 0;
  int64_t now_ns() const { return t; }
  int sleep_until_ns(int64_t deadline) {
    ++sleeps;
    if (interrupt) {
      interrupt = false;
      return EINTR;
    }
    if (deadline > t) t = deadline;
    t += oversleep;
    oversleep = 0;
    return 0;
  }
};
using SimLoop = BasicRateLoop<SimClock>;

START_TEST(rate_loop_sim_deadlines) {
  const int64_t P = 3'000'000;
  SimLoop loop(P);
  const int64_t t0 = loop.clock().t;
  loop.start();
  ck_assert_int_eq(loop.deadline_ns(), t0 + P);
  for (int64_t k = 1; k <= 1000; ++k) {
    loop.clock().t += P / 3;  // a third of a period of work
    const RateTick t = loop.wait();
    ck_assert(!t.interrupted);
    ck_assert_int_eq(t.slot, k);
    ck_assert_int_eq(t.deadline_ns, t0 + k * P);  // absolute: no drift however long the work
    ck_assert_int_eq(t.lateness_ns, 0);
    ck_assert_int_eq(t.missed, 0);
  }
  ck_assert_int_eq(loop.ticks(), 1000);
  ck_assert_int_eq(loop.overruns(), 0);
  ck_assert_int_eq(loop.deadline_ns(), t0 + 1001 * P);
  // A first deadline of one's own, and start() resets everything.
  loop.start(500);
  ck_assert_int_eq(loop.deadline_ns(), loop.clock().t + 500);
  ck_assert_int_eq(loop.ticks(), 0);
  ck_assert_int_eq(loop.wait().slot, 1);
  ck_assert_int_eq(loop.deadline_ns(), loop.clock().t + P);
}
END_TEST

// A late wake-up of a whole period or more skips the missed slots (counted as overruns): the next deadline
// is the first one still in the future, never a burst of ticks to catch up.
START_TEST(rate_loop_sim_skips_missed_slots) {
  const int64_t P = 1'000'000;
  SimLoop loop(P);
  const int64_t t0 = loop.clock().t;
  loop.start();
  loop.wait();                           // slot 1 at t0 + P
  loop.clock().oversleep = 4 * P + P / 2;  // slot 2's wake-up comes 4.5 periods late
  const RateTick late = loop.wait();
  ck_assert_int_eq(late.deadline_ns, t0 + 2 * P);
  ck_assert_int_eq(late.lateness_ns, 4 * P + P / 2);
  ck_assert_int_eq(late.missed, 4);
  ck_assert_int_eq(late.slot, 6);
  ck_assert_int_eq(loop.overruns(), 4);
  ck_assert_int_eq(loop.deadline_ns(), t0 + 7 * P);  // the first after the wake-up (t0 + 6.5 P)
  const RateTick next = loop.wait();
  ck_assert_int_eq(next.slot, 7);
  ck_assert_int_eq(next.deadline_ns, t0 + 7 * P);
  ck_assert_int_eq(next.lateness_ns, 0);
  ck_assert_int_eq(loop.clock().sleeps, 3);  // one sleep per tick: nothing bursted
  // Late by less than a period: late, but no slot missed; by exactly one period: one missed.
  loop.clock().oversleep = P - 1;
  RateTick t = loop.wait();
  ck_assert_int_eq(t.missed, 0);
  ck_assert_int_eq(t.lateness_ns, P - 1);
  ck_assert_int_eq(loop.deadline_ns(), t0 + 9 * P);
  t = loop.wait();  // its deadline is 1 ns away
  ck_assert_int_eq(t.slot, 9);
  ck_assert_int_eq(t.lateness_ns, 0);
  loop.clock().oversleep = P;
  t = loop.wait();
  ck_assert_int_eq(t.missed, 1);
  ck_assert_int_eq(t.slot, 11);
  ck_assert_int_eq(loop.overruns(), 5);
  ck_assert_int_eq(loop.max_lateness_ns(), 4 * P + P / 2);
  // Work that overruns its period: the next wait returns at once (its deadline passed) and skips the slots
  // whose deadline passed entirely.
  const int64_t d = loop.deadline_ns();  // t0 + 12 P; now t0 + 11 P
  loop.clock().t += 3 * P + P / 4;       // work until t0 + 14.25 P
  t = loop.wait();
  ck_assert_int_eq(t.deadline_ns, d);
  ck_assert_int_eq(t.lateness_ns, 2 * P + P / 4);
  ck_assert_int_eq(t.missed, 2);
  ck_assert_int_eq(t.slot, 14);
  ck_assert_int_eq(loop.deadline_ns(), t0 + 15 * P);
  ck_assert_int_eq(loop.overruns(), 7);
  ck_assert_int_eq(loop.ticks(), 7);
}
END_TEST

// An interrupted sleep (a stop signal) returns at once and leaves the deadline and the counts in place.
START_TEST(rate_loop_sim_interrupted) {
  const int64_t P = 2'000'000;
  SimLoop loop(P);
  const int64_t t0 = loop.clock().t;
  loop.start();
  loop.clock().interrupt = true;
  const RateTick i = loop.wait();
  ck_assert(i.interrupted);
  ck_assert_int_eq(i.deadline_ns, t0 + P);
  ck_assert_int_eq(i.slot, 1);
  ck_assert_int_eq(loop.ticks(), 0);
  ck_assert_int_eq(loop.deadline_ns(), t0 + P);
  const RateTick t = loop.wait();
  ck_assert(!t.interrupted);
  ck_assert_int_eq(t.slot, 1);
  ck_assert_int_eq(t.deadline_ns, t0 + P);
}
END_TEST

// shift() moves the phase of every later deadline and keeps the period (the controller's phase lock); a
// shift into the past makes one late tick, not a burst. serve_until_ns() follows the deadline.
START_TEST(rate_loop_sim_shift_and_serve_until) {
  const int64_t P = 3'000'000;
  SimLoop loop(P);
  const int64_t t0 = loop.clock().t;
  loop.start();
  ck_assert_int_eq(loop.serve_until_ns(), t0 + P - SimLoop::kServeMarginNs);
  loop.wait();
  loop.shift(300'000);
  ck_assert_int_eq(loop.phase_ns(), 300'000);
  ck_assert_int_eq(loop.deadline_ns(), t0 + 2 * P + 300'000);
  ck_assert_int_eq(loop.serve_until_ns(), t0 + 2 * P + 300'000 - 100'000);
  RateTick t = loop.wait();
  ck_assert_int_eq(t.deadline_ns, t0 + 2 * P + 300'000);
  ck_assert_int_eq(loop.deadline_ns(), t0 + 3 * P + 300'000);  // the period is unchanged
  loop.shift(-500'000);
  ck_assert_int_eq(loop.phase_ns(), -200'000);
  t = loop.wait();
  ck_assert_int_eq(t.deadline_ns, t0 + 3 * P - 200'000);
  ck_assert_int_eq(t.lateness_ns, 0);
  // Shifted 1.5 periods back: the deadline is half a period in the past; one tick at once, late by it.
  loop.shift(-(P + P / 2));
  t = loop.wait();
  ck_assert_int_eq(t.lateness_ns, P / 2);
  ck_assert_int_eq(t.missed, 0);
  ck_assert_int_eq(loop.deadline_ns(), loop.clock().t + P / 2);
  t = loop.wait();
  ck_assert_int_eq(t.lateness_ns, 0);
  ck_assert_int_eq(loop.overruns(), 0);
  // The serve margin is at most a quarter period.
  SimLoop fast(200'000);
  fast.start();
  ck_assert_int_eq(fast.serve_until_ns(), fast.deadline_ns() - 50'000);
  loop.start();
  ck_assert_int_eq(loop.phase_ns(), 0);
}
END_TEST

// The phase lock on a simulated clock pair (no sleeping): events (states) every period with up to 150 us of
// arrival jitter, the first ones landing right at the ticks. Each tick uses the newest event that arrived by
// its deadline. Free-running, such a phase puts two events into some periods and none into others; locked,
// every tick after the first 100 uses exactly one event, `lag` after it (within the jitter).
struct PhaseSim {
  int64_t ticks_used_two_or_more = 0, ticks_without_event = 0, max_abs_correction = 0;
  int64_t min_lag = INT64_MAX, max_lag = INT64_MIN;
};
static PhaseSim simulate_phase(int64_t lag_ns, int settle, int n) {
  const int64_t period = 1'000'000, jitter = 150'000;
  PhaseLock lock(period, lag_ns);
  uint64_t rng = 12345;
  auto arrival = [&](int64_t k) {  // deterministic jitter in [0, jitter)
    rng = rng * 6364136223846793005ULL + 1442695040888963407ULL;
    return k * period - 20'000 + int64_t((rng >> 33) % uint64_t(jitter));
  };
  PhaseSim s;
  int64_t shift = 0, next_event = 1, next_arrival = arrival(1);
  for (int64_t k = 1; k <= settle + n; ++k) {
    const int64_t deadline = k * period + shift;
    int used = 0;
    int64_t newest = 0;
    while (next_arrival <= deadline) {
      ++used;
      newest = next_arrival;
      next_arrival = arrival(++next_event);
    }
    int64_t c = 0;
    if (used > 0) c = lock.correction(deadline, newest);
    shift += c;
    if (k <= settle) continue;
    if (used == 0) ++s.ticks_without_event;
    if (used >= 2) ++s.ticks_used_two_or_more;
    if (used > 0) {
      s.min_lag = std::min(s.min_lag, deadline - newest);
      s.max_lag = std::max(s.max_lag, deadline - newest);
    }
    s.max_abs_correction = std::max(s.max_abs_correction, c < 0 ? -c : c);
  }
  return s;
}

START_TEST(phase_lock_keeps_one_state_per_tick) {
  const PhaseSim free_running = simulate_phase(0, 100, 2000);
  ck_assert_int_gt(free_running.ticks_used_two_or_more, 100);  // the failure the lock removes
  const PhaseSim locked = simulate_phase(300'000, 100, 2000);
  ck_assert_int_eq(locked.ticks_used_two_or_more, 0);
  ck_assert_int_eq(locked.ticks_without_event, 0);
  ck_assert_int_ge(locked.min_lag, 300'000 - 150'000);
  ck_assert_int_le(locked.max_lag, 300'000 + 150'000);
  ck_assert_int_le(locked.max_abs_correction, 1'000'000 / 16);
  // the lag is clamped to half a period
  ck_assert_int_eq(PhaseLock(1'000'000, 900'000).lag_ns(), 500'000);
  ck_assert_int_eq(PhaseLock(1'000'000, 0).correction(5'000'000, 1'000'000), 0);
  ck_assert_int_eq(PhaseLock(1'000'000, 300'000).correction(5'000'000, 1'000'000), -1'000'000 / 16);
}
END_TEST

// ---- queue ----------------------------------------------------------------------------------------------
START_TEST(queue_bounds_and_counts) {
  MessageQueue q(4, 16);
  uint8_t buf[32];
  for (int i = 0; i < 32; ++i) buf[i] = uint8_t(i);
  for (int i = 0; i < 6; ++i) q.push(buf + i, 8, 100 + i);  // 4 fit, 2 dropped
  q.push(buf, 17, 0);                                          // oversize
  ck_assert_int_eq(q.received(), 4);
  ck_assert_int_eq(q.dropped_full(), 2);
  ck_assert_int_eq(q.dropped_oversize(), 1);
  Received rx;
  for (int i = 0; i < 4; ++i) {
    ck_assert(q.pop(rx));
    ck_assert_int_eq(rx.size, 8);
    ck_assert_int_eq(rx.data[0], i);
    ck_assert_int_eq(rx.recv_utime, 100 + i);
  }
  ck_assert(!q.pop(rx));
  q.push(buf, 16, 0);  // wraps around
  ck_assert(q.pop(rx) && rx.size == 16 && rx.data[15] == 15);
}
END_TEST

// ---- codec ----------------------------------------------------------------------------------------------
START_TEST(codec_rejects_hostile_packets) {
  hdrac::joint_torque_t m;
  prepare(m, 6);
  m.utime = 123;
  m.state_seq = 7;
  for (int i = 0; i < 6; ++i) m.torque[i] = i * 1.5;
  std::vector<uint8_t> b(m.getEncodedSize());
  ck_assert_int_eq(m.encode(b.data(), 0, int(b.size())), int(b.size()));
  ck_assert_int_eq(b.size(), 80);

  hdrac::joint_torque_t out;
  prepare(out, 6);
  const double* storage = out.torque.data();
  Received rx{b.data(), int(b.size()), 0, 0};
  ck_assert(decode_joint_torque(rx, 6, out) == DecodeResult::Ok);
  ck_assert_int_eq(out.state_seq, 7);
  ck_assert(out.torque[5] == 7.5);
  ck_assert_ptr_eq(out.torque.data(), storage);  // decoded in place, no reallocation

  // Truncated.
  Received tr{b.data(), 60, 0, 0};
  ck_assert(decode_joint_torque(tr, 6, out) == DecodeResult::Undecodable);
  // A valid encoding with bytes after it.
  std::vector<uint8_t> longer = b;
  longer.resize(b.size() + 3, 0xab);
  Received lr{longer.data(), int(longer.size()), 0, 0};
  ck_assert(decode_joint_torque(lr, 6, out) == DecodeResult::Undecodable);
  // Another type's fingerprint.
  hdrac::joint_state_t st;
  prepare(st, 6);
  ck_assert(decode_joint_state(rx, 6, st) == DecodeResult::Undecodable);
  // Hostile num_joints = 2^31 - 1: rejected before any vector is resized.
  std::vector<uint8_t> h = b;
  h[24] = 0x7f; h[25] = h[26] = h[27] = 0xff;
  Received hr{h.data(), int(h.size()), 0, 0};
  ck_assert(decode_joint_torque(hr, 6, out) == DecodeResult::WrongNumJoints);
  ck_assert_int_eq(out.torque.capacity(), 6);
  // Five joints: a well-formed message of the wrong size.
  hdrac::joint_torque_t five;
  prepare(five, 5);
  std::vector<uint8_t> f(five.getEncodedSize());
  five.encode(f.data(), 0, int(f.size()));
  Received fr{f.data(), int(f.size()), 0, 0};
  ck_assert(decode_joint_torque(fr, 6, out) == DecodeResult::WrongNumJoints);
  // Random bytes.
  std::vector<uint8_t> r(80);
  srand(3);
  int undecodable = 0;
  for (int k = 0; k < 1000; ++k) {
    for (auto& c : r) c = uint8_t(rand());
    Received rr{r.data(), int(r.size()), 0, 0};
    undecodable += decode_joint_torque(rr, 6, out) == DecodeResult::Undecodable;
  }
  ck_assert_int_eq(undecodable, 1000);
  int32_t v;
  ck_assert(!peek_i32(tr, 58, v) && peek_i32(tr, 24, v) && v == 6);
}
END_TEST

// A string length of 0 or below made lcm-gen's decode() throw std::length_error (it assigns length - 1
// bytes first): the string-bearing messages are read through decoders that check every length.
template <class T>
static std::vector<uint8_t> encoded(const T& m) {
  std::vector<uint8_t> b(size_t(m.getEncodedSize()));
  ck_assert_int_eq(m.encode(b.data(), 0, int(b.size())), int(b.size()));
  return b;
}
static void put_i32(std::vector<uint8_t>& b, size_t at, int32_t v) {
  for (int i = 0; i < 4; ++i) b[at + size_t(i)] = uint8_t(uint32_t(v) >> (24 - 8 * i));
}

START_TEST(codec_checks_string_lengths) {
  hdrac::config_t c;
  c.utime = 9;
  c.source = "controller";
  c.text = "{\"name\": \"x\"}";
  std::vector<uint8_t> b = encoded(c);
  hdrac::config_t out;
  Received rx{b.data(), int(b.size()), 0, 0};
  ck_assert(decode_config(rx, out) == DecodeResult::Ok);
  ck_assert(out.source == "controller" && out.text == c.text && out.utime == 9);
  // source's length at byte 16 (fingerprint, utime): 0, -1, and one past the packet
  for (int32_t bad : {0, -1, int32_t(b.size())}) {
    std::vector<uint8_t> h = b;
    put_i32(h, 16, bad);
    Received hr{h.data(), int(h.size()), 0, 0};
    ck_assert_msg(decode_config(hr, out) == DecodeResult::Undecodable, "source length %d", bad);
  }
  // text's length, after source's 4 + 11 bytes
  std::vector<uint8_t> t = b;
  put_i32(t, 16 + 4 + 11, 0);
  Received txr{t.data(), int(t.size()), 0, 0};
  ck_assert(decode_config(txr, out) == DecodeResult::Undecodable);
  Received shortr{b.data(), 18, 0, 0};
  ck_assert(decode_config(shortr, out) == DecodeResult::Undecodable);

  hdrac::controller_status_t st;
  prepare(st, 7);
  st.scheme = "hdrac";
  st.variant = "svd";
  st.damping = "rho2";
  st.task = "pose";
  st.limits = "ignore";
  st.state_seq = 41;
  st.torque_command[6] = 2.5;
  std::vector<uint8_t> sb = encoded(st);
  hdrac::controller_status_t sout;
  Received sr{sb.data(), int(sb.size()), 0, 0};
  ck_assert(decode_controller_status(sr, 7, sout) == DecodeResult::Ok);
  ck_assert(sout.state_seq == 41 && sout.task == "pose" && sout.torque_command[6] == 2.5);
  ck_assert(decode_controller_status(sr, 6, sout) == DecodeResult::WrongNumJoints);
  // num_joints after the five names: 24 + (4+6) + (4+4) + (4+5) + (4+5) + (4+7) = 71; 2^31 - 1 allocates nothing
  std::vector<uint8_t> hs = sb;
  put_i32(hs, 71, 0x7fffffff);
  Received hsr{hs.data(), int(hs.size()), 0, 0};
  ck_assert(decode_controller_status(hsr, 7, sout) == DecodeResult::WrongNumJoints);
  put_i32(hs, 24, 0);  // scheme's length
  ck_assert(decode_controller_status(hsr, 7, sout) == DecodeResult::Undecodable);
  ck_assert(decode_config(sr, out) == DecodeResult::Undecodable);  // another type's fingerprint

  hdrac::plant_status_t ps;
  ps.mode = "lockstep";
  ps.seq = 3;
  std::vector<uint8_t> pb = encoded(ps);
  hdrac::plant_status_t pout;
  Received pr{pb.data(), int(pb.size()), 0, 0};
  ck_assert(decode_plant_status(pr, pout) == DecodeResult::Ok && pout.mode == "lockstep" && pout.seq == 3);
  put_i32(pb, 24, -5);
  ck_assert(decode_plant_status(pr, pout) == DecodeResult::Undecodable);
}
END_TEST

// The timed tests (shutdown, bus) run at the daemons' SCHED_FIFO priority when permitted: there a wait
// longer than its bound means the machine stalled, which the stall record of tests/rt-evidence (a probe at
// that priority) shows.
static void at_the_daemons_priority() {
  sched_param sp = {};
  sp.sched_priority = 80;
  sched_setscheduler(0, SCHED_FIFO, &sp);
}

// ---- shutdown -------------------------------------------------------------------------------------------
START_TEST(sigterm_interrupts_the_loop) {
  at_the_daemons_priority();
  ck_assert(install_stop_handlers());
  ck_assert(!stop_requested());
  RateLoop loop(500'000'000);  // 0.5 s period
  loop.start();
  const int64_t t = mono_ns();
  // A SIGTERM 20 ms from now, from a timer.
  timer_t tm;
  sigevent sev = {};
  sev.sigev_notify = SIGEV_SIGNAL;
  sev.sigev_signo = SIGTERM;
  ck_assert_int_eq(timer_create(CLOCK_MONOTONIC, &sev, &tm), 0);
  itimerspec its = {};
  its.it_value = to_timespec(20'000'000);
  timer_settime(tm, 0, &its, nullptr);
  RateLoop::Tick tk = loop.wait();
  const int64_t woke = mono_ns();
  ck_assert(tk.interrupted);
  ck_assert(stop_requested());
  ck_assert_int_eq(stop_signal(), SIGTERM);
  hdrac_ck_assert_bound(woke - t < 200'000'000, 200.0, (woke - t) * 1e-6, t, woke,
                        "the SIGTERM 20 ms in ends the wait within 200 ms: %.1f ms", (woke - t) * 1e-6);
  char c;
  ck_assert_int_eq(read(stop_fd(), &c, 1), 1);  // the self-pipe got its byte
}
END_TEST

// ---- udpm_receiver: LCM's wire format from crafted datagrams (no socket) --------------------------------
namespace {
struct Got {
  std::vector<std::string> channels;
  std::vector<std::vector<uint8_t>> data;
  std::vector<int64_t> utime;
};
void got_one(void* user, const LcmMessage& m) {
  auto* g = static_cast<Got*>(user);
  ck_assert_int_eq(int(std::strlen(m.channel)), m.channel_len);
  g->channels.emplace_back(m.channel, size_t(m.channel_len));
  g->data.emplace_back(m.data, m.data + m.size);
  g->utime.push_back(m.recv_utime);
}
void put32(std::vector<uint8_t>& b, uint32_t v) {
  for (int s = 24; s >= 0; s -= 8) b.push_back(uint8_t(v >> s));
}
void put16(std::vector<uint8_t>& b, uint16_t v) {
  b.push_back(uint8_t(v >> 8));
  b.push_back(uint8_t(v));
}
std::vector<uint8_t> short_msg(uint32_t seq, const std::string& ch, const std::vector<uint8_t>& payload) {
  std::vector<uint8_t> b;
  put32(b, kUdpmMagicShort);
  put32(b, seq);
  b.insert(b.end(), ch.begin(), ch.end());
  b.push_back(0);
  b.insert(b.end(), payload.begin(), payload.end());
  return b;
}
// The fragments of `payload` on `ch` as LCM cuts them: `part` payload bytes each, the channel in fragment 0.
std::vector<std::vector<uint8_t>> fragments(uint32_t seq, const std::string& ch, const std::vector<uint8_t>& payload,
                                            size_t part) {
  std::vector<std::vector<uint8_t>> out;
  const size_t n = (payload.size() + part - 1) / part;
  for (size_t k = 0; k < n; ++k) {
    std::vector<uint8_t> b;
    put32(b, kUdpmMagicFragment);
    put32(b, seq);
    put32(b, uint32_t(payload.size()));
    put32(b, uint32_t(k * part));
    put16(b, uint16_t(k));
    put16(b, uint16_t(n));
    if (k == 0) {
      b.insert(b.end(), ch.begin(), ch.end());
      b.push_back(0);
    }
    const size_t end = std::min(payload.size(), (k + 1) * part);
    b.insert(b.end(), payload.begin() + long(k * part), payload.begin() + long(end));
    out.push_back(b);
  }
  return out;
}
std::vector<uint8_t> bytes(size_t n, uint8_t seed) {
  std::vector<uint8_t> v(n);
  for (size_t i = 0; i < n; ++i) v[i] = uint8_t(seed + i * 7);
  return v;
}
}  // namespace

START_TEST(udpm_short_fragments_and_garbage) {
  UdpmReceiver rx(UdpmEndpoint(), 10000, 4, 0, false);
  Got g;
  const auto feed = [&](const std::vector<uint8_t>& d, uint32_t addr, uint16_t port, int64_t t) {
    return rx.feed(d.data(), int(d.size()), addr, port, t, got_one, &g);
  };
  // a whole message, an empty one
  ck_assert_int_eq(feed(short_msg(1, "HDRAC_STATE", bytes(176, 1)), 1, 100, 11), 1);
  ck_assert_int_eq(feed(short_msg(2, "X", {}), 1, 100, 12), 1);
  ck_assert(g.channels[0] == "HDRAC_STATE" && g.data[0] == bytes(176, 1) && g.utime[0] == 11);
  ck_assert(g.channels[1] == "X" && g.data[1].empty());
  // fragments out of order and repeated, interleaved with another sender's: each message whole, once
  const std::vector<uint8_t> big = bytes(4000, 3), other = bytes(2500, 9);
  auto fa = fragments(7, "HDRAC_CONFIG", big, 1400), fb = fragments(7, "HDRAC_CONFIG", other, 1400);
  ck_assert_int_eq(feed(fa[2], 1, 100, 20), 0);
  ck_assert_int_eq(feed(fb[1], 2, 100, 21), 0);
  ck_assert_int_eq(feed(fa[0], 1, 100, 22), 0);
  ck_assert_int_eq(feed(fa[2], 1, 100, 23), 0);  // a duplicate
  ck_assert_int_eq(feed(fb[0], 2, 100, 24), 1);
  ck_assert_int_eq(feed(fa[1], 1, 100, 25), 1);
  ck_assert_int_eq(int(g.data.size()), 4);
  ck_assert(g.channels[2] == "HDRAC_CONFIG" && g.data[2] == other && g.utime[2] == 24);
  ck_assert(g.channels[3] == "HDRAC_CONFIG" && g.data[3] == big && g.utime[3] == 25);
  // twelve fragments in reverse order, each twice
  {
    const std::vector<uint8_t> many = bytes(9000, 4);
    auto f = fragments(20, "MANY", many, 800);
    ck_assert_int_eq(int(f.size()), 12);
    int done = 0;
    for (size_t k = f.size(); k-- > 0;) done += feed(f[k], 5, 7, 26) + feed(f[k], 5, 7, 27);
    ck_assert_int_eq(done, 1);
    ck_assert(g.channels.back() == "MANY" && g.data.back() == many);
  }
  ck_assert_int_eq(rx.counters().duplicates, 12);  // fa[2], and the twelve but the last (its repeat opens anew)
  // a newer message from a sender leaves its older one open: both complete
  auto f1 = fragments(8, "A", big, 1400), f2 = fragments(9, "A", other, 1400);
  feed(f1[0], 1, 100, 30);
  for (const auto& f : f2) feed(f, 1, 100, 31);
  ck_assert(g.data.back() == other);
  feed(f1[2], 1, 100, 32);
  ck_assert_int_eq(feed(f1[1], 1, 100, 33), 1);
  ck_assert(g.data.back() == big);
  ck_assert_int_eq(rx.counters().fragments_lost, 0);
  ck_assert_int_eq(rx.counters().evicted, 0);
  // larger than max_message_bytes: counted once, never delivered
  const size_t before = g.data.size();
  for (const auto& f : fragments(10, "A", bytes(20000, 5), 1400)) feed(f, 3, 100, 40);
  ck_assert_int_eq(rx.counters().oversize, 1);
  // one fragment claiming a huge size, however often repeated, is a malformed datagram, not a lost message;
  // a second fragment of the same message makes it one
  {
    const auto huge = fragments(14, "HDRAC_STATE", bytes(30000, 6), 1400);
    const int64_t m1 = rx.counters().malformed;
    for (int k = 0; k < 3; ++k) feed(huge[0], 6, 100, 42);
    ck_assert_int_eq(rx.counters().oversize, 1);
    ck_assert_int_eq(rx.counters().malformed - m1, 1);
    feed(huge[5], 6, 100, 43);
    ck_assert_int_eq(rx.counters().oversize, 2);
    for (const auto& f : huge) feed(f, 6, 100, 44);
    ck_assert_int_eq(rx.counters().oversize, 2);
  }
  ck_assert_int_eq(int(feed(short_msg(11, "A", bytes(10001, 1)), 3, 100, 41)), 0);
  ck_assert_int_eq(rx.counters().oversize, 3);
  // garbage: short datagrams, bad magic, no NUL in the channel, an empty or overlong channel, fragment
  // headers that contradict themselves or overrun the message
  std::vector<std::vector<uint8_t>> bad = {{},
                                           {0x4c, 0x43, 0x30, 0x32},
                                           {0x4c, 0x43, 0x30, 0x32, 0, 0, 0, 1},
                                           {1, 2, 3, 4, 5, 6, 7, 8, 9, 10},
                                           short_msg(1, "", bytes(4, 1)),
                                           short_msg(1, std::string(64, 'c'), bytes(4, 1)),
                                           short_msg(1, "HDRAC STATE", bytes(4, 1)),        // a space
                                           short_msg(1, "HDRAC_\xff\xfe", bytes(4, 1))};    // not ASCII
  {
    std::vector<uint8_t> b = short_msg(1, "ABC", {});
    b.pop_back();  // no NUL
    bad.push_back(b);
    auto f = fragments(12, "A", bytes(3000, 1), 1400);
    f[1][19] = 5;  // fragments_in_msg changed: no longer below it
    f[1][17] = 9;  // fragment_no 9 >= 5... and inconsistent with the first
    bad.push_back(f[1]);
    auto h = fragments(13, "A", bytes(100, 1), 1400);
    h[0][11] = 10;  // claims 10 bytes, carries 100
    bad.push_back(h[0]);
  }
  const int64_t m0 = rx.counters().malformed;
  for (const auto& b : bad) ck_assert_int_eq(rx.feed(b.data(), int(b.size()), 4, 100, 50, got_one, &g), 0);
  ck_assert_int_eq(rx.counters().malformed - m0, int64_t(bad.size()));
  ck_assert_int_eq(int(g.data.size()), int(before));
  // and a genuine message still passes afterwards
  ck_assert_int_eq(feed(short_msg(3, "HDRAC_STATE", bytes(10, 2)), 1, 100, 60), 1);
  ck_assert_int_eq(rx.counters().messages, int64_t(g.data.size()));
}
END_TEST

// Every reassembly slot busy: a fifth sender's message takes the least recently used slot, whose message is
// lost (counted); the other three complete. A fragment cut short never completes its message, and the
// sender's next message abandons it (counted); a datagram cut inside its header is malformed.
START_TEST(udpm_eviction_and_truncation) {
  UdpmReceiver rx(UdpmEndpoint(), 100000, 4, 0, false);
  Got g;
  const auto feed = [&](const std::vector<uint8_t>& d, uint32_t addr) {
    return rx.feed(d.data(), int(d.size()), addr, 100, 1, got_one, &g);
  };
  std::vector<std::vector<std::vector<uint8_t>>> f;
  for (uint8_t k = 0; k < 5; ++k) f.push_back(fragments(1, "E", bytes(3000, k), 1400));
  for (uint32_t k = 0; k < 4; ++k) ck_assert_int_eq(feed(f[k][1], k + 1), 0);  // 4 slots busy
  ck_assert_int_eq(rx.counters().fragments_lost, 0);
  ck_assert_int_eq(feed(f[4][0], 5), 0);  // sender 1's is the least recently used
  ck_assert_int_eq(rx.counters().fragments_lost, 1);
  ck_assert_int_eq(rx.counters().evicted, 1);
  ck_assert_int_eq(rx.counters().fragments_dropped, 1);
  for (uint32_t k = 1; k < 5; ++k)
    for (size_t i = 0; i < f[k].size(); ++i)
      if (!(k < 4 && i == 1)) feed(f[k][i], k + 1);
  ck_assert_int_eq(int(g.data.size()), 4);
  for (uint32_t k = 1; k < 5; ++k) ck_assert(g.data[k - 1] == bytes(3000, uint8_t(k)));
  // sender 1's remaining fragments start afresh and lack fragment 1: nothing delivered
  feed(f[0][0], 1);
  feed(f[0][2], 1);
  ck_assert_int_eq(int(g.data.size()), 4);
  // a last fragment cut short: every fragment came but not every byte, so the message is malformed (counted),
  // never delivered short; a fragment cut short before the last leaves the message open until the sender's
  // next one abandons it (counted as lost)
  auto t = fragments(2, "T", bytes(3000, 9), 1400);
  const int64_t lost0 = rx.counters().fragments_lost, bad0 = rx.counters().malformed;
  feed(t[0], 7);
  feed(t[1], 7);
  t[2].resize(t[2].size() - 10);
  ck_assert_int_eq(feed(t[2], 7), 0);
  ck_assert_int_eq(rx.counters().malformed - bad0, 1);
  ck_assert_int_eq(int(g.data.size()), 4);
  auto t2 = fragments(3, "T", bytes(3000, 8), 1400);
  feed(t2[0], 7);
  t2[1].resize(t2[1].size() - 10);
  feed(t2[1], 7);
  ck_assert_int_eq(feed(short_msg(3, "T", bytes(5, 1)), 7), 1);  // a short message needs no slot
  auto t4 = fragments(4, "T", bytes(2000, 2), 1400), t5 = fragments(5, "T", bytes(2000, 4), 1400);
  feed(t4[0], 7);  // the sender's second open message: a slot of its own
  ck_assert_int_eq(rx.counters().fragments_lost - lost0, 0);
  feed(t5[0], 7);  // its third: its least recently used, the one cut short, is given up
  ck_assert_int_eq(rx.counters().fragments_lost - lost0, 1);
  ck_assert_int_eq(feed(t4[1], 7), 1);
  ck_assert(g.data.back() == bytes(2000, 2));
  ck_assert_int_eq(feed(t5[1], 7), 1);
  ck_assert(g.data.back() == bytes(2000, 4));
  // cut inside the fragment header: malformed, and the sender's open message is unaffected
  const int64_t m0 = rx.counters().malformed;
  auto u = fragments(5, "U", bytes(2000, 3), 1400);
  feed(u[0], 8);
  std::vector<uint8_t> cut(u[1].begin(), u[1].begin() + 19);
  ck_assert_int_eq(feed(cut, 8), 0);
  ck_assert_int_eq(rx.counters().malformed - m0, 1);
  ck_assert_int_eq(feed(u[1], 8), 1);
  ck_assert(g.data.back() == bytes(2000, 3));
}
END_TEST

// Keyed by (sender, sequence number), as LCM's receiver: one sender interleaving the fragments of two
// messages completes both; a third open message of that sender takes its own least recently used slot
// (counted), never another sender's, however many it opens; with the pool full, the least recently used.
START_TEST(udpm_one_sender_interleaves) {
  UdpmReceiver rx(UdpmEndpoint(), 100000, 4, 0, false);
  Got g;
  const auto feed = [&](const std::vector<uint8_t>& d, uint32_t addr, uint16_t port) {
    return rx.feed(d.data(), int(d.size()), addr, port, 1, got_one, &g);
  };
  const auto a = fragments(70, "A", bytes(9000, 1), 1000), b = fragments(71, "B", bytes(7000, 2), 1000);
  ck_assert_int_eq(int(a.size()), 9);
  ck_assert_int_eq(int(b.size()), 7);
  int done = 0;
  for (size_t k = 0; k < 9; ++k) {  // a forwards, b backwards, alternating
    done += feed(a[k], 1, 100);
    if (k < 7) done += feed(b[6 - k], 1, 100);
  }
  ck_assert_int_eq(done, 2);
  ck_assert(g.channels[0] == "B" && g.data[0] == bytes(7000, 2));
  ck_assert(g.channels[1] == "A" && g.data[1] == bytes(9000, 1));
  ck_assert_int_eq(rx.counters().fragments_lost + rx.counters().evicted + rx.counters().malformed, 0);
  // another sender's open message, then sender 1 opens 50 garbage messages: only its own slots turn over
  const auto c = fragments(5, "C", bytes(3000, 3), 1400);
  feed(c[0], 2, 100);
  for (uint32_t seq = 1000; seq < 1050; ++seq) feed(fragments(seq, "G", bytes(3000, 4), 1400)[1], 1, 100);
  ck_assert_int_eq(rx.counters().evicted, 48);
  ck_assert_int_eq(rx.counters().fragments_lost, 48);
  ck_assert_int_eq(feed(c[1], 2, 100), 0);
  ck_assert_int_eq(feed(c[2], 2, 100), 1);
  ck_assert(g.data.back() == bytes(3000, 3));
  // the same sender address on another port is another sender
  const auto d = fragments(5, "D", bytes(3000, 5), 1400), e = fragments(5, "E", bytes(3000, 6), 1400);
  for (size_t k = 0; k < 3; ++k) {
    feed(d[k], 1, 101);
    feed(e[k], 1, 102);
  }
  ck_assert(g.channels[g.channels.size() - 2] == "D" && g.data[g.data.size() - 2] == bytes(3000, 5));
  ck_assert(g.channels.back() == "E" && g.data.back() == bytes(3000, 6));
  // the pool full (sender 1's two garbage messages, then three senders): the least recently used goes
  const int64_t ev = rx.counters().evicted;
  const auto h = fragments(9, "H", bytes(3000, 7), 1400);
  feed(h[0], 3, 100);
  feed(h[0], 4, 100);
  ck_assert_int_eq(rx.counters().evicted - ev, 0);
  feed(h[0], 5, 100);  // sender 1's older garbage message
  ck_assert_int_eq(rx.counters().evicted - ev, 1);
  feed(h[0], 6, 100);  // and its newer
  ck_assert_int_eq(rx.counters().evicted - ev, 2);
  for (uint32_t s = 3; s <= 6; ++s) {
    ck_assert_int_eq(feed(h[1], s, 100), 0);
    ck_assert_int_eq(feed(h[2], s, 100), 1);
  }
  ck_assert_int_eq(rx.counters().evicted - ev, 2);
}
END_TEST

// Messages up to 1 MB (LCM cuts them into fragments of about 64 KiB): in order, reversed, shuffled with every
// fragment but the last twice, and two of them interleaved, each complete and byte for byte; the repeats
// counted.
START_TEST(udpm_one_megabyte) {
  UdpmReceiver rx(UdpmEndpoint(), 1 << 20, 4, 0, false);
  Got g;
  const auto feed = [&](const std::vector<uint8_t>& d, uint32_t addr) {
    return rx.feed(d.data(), int(d.size()), addr, 100, 1, got_one, &g);
  };
  const std::vector<uint8_t> mb = bytes(1 << 20, 11), other = bytes(1000000, 12);
  const auto f = fragments(1, "HDRAC_CONFIG", mb, 65000), o = fragments(2, "HDRAC_CONFIG", other, 65000);
  ck_assert_int_eq(int(f.size()), 17);
  int done = 0;
  for (const auto& d : f) done += feed(d, 1);
  for (size_t k = f.size(); k-- > 0;) done += feed(f[k], 2);
  std::vector<size_t> order(f.size());
  for (size_t k = 0; k < order.size(); ++k) order[k] = (k * 5) % order.size();  // 17 is prime: a permutation
  for (size_t i = 0; i < order.size(); ++i) {  // each twice but the last, which completes the message
    done += feed(f[order[i]], 3);
    if (i + 1 < order.size()) done += feed(f[order[i]], 3);
  }
  ck_assert_int_eq(done, 3);
  for (size_t k = 0; k < o.size() || k < f.size(); ++k) {
    if (k < f.size()) done += feed(f[f.size() - 1 - k], 4);
    if (k < o.size()) done += feed(o[k], 4);
  }
  ck_assert_int_eq(done, 5);
  ck_assert_int_eq(int(g.data.size()), 5);
  for (int k : {0, 1, 2}) ck_assert(g.data[size_t(k)] == mb);
  ck_assert(g.data[3] == other && g.data[4] == mb);
  ck_assert_int_eq(rx.counters().duplicates, 16);
  ck_assert_int_eq(rx.counters().malformed + rx.counters().fragments_lost + rx.counters().oversize, 0);
  // one byte over the limit: never reassembled, counted once as oversize
  const auto big = fragments(3, "HDRAC_CONFIG", bytes((1 << 20) + 1, 13), 65000);
  for (const auto& d : big) ck_assert_int_eq(feed(d, 5), 0);
  ck_assert_int_eq(rx.counters().oversize, 1);
  ck_assert_int_eq(int(g.data.size()), 5);
}
END_TEST

// feed() allocates nothing, whatever comes: whole and fragmented messages up to 1 MB, two senders and one
// sender interleaving, evictions, duplicates, garbage.
namespace {
struct Sum {
  int64_t messages = 0;
  uint64_t bytes = 0;
};
void summed(void* user, const LcmMessage& m) {
  auto* s = static_cast<Sum*>(user);
  ++s->messages;
  s->bytes += uint64_t(m.size);
}
}  // namespace

START_TEST(udpm_feed_allocates_nothing) {
  UdpmReceiver rx(UdpmEndpoint(), 1 << 20, 4, 0, false);
  std::vector<std::vector<uint8_t>> in;
  for (uint32_t k = 0; k < 6; ++k) {
    const auto f = fragments(k, "HDRAC_CONFIG", bytes(k == 0 ? 1 << 20 : 100000 + k, uint8_t(k)), 60000);
    in.insert(in.end(), f.rbegin(), f.rend());
    in.push_back(f[0]);  // a repeat: it opens the message anew
  }
  const auto a = fragments(50, "A", bytes(9000, 1), 1000), b = fragments(51, "B", bytes(7000, 2), 1000);
  for (size_t k = 0; k < a.size(); ++k) {
    in.push_back(a[k]);
    if (k < b.size()) in.push_back(b[k]);
  }
  for (uint32_t seq = 100; seq < 120; ++seq) in.push_back(fragments(seq, "G", bytes(3000, 3), 1400)[1]);
  in.push_back(short_msg(1, "HDRAC_STATE", bytes(176, 4)));
  in.push_back({0x4c, 0x43, 0x30, 0x33, 1, 2, 3});
  Sum sum;
  const long before = hdrac_alloc_count();
  hdrac_alloc_counting(1);
  for (size_t i = 0; i < in.size(); ++i)
    rx.feed(in[i].data(), int(in[i].size()), 1 + uint32_t(i % 3 == 0), 100, 1, summed, &sum);
  hdrac_alloc_counting(0);
  ck_assert_int_eq(hdrac_alloc_count() - before, 0);
  ck_assert_int_ge(sum.messages, 3);
  ck_assert_int_gt(rx.counters().evicted, 0);
  ck_assert_int_eq(rx.counters().datagrams, int64_t(in.size()));
}
END_TEST

START_TEST(udpm_url) {
  UdpmEndpoint ep;
  std::string err;
  ck_assert(parse_udpm_url("udpm://239.255.76.67:7667?ttl=0", ep, err));
  ck_assert_int_eq(ep.port, 7667);
  ck_assert_uint_eq(ep.group, 0xEFFF4C43u);
  ck_assert(parse_udpm_url("udpm://239.1.2.3:9000?ttl=1&recv_buf_size=4096&other=x", ep, err));
  ck_assert(ep.port == 9000 && ep.ttl == 1 && ep.recv_buf_bytes == 4096);
  ck_assert(parse_udpm_url("udpm://239.1.2.3", ep, err) && ep.port == 7667);
  for (const char* u : {"memq://", "udpm://10.0.0.1:7667", "udpm://239.1.2.3:0", "udpm://239.1.2.3:x",
                        "udpm://nohost:1", "udpm://239.1.2.3:7667?ttl=300", "udpm://239.1.2.3:7667?recv_buf_size=-1"}) {
    err.clear();
    ck_assert_msg(!parse_udpm_url(u, ep, err) && !err.empty(), "%s accepted", u);
  }
}
END_TEST

// ---- bus (real LCM, private namespace) -------------------------------------------------------------------
START_TEST(bus_round_trip_prefix_and_bad_packets) {
  at_the_daemons_priority();
  const char* url = getenv("HDRAC_TEST_LCM_URL");
  ck_assert_msg(url != nullptr, "HDRAC_TEST_LCM_URL not set");
  Bus a(url, "P1_"), b(url, "P2_");
  MessageQueue qa(64, 256), qb(64, 256);
  a.subscribe(hdrac::channels::kCommand, qa);
  b.subscribe(hdrac::channels::kCommand, qb);
  const std::string cha = a.channel(hdrac::channels::kCommand);
  ck_assert_str_eq(cha.c_str(), "P1_HDRAC_COMMAND");

  hdrac::joint_torque_t m;
  prepare(m, 6);
  int sent_good = 0;
  for (int i = 0; i < 20; ++i) {
    m.state_seq = i;
    ck_assert(a.publish(a.channel(hdrac::channels::kCommand), m));
    ++sent_good;
  }
  const uint8_t junk[5] = {1, 2, 3, 4, 5};
  for (int i = 0; i < 7; ++i) ck_assert(a.publish_raw(a.channel(hdrac::channels::kCommand), junk, 5));
  std::vector<uint8_t> big(300, 0);
  ck_assert(a.publish_raw(a.channel(hdrac::channels::kCommand), big.data(), int(big.size())));
  // Serve both buses for up to 1 s until everything arrived (the oversize packet, sent last, included).
  int good = 0, bad = 0;
  const int64_t end = mono_ns() + 1'000'000'000;
  hdrac::joint_torque_t out;
  prepare(out, 6);
  while (mono_ns() < end && (good + bad < 27 || qa.dropped_oversize() < 1)) {
    a.handle_until(mono_ns() + 10'000'000);
    b.handle_pending();
    Received rx;
    while (qa.pop(rx)) {
      if (decode_joint_torque(rx, 6, out) == DecodeResult::Ok) {
        ck_assert_int_eq(out.state_seq, good);
        ++good;
      } else {
        ++bad;
      }
    }
  }
  ck_assert_int_eq(good, sent_good);
  ck_assert_int_eq(bad, 7);
  ck_assert_int_eq(qa.dropped_oversize(), 1);
  ck_assert_int_eq(qb.received(), 0);  // other prefix: nothing
  ck_assert_int_eq(a.publish_errors(), 0);

  // handle_until honours its deadline when nothing comes.
  const int64_t t = mono_ns();
  ck_assert_int_eq(a.handle_until(t + 30'000'000), 0);
  const int64_t dt = mono_ns() - t;
  ck_assert_int_ge(dt, 29'000'000);
  hdrac_ck_assert_bound(dt < 80'000'000, 80.0, dt * 1e-6, t, t + dt,
                        "handle_until(now + 30 ms) returns within 80 ms: %.1f ms", dt * 1e-6);
  // ... and returns at once on a stop request.
  install_stop_handlers();
  request_stop();
  const int64_t t2 = mono_ns();
  ck_assert_int_eq(a.handle_until(t2 + 1'000'000'000), 0);
  const int64_t dt2 = mono_ns() - t2;
  hdrac_ck_assert_bound(dt2 < 50'000'000, 50.0, dt2 * 1e-6, t2, t2 + dt2,
                        "handle_until returns within 50 ms of a stop request: %.1f ms", dt2 * 1e-6);
}
END_TEST

// filter_received: after it, a bus no longer receives what it sends itself, nor messages on channels it does
// not subscribe to (which its receiver would have read and discarded); it still receives every other sender's
// messages on its channels, also those of another bus in the same process, fragmented ones included. That
// other bus, which did not ask, still receives everything, its own packets included.
START_TEST(bus_filter_received) {
  const char* url = getenv("HDRAC_TEST_LCM_URL");
  ck_assert_msg(url != nullptr, "HDRAC_TEST_LCM_URL not set");
  Bus b(url, "");
  MessageQueue qb(64, 8192), qb_other(64, 256);
  b.subscribe("HDRAC_COMMAND", qb);
  b.subscribe("HDRAC_COMMANDX", qb_other);  // a longer name with the same start
  Bus a(url, "");
  MessageQueue qa(64, 8192), qa_state(64, 256);
  a.subscribe("HDRAC_COMMAND", qa);
  a.subscribe("HDRAC_STATE", qa_state);
  hdrac::joint_torque_t m;
  prepare(m, 6);
  const std::string ch = a.channel("HDRAC_COMMAND");
  ck_assert(a.publish(ch, m));  // the send port is chosen here
  const auto serve = [&](int64_t want_a, int64_t want_b) {
    const int64_t end = mono_ns() + 1'000'000'000;
    while (mono_ns() < end && (qa.received() < want_a || qb.received() < want_b)) {
      a.handle_until(mono_ns() + 5'000'000);
      b.handle_pending();
    }
    const int64_t settle = mono_ns() + 50'000'000;  // and nothing more arrives
    while (mono_ns() < settle) {
      a.handle_until(settle);
      b.handle_pending();
    }
  };
  serve(1, 1);
  ck_assert_int_eq(qa.received(), 1);  // its own, before the filter
  ck_assert(a.filter_received());
  for (int i = 0; i < 5; ++i) ck_assert(a.publish(ch, m));
  for (int i = 0; i < 5; ++i) ck_assert(b.publish(ch, m));
  for (int i = 0; i < 3; ++i) ck_assert(b.publish(b.channel("HDRAC_COMMANDX"), m));  // not a's
  for (int i = 0; i < 2; ++i) ck_assert(b.publish(b.channel("HDRAC_STATE"), m));     // a's second channel
  std::vector<uint8_t> big(4000, 7);  // fragmented by LCM: passes as fragments
  ck_assert(b.publish_raw(ch, big.data(), int(big.size())));
  serve(1 + 5 + 1, 1 + 5 + 5 + 1);
  ck_assert_int_eq(qa.received(), 1 + 5 + 1);  // b's five and the large one, none of its own
  ck_assert_int_eq(qa_state.received(), 2);
  ck_assert_int_eq(qb.received(), 1 + 5 + 5 + 1);
  ck_assert_int_eq(qb_other.received(), 3);
}
END_TEST

// A receive buffer too small for a burst: what the kernel drops is counted (SO_RXQ_OVFL), and with what
// arrived it makes up every message sent.
START_TEST(bus_counts_the_kernels_drops) {
  const char* url = getenv("HDRAC_TEST_LCM_URL");
  ck_assert_msg(url != nullptr, "HDRAC_TEST_LCM_URL not set");
  std::string small = url;
  small += (small.find('?') == std::string::npos ? "?" : "&");
  small += "recv_buf_size=16384";
  Bus rx(small, "D_"), tx(url, "D_");
  MessageQueue q(512, 256);
  rx.subscribe(hdrac::channels::kCommand, q);
  hdrac::joint_torque_t m;
  prepare(m, 6);
  const int sent = 300;
  for (int i = 0; i < sent; ++i) {
    m.state_seq = i;
    ck_assert(tx.publish(tx.channel(hdrac::channels::kCommand), m));
  }
  const int64_t end = mono_ns() + 200'000'000;
  while (mono_ns() < end) rx.handle_until(mono_ns() + 10'000'000, q.depth() - q.pending());
  std::printf("bus_counts_the_kernels_drops: %d sent, %lld received, %lld dropped by the kernel\n", sent,
              (long long)q.received(), (long long)rx.socket_drops());
  ck_assert_msg(rx.socket_drops() > 0, "no drop counted with a 16 KiB buffer and %d messages", sent);
  ck_assert_msg(q.received() + rx.socket_drops() == sent, "received %lld + dropped %lld != sent %d",
                (long long)q.received(), (long long)rx.socket_drops(), sent);
  ck_assert_int_eq(q.dropped_full() + q.dropped_oversize(), 0);
  ck_assert_int_eq(rx.malformed(), 0);
}
END_TEST

// ---- udpm_receiver beside LCM's own receiver, both fed by LCM's sender (real sockets, private namespace) ----
namespace {
using Msgs = std::vector<std::pair<std::string, std::vector<uint8_t>>>;
void lcm_got(const lcm_recv_buf_t* rbuf, const char* channel, void* user) {
  const auto* d = static_cast<const uint8_t*>(rbuf->data);
  static_cast<Msgs*>(user)->emplace_back(channel, std::vector<uint8_t>(d, d + rbuf->data_size));
}
void ours_got(void* user, const LcmMessage& m) {
  if (std::strncmp(m.channel, "LCM_SELF_TEST", 13) == 0) return;  // what LCM's receiver sends itself on start
  static_cast<Msgs*>(user)->emplace_back(std::string(m.channel, size_t(m.channel_len)),
                                         std::vector<uint8_t>(m.data, m.data + m.size));
}
// What arrived on one channel, in order.
std::vector<std::vector<uint8_t>> on(const Msgs& m, const std::string& ch) {
  std::vector<std::vector<uint8_t>> out;
  for (const auto& [c, d] : m)
    if (c == ch) out.push_back(d);
  return out;
}

// UdpmReceiver and LCM's own receiver on the test's group (HDRAC_TEST_LCM_URL), each with what it got.
struct BothReceivers {
  UdpmEndpoint ep;
  std::string url;
  std::unique_ptr<UdpmReceiver> ours;
  lcm_t* ref = nullptr;
  Msgs got_lcm, got_ours;
  BothReceivers() {
    const char* env = getenv("HDRAC_TEST_LCM_URL");
    ck_assert_msg(env != nullptr, "HDRAC_TEST_LCM_URL not set");
    url = std::string(env) + "&recv_buf_size=8388608";
    std::string err;
    ck_assert_msg(parse_udpm_url(url, ep, err), "%s", err.c_str());
    ours = std::make_unique<UdpmReceiver>(ep, 2 << 20, 16, 0);
    ref = lcm_create(url.c_str());
    ck_assert(ref);
    lcm_subscribe(ref, "CONF_.*", lcm_got, &got_lcm);
    lcm_handle_timeout(ref, 0);  // LCM opens its receive socket on the first subscribe and handle
  }
  ~BothReceivers() { lcm_destroy(ref); }
  // until both have `want` messages, at most 5 s
  void serve(size_t want) {
    const int64_t end = mono_ns() + 5'000'000'000;
    while (mono_ns() < end && (got_lcm.size() < want || got_ours.size() < want)) {
      pollfd p[2] = {{ours->fd(), POLLIN, 0}, {lcm_get_fileno(ref), POLLIN, 0}};
      if (poll(p, 2, 10) <= 0) continue;
      if (p[0].revents & POLLIN) ours->receive(1 << 20, ours_got, &got_ours);
      if (p[1].revents & POLLIN) lcm_handle_timeout(ref, 0);
    }
  }
  // publish(sender 0 or 1, channel, data): one message each of `sizes` from sender 0, then two senders at once
  // from two threads (6 fragmented messages each, interleaving on the wire); both receivers get every one,
  // identical. Returns the messages sent.
  template <typename Publish>
  size_t sizes_and_two_senders(const size_t* sizes, size_t count, Publish publish) {
    Msgs sent;
    for (size_t i = 0; i < count; ++i) {
      const std::string ch = "CONF_" + std::to_string(sizes[i]);
      const std::vector<uint8_t> d = bytes(sizes[i], uint8_t(i));
      publish(0, ch, d);
      sent.emplace_back(ch, d);
      serve(sent.size());
    }
    ck_assert_int_eq(int(got_ours.size()), int(sent.size()));
    ck_assert(got_ours == sent);
    ck_assert(got_lcm == sent);
    const int each = 6;
    std::vector<std::vector<uint8_t>> a, b;
    for (int k = 0; k < each; ++k) {
      a.push_back(bytes(200000 + size_t(k) * 1000, uint8_t(k)));
      b.push_back(bytes(150000 + size_t(k) * 777, uint8_t(100 + k)));
    }
    std::thread ta([&] {
      for (const auto& d : a) publish(0, "CONF_A", d);
    });
    std::thread tb([&] {
      for (const auto& d : b) publish(1, "CONF_B", d);
    });
    ta.join();
    tb.join();
    serve(sent.size() + 2 * each);
    ck_assert(on(got_ours, "CONF_A") == a);
    ck_assert(on(got_ours, "CONF_B") == b);
    ck_assert(on(got_lcm, "CONF_A") == a);
    ck_assert(on(got_lcm, "CONF_B") == b);
    return sent.size() + 2 * each;
  }
  void nothing_lost() {
    ck_assert_int_eq(ours->counters().malformed, 0);
    ck_assert_int_eq(ours->counters().fragments_lost, 0);
    ck_assert_int_eq(ours->counters().oversize, 0);
    ck_assert_int_eq(ours->kernel_drops(), 0);
  }
};
}  // namespace

// Messages LCM's sender publishes, from empty to 1 MB (fragmented), and two senders publishing fragmented
// messages at once from two threads (their fragments interleave on the wire): UdpmReceiver delivers every
// one, byte for byte what was sent and what LCM's own receiver delivers, and counts nothing as garbage.
START_TEST(udpm_matches_lcm) {
  BothReceivers both;
  lcm_t* tx[2] = {lcm_create(both.url.c_str()), lcm_create(both.url.c_str())};
  ck_assert(tx[0] && tx[1]);
  const size_t sizes[] = {0, 1, 100, 1300, 1500, 4000, 65000, 300000, 1000000};
  both.sizes_and_two_senders(sizes, std::size(sizes), [&](int k, const std::string& ch, const std::vector<uint8_t>& d) {
    ck_assert_int_eq(lcm_publish(tx[k], ch.c_str(), d.data(), unsigned(d.size())), 0);
  });
  both.nothing_lost();
  std::printf("udpm_matches_lcm: %zu messages, %lld datagrams, identical to LCM's receiver\n", both.got_ours.size(),
              (long long)both.ours->counters().datagrams);
  lcm_destroy(tx[1]);
  lcm_destroy(tx[0]);
}
END_TEST

// receive(max) reads at most max datagrams, in batches of the constructor's size, and leaves the rest.
START_TEST(udpm_batched_reads) {
  const char* env = getenv("HDRAC_TEST_LCM_URL");
  ck_assert_msg(env != nullptr, "HDRAC_TEST_LCM_URL not set");
  UdpmEndpoint ep;
  std::string err;
  ck_assert(parse_udpm_url(env, ep, err));
  UdpmReceiver ours(ep, 1 << 16, 4, 1 << 22);
  lcm_t* tx = lcm_create(env);
  ck_assert(tx);
  const std::vector<uint8_t> d = bytes(50, 1);
  for (int i = 0; i < 100; ++i) ck_assert_int_eq(lcm_publish(tx, "BATCH", d.data(), unsigned(d.size())), 0);
  Msgs got;
  const int64_t end = mono_ns() + 2'000'000'000;
  pollfd p = {ours.fd(), POLLIN, 0};
  while (mono_ns() < end && poll(&p, 1, 10) <= 0) {
  }
  usleep(50'000);  // all 100 queued on the loopback by now
  ck_assert_int_eq(ours.receive(10, ours_got, &got), 10);
  ck_assert_int_eq(int(got.size()), 10);
  ck_assert_int_eq(ours.receive(7, ours_got, &got), 7);
  ck_assert_int_eq(ours.receive(1000, ours_got, &got), 83);
  ck_assert_int_eq(ours.receive(1000, ours_got, &got), 0);
  ck_assert_int_eq(int(got.size()), 100);
  ck_assert_int_eq(ours.counters().datagrams, 100);
  lcm_destroy(tx);
}
END_TEST

// ---- udpm_sender: hdrac's sender beside LCM's, and heard by LCM's receiver (real sockets, private namespace) --
namespace {
// A socket on the group that keeps every datagram as it came: what a sender put on the wire.
struct Tap {
  int fd = -1;
  explicit Tap(const UdpmEndpoint& ep) {
    fd = socket(AF_INET, SOCK_DGRAM | SOCK_NONBLOCK, 0);
    const int one = 1, buf = 64 << 20;
    setsockopt(fd, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
    if (setsockopt(fd, SOL_SOCKET, SO_RCVBUFFORCE, &buf, sizeof buf) != 0)
      setsockopt(fd, SOL_SOCKET, SO_RCVBUF, &buf, sizeof buf);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_port = htons(ep.port);
    ck_assert(bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0);
    ip_mreq mr{};
    mr.imr_multiaddr.s_addr = htonl(ep.group);
    ck_assert(setsockopt(fd, IPPROTO_IP, IP_ADD_MEMBERSHIP, &mr, sizeof mr) == 0);
  }
  ~Tap() { close(fd); }
  // Every datagram that arrives until `want` came (or 2 s passed), with the source port of each.
  std::vector<std::vector<uint8_t>> take(size_t want, std::vector<uint16_t>* ports = nullptr) {
    std::vector<std::vector<uint8_t>> out;
    std::vector<uint8_t> b(kUdpmMaxDatagram);
    const int64_t end = mono_ns() + 2'000'000'000;
    while (out.size() < want && mono_ns() < end) {
      pollfd p{fd, POLLIN, 0};
      if (poll(&p, 1, 10) <= 0) continue;
      sockaddr_in from{};
      socklen_t fl = sizeof from;
      const ssize_t n = recvfrom(fd, b.data(), b.size(), 0, reinterpret_cast<sockaddr*>(&from), &fl);
      if (n < 0) continue;
      out.emplace_back(b.begin(), b.begin() + n);
      if (ports) ports->push_back(ntohs(from.sin_port));
    }
    return out;
  }
};
// Sizes around every boundary of LCM's rule for the 7-byte channel "CONF_X" plus NUL: 65499 bytes go whole,
// a fragment carries 65487.
const size_t kSenderSizes[] = {0, 1, 100, 1500, 4000, 65000, 65491, 65492, 65493, 65494, 130966, 130967, 130968,
                               300000, 1000000};
}  // namespace

// The framing rule alone: counts at the boundaries, and the parts of each datagram.
START_TEST(udpm_sender_framing) {
  ck_assert_int_eq(udpm_datagram_count(6, 0), 1);
  ck_assert_int_eq(udpm_datagram_count(6, 65492), 1);
  ck_assert_int_eq(udpm_datagram_count(6, 65493), 2);
  ck_assert_int_eq(udpm_datagram_count(6, 2 * 65487 - 7), 2);
  ck_assert_int_eq(udpm_datagram_count(6, 2 * 65487 - 6), 3);
  ck_assert_int_eq(udpm_datagram_count(6, 1000000), 16);
  ck_assert_int_eq(udpm_datagram_count(0, 10), 0);    // no channel
  ck_assert_int_eq(udpm_datagram_count(64, 10), 0);   // longer than LCM's 63
  ck_assert_int_eq(udpm_datagram_count(63, 10), 1);
  ck_assert_int_eq(udpm_datagram_count(6, -1), 0);
  ck_assert_int_eq(udpm_datagram_count(6, 0x7fffffff), 32793);  // an int never needs more than 65535
  const std::vector<uint8_t> d = bytes(200000, 9);
  uint8_t h[kUdpmFragmentHeader];
  iovec parts[3];
  size_t covered = 0;
  for (int k = 0; k < 4; ++k) {
    const int n = udpm_datagram(77, "CONF_X", 6, d.data(), int(d.size()), k, h, parts);
    ck_assert_int_eq(n, k == 0 ? 3 : 2);
    ck_assert_int_eq(h[0] << 24 | h[1] << 16 | h[2] << 8 | h[3], int(kUdpmMagicFragment));
    ck_assert_int_eq(h[7], 77);
    ck_assert_int_eq(h[16] << 8 | h[17], k);
    ck_assert_int_eq(h[18] << 8 | h[19], 4);
    const int offset = h[12] << 24 | h[13] << 16 | h[14] << 8 | h[15];
    const iovec& payload = parts[n - 1];
    ck_assert_int_eq(offset, int(covered));
    ck_assert(payload.iov_base == d.data() + offset);
    size_t total = 0;
    for (int i = 0; i < n; ++i) total += parts[i].iov_len;
    ck_assert_int_le(int(total), kUdpmFragmentHeader + kUdpmFragmentPayload);
    if (k < 3) ck_assert_int_eq(int(total), kUdpmFragmentHeader + kUdpmFragmentPayload);
    covered += payload.iov_len;
  }
  ck_assert_int_eq(int(covered), int(d.size()));
  ck_assert_int_eq(udpm_datagram(77, "CONF_X", 6, d.data(), int(d.size()), 4, h, parts), 0);
}
END_TEST

// Datagram for datagram, byte for byte, what LCM's lcm_publish puts on the wire: the same messages from a
// fresh lcm_t and a fresh UdpmSender give the same datagrams (sequence numbers from 0 included), and every
// datagram of the sender carries its port.
START_TEST(udpm_sender_sends_what_lcm_sends) {
  const char* env = getenv("HDRAC_TEST_LCM_URL");
  ck_assert_msg(env != nullptr, "HDRAC_TEST_LCM_URL not set");
  UdpmEndpoint ep;
  std::string err;
  ck_assert_msg(parse_udpm_url(env, ep, err), "%s", err.c_str());
  Tap tap(ep);
  lcm_t* ref = lcm_create(env);
  ck_assert(ref);
  UdpmSender ours(ep);
  ck_assert_int_ne(ours.port(), 0);
  size_t datagrams = 0;
  for (size_t i = 0; i < std::size(kSenderSizes); ++i) {
    const std::vector<uint8_t> d = bytes(kSenderSizes[i], uint8_t(i));
    const size_t n = size_t(udpm_datagram_count(6, int(d.size())));
    ck_assert_int_eq(lcm_publish(ref, "CONF_X", d.data(), unsigned(d.size())), 0);
    const auto theirs = tap.take(n);
    ck_assert(ours.publish("CONF_X", d.data(), int(d.size())));
    std::vector<uint16_t> ports;
    const auto mine = tap.take(n, &ports);
    ck_assert_int_eq(int(theirs.size()), int(n));
    ck_assert_msg(mine == theirs, "size %zu: the datagrams differ from LCM's", d.size());
    for (uint16_t p : ports) ck_assert_int_eq(p, ours.port());
    datagrams += n;
  }
  ck_assert(tap.take(1).empty());  // nothing more
  ck_assert_int_eq(ours.messages(), int(std::size(kSenderSizes)));
  ck_assert_int_eq(ours.datagrams(), int(datagrams));
  ck_assert_int_eq(ours.errors(), 0);
  // what LCM refuses, refused: a channel of 64 bytes (no sequence number taken, as in LCM)
  ck_assert(!ours.publish(std::string(64, 'C'), "x", 1));
  ck_assert_int_ne(lcm_publish(ref, std::string(64, 'C').c_str(), "x", 1), 0);
  ck_assert_int_eq(ours.errors(), 1);
  ck_assert(ours.publish("CONF_X", "y", 1) && lcm_publish(ref, "CONF_X", "y", 1) == 0);
  const auto last = tap.take(2);
  ck_assert_int_eq(int(last.size()), 2);
  ck_assert(last[0] == last[1]);
  std::printf("udpm_sender_sends_what_lcm_sends: %zu messages, %zu datagrams, identical to LCM's\n",
              std::size(kSenderSizes) + 1, datagrams + 1);
  lcm_destroy(ref);
}
END_TEST

// LCM's own receiver (lcm_handle) and UdpmReceiver hear UdpmSender: every message from empty to 1 MB, two
// senders publishing fragmented messages at once from two threads, and one sender interleaving the fragments
// of two messages (one forwards, one backwards); every message identical to what was sent.
START_TEST(udpm_sender_heard_by_lcm) {
  BothReceivers both;
  UdpmSender tx[2] = {UdpmSender(both.ep), UdpmSender(both.ep)};
  const size_t sent = both.sizes_and_two_senders(kSenderSizes, std::size(kSenderSizes),
                                                 [&](int k, const std::string& ch, const std::vector<uint8_t>& d) {
                                                   ck_assert(tx[k].publish(ch, d.data(), int(d.size())));
                                                 });
  UdpmSender& tx1 = tx[0];
  Msgs& got_ours = both.got_ours;
  Msgs& got_lcm = both.got_lcm;
  // one sender, two messages' fragments interleaved on the wire
  const std::vector<uint8_t> c = bytes(400000, 50), e = bytes(300000, 60);
  const uint32_t sc = tx1.take_seq(), se = tx1.take_seq();
  const int nc = udpm_datagram_count(6, int(c.size())), ne = udpm_datagram_count(6, int(e.size()));
  ck_assert_int_eq(nc, 7);
  ck_assert_int_eq(ne, 5);
  for (int k = 0; k < nc; ++k) {
    ck_assert(tx1.send_datagram(sc, "CONF_C", c.data(), int(c.size()), k));
    if (k < ne) ck_assert(tx1.send_datagram(se, "CONF_E", e.data(), int(e.size()), ne - 1 - k));
  }
  both.serve(sent + 2);
  ck_assert(on(got_ours, "CONF_C") == std::vector<std::vector<uint8_t>>{c});
  ck_assert(on(got_ours, "CONF_E") == std::vector<std::vector<uint8_t>>{e});
  ck_assert(on(got_lcm, "CONF_C") == std::vector<std::vector<uint8_t>>{c});
  ck_assert(on(got_lcm, "CONF_E") == std::vector<std::vector<uint8_t>>{e});
  ck_assert_int_eq(int(got_lcm.size()), int(sent) + 2);
  both.nothing_lost();
  std::printf("udpm_sender_heard_by_lcm: %zu messages, each identical in LCM's receiver and in UdpmReceiver\n",
              got_lcm.size());
}
END_TEST

// UdpmSender::publish allocates nothing, whole or fragmented.
START_TEST(udpm_sender_allocates_nothing) {
  const char* env = getenv("HDRAC_TEST_LCM_URL");
  ck_assert_msg(env != nullptr, "HDRAC_TEST_LCM_URL not set");
  UdpmEndpoint ep;
  std::string err;
  ck_assert(parse_udpm_url(env, ep, err));
  UdpmSender tx(ep);
  const std::string ch = "CONF_ALLOC";
  const std::vector<uint8_t> small = bytes(300, 1), big = bytes(150000, 2);
  bool ok = true;
  const long before = hdrac_alloc_count();
  hdrac_alloc_counting(1);
  for (int i = 0; i < 50; ++i) ok = tx.publish(ch, small.data(), int(small.size())) && ok;
  ok = tx.publish(ch, big.data(), int(big.size())) && ok;
  hdrac_alloc_counting(0);
  ck_assert(ok);
  ck_assert_int_eq(hdrac_alloc_count() - before, 0);
  ck_assert_int_eq(tx.datagrams(), 50 + 3);
}
END_TEST

// ---- memory: the in-process transport ----------------------------------------------------------------------
// Two buses on one MemoryBus: each hears the other, and itself until its filter; the filter keeps only the
// other buses' messages on its channels; order is publish order; nothing waits, nothing is lost uncounted.
START_TEST(memory_round_trip_filter_and_order) {
  MemoryBus hub;
  Bus a(open_memory_transport(hub), "P_"), b(open_memory_transport(hub), "P_"), c(open_memory_transport(hub), "P_");
  ck_assert(a.transport() == TransportKind::Memory && a.url() == "memory");
  MessageQueue qa(64, 256), qb(64, 256), qc(64, 256);
  a.subscribe(hdrac::channels::kCommand, qa);
  b.subscribe(hdrac::channels::kState, qb);
  c.subscribe(hdrac::channels::kCommand, qc);
  hdrac::joint_torque_t m;
  prepare(m, 6);
  ck_assert(a.publish(a.channel(hdrac::channels::kCommand), m));
  ck_assert_int_eq(a.handle_pending(), 1);  // its own, as multicast loopback hands it back
  ck_assert_int_eq(qa.received(), 1);
  ck_assert(a.filter_received());
  for (int i = 0; i < 6; ++i) {
    m.state_seq = i;
    Bus& from = i % 2 ? b : a;  // a and b take turns on the command channel
    ck_assert(from.publish(from.channel(hdrac::channels::kCommand), m));
  }
  ck_assert(b.publish_raw(b.channel("HDRAC_OTHER"), "x", 1));  // a's filter drops it, c has no queue for it
  ck_assert_int_eq(a.handle_until(mono_ns() - 1), 3);  // b's three; a's own dropped
  ck_assert_int_eq(c.handle_pending(), 1 + 6);
  ck_assert_int_eq(b.handle_pending(), 0);  // no state was published; b's filterless inbox held the rest
  Received rx;
  hdrac::joint_torque_t out;
  prepare(out, 6);
  ck_assert(qa.pop(rx));  // the one before the filter
  for (int i = 1; i < 6; i += 2) {
    ck_assert(qa.pop(rx) && decode_joint_torque(rx, 6, out) == DecodeResult::Ok);
    ck_assert_int_eq(out.state_seq, i);
  }
  ck_assert(!qa.pop(rx));
  ck_assert(qc.pop(rx));
  for (int i = 0; i < 6; ++i) {
    ck_assert(qc.pop(rx) && decode_joint_torque(rx, 6, out) == DecodeResult::Ok);
    ck_assert_int_eq(out.state_seq, i);  // publish order, whoever published
  }
  // nothing waiting: handle_until waits out its deadline on the eventfd
  const int64_t t = mono_ns();
  ck_assert_int_eq(a.handle_until(t + 20'000'000), 0);
  ck_assert_int_ge(mono_ns() - t, 19'000'000);
  ck_assert_int_eq(a.socket_drops() + b.socket_drops() + c.socket_drops(), 0);
  ck_assert(!a.publish_raw(std::string(64, 'C'), "x", 1));  // LCM's channel limit holds here too
  ck_assert_int_eq(a.publish_errors(), 1);
}
END_TEST

// A full inbox counts what it cannot hold (socket_drops, as a full socket buffer), a message larger than
// the transport's largest counts as oversize, full inbox or not; the rest arrives, in order.
START_TEST(memory_counts_what_it_drops) {
  MemoryBus hub;
  auto t = open_memory_transport(hub, 100, 4);
  Transport* tr = t.get();
  Bus rx(std::move(t), ""), tx(open_memory_transport(hub), "");
  MessageQueue q(32, 256);
  rx.subscribe("CH", q);
  for (int i = 0; i < 10; ++i) ck_assert(tx.publish_raw("CH", &i, int(sizeof i)));
  std::vector<uint8_t> big(101, 1);
  ck_assert(tx.publish_raw("CH", big.data(), int(big.size())));
  ck_assert_int_eq(rx.handle_pending(), 4);
  ck_assert_int_eq(rx.socket_drops(), 6);
  ck_assert_int_eq(tr->receive_counters().oversize, 1);
  ck_assert_int_eq(q.received(), 4);
  Received r;
  for (int i = 0; i < 4; ++i) {
    ck_assert(q.pop(r) && r.size == int(sizeof i) && std::memcmp(r.data, &i, sizeof i) == 0);
  }
  ck_assert_int_eq(rx.handle_pending(), 0);
}
END_TEST

// After setup, publishing and serving allocate nothing.
START_TEST(memory_allocates_nothing) {
  MemoryBus hub;
  Bus a(open_memory_transport(hub), ""), b(open_memory_transport(hub), "");
  MessageQueue qa(8, 512), qb(8, 512);
  a.subscribe(hdrac::channels::kState, qa);
  b.subscribe(hdrac::channels::kCommand, qb);
  a.filter_received();
  b.filter_received();
  const std::string cs = a.channel(hdrac::channels::kState), cc = b.channel(hdrac::channels::kCommand);
  hdrac::joint_torque_t m;
  prepare(m, 6);
  int served = 0;
  Received r;
  const long before = hdrac_alloc_count();
  hdrac_alloc_counting(1);
  for (int i = 0; i < 100; ++i) {
    m.state_seq = i;
    a.publish(cc, m);
    served += b.handle_pending();
    b.publish(cs, m);
    served += a.handle_pending();
    while (qa.pop(r) || qb.pop(r)) {
    }
  }
  hdrac_alloc_counting(0);
  ck_assert_int_eq(hdrac_alloc_count() - before, 0);
  ck_assert_int_eq(served, 200);
}
END_TEST

// ---- transport: Bus over each transport, and the two on one group (real sockets, private namespace) ----
namespace {
// Serves the buses until every queue holds its count (or 2 s pass), then 50 ms more: nothing else comes.
void serve_all(std::initializer_list<Bus*> buses, std::initializer_list<std::pair<MessageQueue*, int64_t>> want) {
  const auto done = [&] {
    for (auto [q, n] : want)
      if (q->received() < n) return false;
    return true;
  };
  const int64_t end = mono_ns() + 2'000'000'000;
  while (mono_ns() < end && !done())
    for (Bus* b : buses) b->handle_until(mono_ns() + 2'000'000);
  const int64_t settle = mono_ns() + 50'000'000;
  while (mono_ns() < settle)
    for (Bus* b : buses) b->handle_until(mono_ns() + 2'000'000);
}
}  // namespace

// A bus on udpm and a bus on lcm hear each other, prefix for prefix, small and large messages alike.
START_TEST(transport_udpm_and_lcm_interoperate) {
  const char* url = getenv("HDRAC_TEST_LCM_URL");
  ck_assert_msg(url != nullptr, "HDRAC_TEST_LCM_URL not set");
  const std::string big_buf = std::string(url) + "&recv_buf_size=8388608";  // LCM's default holds 212 kB
  Bus u(url, "T_", TransportKind::Udpm, 300000), l(big_buf, "T_", TransportKind::Lcm, 300000);
  ck_assert(u.transport() == TransportKind::Udpm && l.transport() == TransportKind::Lcm);
  MessageQueue qu(64, 300000), ql(64, 300000);
  u.subscribe("HDRAC_STATE", qu);
  l.subscribe("HDRAC_COMMAND", ql);
  hdrac::joint_torque_t m;
  prepare(m, 6);
  for (int i = 0; i < 10; ++i) {
    m.state_seq = i;
    ck_assert(u.publish(u.channel("HDRAC_COMMAND"), m));
    ck_assert(l.publish_raw(l.channel("HDRAC_STATE"), &i, int(sizeof i)));
  }
  const std::vector<uint8_t> big = bytes(250000, 3);
  ck_assert(u.publish_raw(u.channel("HDRAC_COMMAND"), big.data(), int(big.size())));
  ck_assert(l.publish_raw(l.channel("HDRAC_STATE"), big.data(), int(big.size())));
  serve_all({&u, &l}, {{&qu, 11}, {&ql, 11}});
  ck_assert_int_eq(qu.received(), 11);
  ck_assert_int_eq(ql.received(), 11);
  Received rx;
  hdrac::joint_torque_t out;
  prepare(out, 6);
  for (int i = 0; i < 10; ++i) {
    ck_assert(ql.pop(rx));
    ck_assert(decode_joint_torque(rx, 6, out) == DecodeResult::Ok);
    ck_assert_int_eq(out.state_seq, i);
    ck_assert(qu.pop(rx));
    ck_assert_int_eq(rx.size, int(sizeof i));
    ck_assert_int_eq(std::memcmp(rx.data, &i, sizeof i), 0);
  }
  ck_assert(ql.pop(rx) && rx.size == int(big.size()) && std::memcmp(rx.data, big.data(), big.size()) == 0);
  ck_assert(qu.pop(rx) && rx.size == int(big.size()) && std::memcmp(rx.data, big.data(), big.size()) == 0);
  ck_assert_int_eq(u.publish_errors() + l.publish_errors(), 0);
  ck_assert_int_eq(u.malformed(), 0);
  // LCM refuses a channel longer than 63 bytes; so does udpm: counted
  ck_assert(!u.publish_raw(std::string(64, 'C'), "x", 1));
  ck_assert(!l.publish_raw(std::string(64, 'C'), "x", 1));
  ck_assert_int_eq(u.publish_errors(), 1);
  ck_assert_int_eq(l.publish_errors(), 1);
  ck_assert(!l.filter_received());  // LCM's sockets are LCM's
}
END_TEST

// The udpm bus's filter, attached before it ever published (its send port is known from the start): it no
// longer receives what it sends itself nor short messages on channels it does not subscribe to; it still
// receives every other sender's messages on its channels, another udpm bus's in the same process and an lcm
// bus's, large ones included. The other bus, which did not ask, still receives everything, its own included.
START_TEST(transport_udpm_filter_before_publishing) {
  const char* url = getenv("HDRAC_TEST_LCM_URL");
  ck_assert_msg(url != nullptr, "HDRAC_TEST_LCM_URL not set");
  Bus a(url, "", TransportKind::Udpm, 200000), b(url, "", TransportKind::Udpm, 200000), l(url, "", TransportKind::Lcm);
  MessageQueue qa(64, 200000), qa_state(64, 256), qb(64, 200000), qb_other(64, 256);
  a.subscribe("HDRAC_COMMAND", qa);
  a.subscribe("HDRAC_STATE", qa_state);
  b.subscribe("HDRAC_COMMAND", qb);
  b.subscribe("HDRAC_COMMANDX", qb_other);
  ck_assert(a.filter_received());
  hdrac::joint_torque_t m;
  prepare(m, 6);
  const std::string ch = "HDRAC_COMMAND";
  for (int i = 0; i < 5; ++i) ck_assert(a.publish(ch, m));
  for (int i = 0; i < 5; ++i) ck_assert(b.publish(ch, m));
  for (int i = 0; i < 3; ++i) ck_assert(b.publish(std::string("HDRAC_COMMANDX"), m));  // not a's
  for (int i = 0; i < 2; ++i) ck_assert(b.publish(std::string("HDRAC_STATE"), m));     // a's second channel
  for (int i = 0; i < 4; ++i) ck_assert(l.publish(ch, m));
  const std::vector<uint8_t> big = bytes(150000, 7);  // fragments pass the filter
  ck_assert(b.publish_raw(ch, big.data(), int(big.size())));
  ck_assert(a.publish_raw(ch, big.data(), int(big.size())));  // a's own: fragments, dropped by source
  serve_all({&a, &b, &l}, {{&qa, 10}, {&qa_state, 2}, {&qb, 16}, {&qb_other, 3}});
  ck_assert_int_eq(qa.received(), 5 + 4 + 1);  // b's, l's and b's large one: none of its own
  ck_assert_int_eq(qa_state.received(), 2);
  ck_assert_int_eq(qb.received(), 5 + 5 + 4 + 2);
  ck_assert_int_eq(qb_other.received(), 3);
  ck_assert_int_eq(a.malformed() + b.malformed(), 0);
}
END_TEST

// The lcm transport sizes LCM's own receive socket as udpm sizes its (LCM alone leaves the kernel's 208 KiB),
// keeps every message the socket delivered until it is read (LCM alone drops all past 30 waiting), and counts
// what the kernel drops on the socket: a burst into a buffer of the kernel's minimum is either received
// or counted as dropped, datagram for datagram (sent in bursts of 100: loopback's own backlog drops what a
// longer burst overflows, which no socket counts).
START_TEST(transport_lcm_socket_buffer_and_drops) {
  const char* url = getenv("HDRAC_TEST_LCM_URL");
  ck_assert_msg(url != nullptr, "HDRAC_TEST_LCM_URL not set");
  const int want = 1 << 20;
  auto u = open_transport(TransportKind::Udpm, url, 65536, 16, want, 0);
  auto l = open_transport(TransportKind::Lcm, url, 65536, 16, want, 0);
  u->listen("SIZED");
  l->listen("SIZED");
  ck_assert_int_ge(l->recv_buf_bytes(), want);
  ck_assert_int_eq(l->recv_buf_bytes(), u->recv_buf_bytes());
  ck_assert_int_eq(l->kernel_drops(), 0);

  UdpmEndpoint ep;
  std::string err;
  ck_assert(parse_udpm_url(url, ep, err));
  UdpmSender tx(ep);
  const std::vector<uint8_t> payload = bytes(1000, 5);
  const auto count = [](void* n, const LcmMessage&) { ++*static_cast<int64_t*>(n); };
  // 200 messages wait while nobody calls receive(): LCM alone would keep 30 of them.
  for (int i = 0; i < 200; ++i) {
    ck_assert(tx.publish("SIZED", payload.data(), int(payload.size())));
    if (i % 100 == 99) usleep(2000);
  }
  usleep(200000);
  int64_t waited = 0;
  for (int64_t end = mono_ns() + 2'000'000'000; mono_ns() < end && waited < 200;) l->receive(1 << 20, count, &waited);
  ck_assert_int_eq(waited, 200);
  ck_assert_int_eq(l->kernel_drops(), 0);

  auto tiny = open_transport(TransportKind::Lcm, std::string(url) + "&recv_buf_size=1", 65536, 16, want, 0);
  tiny->listen("BURST");
  ck_assert_int_gt(tiny->recv_buf_bytes(), 0);
  ck_assert_int_lt(tiny->recv_buf_bytes(), 16384);

  const int sent = 4000;
  for (int i = 0; i < sent; ++i) {
    ck_assert(tx.publish("BURST", payload.data(), int(payload.size())));
    if (i % 100 == 99) usleep(2000);  // within loopback's backlog (net.core.netdev_max_backlog, 1000), which counts per CPU, not per socket
  }
  int64_t got = 0;
  const int64_t end = mono_ns() + 3'000'000'000;
  while (mono_ns() < end && got + tiny->kernel_drops() < sent) {
    pollfd p{tiny->fd(), POLLIN, 0};
    poll(&p, 1, 10);
    tiny->receive(1 << 20, count, &got);
  }
  std::fprintf(stderr, "lcm transport, %d-byte buffer: %lld of %d received, %lld dropped by the kernel\n",
              tiny->recv_buf_bytes(), (long long)got, sent, (long long)tiny->kernel_drops());
  ck_assert_int_eq(got + tiny->kernel_drops(), sent);
}
END_TEST

static Suite* make(const char* name, std::initializer_list<const TTest*> tests) {
  Suite* s = hdrac_suite_create(name);
  TCase* tc = tcase_create("core");
  tcase_set_timeout(tc, 30);
  for (const TTest* t : tests) tcase_add_test(tc, t);
  suite_add_tcase(s, tc);
  return s;
}

int main() {
  make("cli", {cli_defaults_and_flags, cli_errors_are_one_line, cli_print_config_and_a_program_without_scenario});
  make("rate_loop", {rate_loop_keeps_absolute_deadlines, rate_loop_skips_missed_slots});
  make("rate_loop_sim", {rate_loop_sim_deadlines, rate_loop_sim_skips_missed_slots, rate_loop_sim_interrupted,
                         rate_loop_sim_shift_and_serve_until});
  make("phase_lock", {phase_lock_keeps_one_state_per_tick});
  make("queue", {queue_bounds_and_counts});
  make("codec", {codec_rejects_hostile_packets, codec_checks_string_lengths});
  make("udpm", {udpm_short_fragments_and_garbage, udpm_eviction_and_truncation, udpm_one_sender_interleaves,
                udpm_one_megabyte, udpm_feed_allocates_nothing, udpm_url});
  make("shutdown", {sigterm_interrupts_the_loop});
  make("bus", {bus_round_trip_prefix_and_bad_packets, bus_filter_received, bus_counts_the_kernels_drops});
  make("udpm_lcm", {udpm_matches_lcm, udpm_batched_reads});
  make("udpm_sender", {udpm_sender_framing, udpm_sender_sends_what_lcm_sends, udpm_sender_heard_by_lcm,
                       udpm_sender_allocates_nothing});
  make("memory", {memory_round_trip_filter_and_order, memory_counts_what_it_drops, memory_allocates_nothing});
  make("transport", {transport_udpm_and_lcm_interoperate, transport_udpm_filter_before_publishing,
                     transport_lcm_socket_buffer_and_drops});
  return hdrac_check_main();
}
