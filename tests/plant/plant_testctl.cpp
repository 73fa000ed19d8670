// plant_testctl: a trivial gravity-compensation controller for the plant's end-to-end tests, with
// scripted misbehaviour. It answers HDRAC_STATE with tau = RNEA(q, qd, -5 qd) (gravity compensation and
// damping) on HDRAC_COMMAND and checks what
// the plant does, exiting non-zero with a one-line reason on the first violated expectation.
//
//   --mode gravity        answer every state; --states N: stop after answering state N (a plant run with
//                         --duration N * period exits once it has the answer); --record FILE: write every
//                         HDRAC_STATE payload (u32 length + bytes, in arrival order) for a byte comparison
//   --mode silent-after   answer states below --at K, then none: expect --expect-resends R resends of state K
//                         (FLAG_RESEND) and then a FLAG_FAULT state
//   --mode drop-once      ignore the first copy of state K (--at), answer its resend: exactly one resend
//   --mode validate       lockstep: inject one bad command of each kind before answering; check the flag on
//                         the next state and that exactly the matching counter of HDRAC_PLANT_STATUS moved by 1
//                         (--limit-action clip|reject says what the plant does with over-limit torques)
//   --move 1              track a 1 Hz sine on joints 1 and 4 (computed torque) instead of holding still
//   --record-status FILE  the same for HDRAC_PLANT_STATUS payloads
//   --mode count          count states for --seconds S without answering; expect exactly --expect N
//   --period S            the plant's control period (default 0.003)
//   --rt 1                SCHED_FIFO (priority 70) and mlockall, as a real-time controller would run
//   --mode stale          real time: answer 1 s, keep silent 0.5 s, answer 0.7 s; check the brake engages
//                         within stale_periods + 2 states of the last answer, holds the arm still, and releases
//                         within 2 states (+ 2 ms of LCM latency) of the first new answer
#include <hdrac/channels.hpp>
#include <hdrac/runtime/bus.hpp>
#include <hdrac/runtime/cli.hpp>
#include <hdrac/runtime/clock.hpp>
#include <hdrac/runtime/joint_codec.hpp>
#include <hdrac/runtime/realtime.hpp>
#include <hdrac/plant_status_t.hpp>
#include <hdrac/robot/model.hpp>

#include "rt_bound.h"

#include <cmath>
#include <cstdarg>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <csignal>
#include <string>
#include <unistd.h>
#include <vector>

using namespace hdrac;
using common::mono_ns;
using S = joint_state_t;

namespace {
double g_period = 3e-3;  // --period: the plant's control period, s

[[noreturn]] void fail(const char* fmt, ...) __attribute__((format(printf, 1, 2)));
void fail(const char* fmt, ...) {
  va_list ap;
  va_start(ap, fmt);
  std::fprintf(stderr, "plant_testctl: FAIL: ");
  std::vfprintf(stderr, fmt, ap);
  std::fprintf(stderr, "\n");
  va_end(ap);
  std::exit(1);
}

// A failed timing bound: the FAIL line, the rt-bound line with the bound, the value (ms) and the
// CLOCK_MONOTONIC window it was measured over, and the run's summary (tests/support/rt_bound.h; this is its
// only failure: fail and fail_bound exit). tests/rt-evidence holds it to the bound plus the machine's stalls in the window.
[[noreturn]] void fail_bound(double bound_ms, double value_ms, int64_t t0_ns, int64_t t1_ns, const char* fmt, ...)
    __attribute__((format(printf, 5, 6)));
void fail_bound(double bound_ms, double value_ms, int64_t t0_ns, int64_t t1_ns, const char* fmt, ...) {
  char what[512];
  va_list ap;
  va_start(ap, fmt);
  std::vsnprintf(what, sizeof what, fmt, ap);
  va_end(ap);
  std::fprintf(stderr, "plant_testctl: FAIL: %s\n", what);
  hdrac_print_rt_bound(stderr, what, bound_ms, value_ms, t0_ns, t1_ns);
  hdrac_print_rt_checks(stderr, 1, 1);
  std::exit(1);
}

struct Client {
  common::Bus& bus;
  const robot::Model& model;
  std::string ch_cmd;
  common::MessageQueue states{256, 1024}, statuses{256, 1024};
  S st;
  plant_status_t ps, ps_prev;
  bool have_ps = false;
  joint_torque_t cmd;
  FILE* record = nullptr;
  FILE* record_status = nullptr;
  bool move = false;             // track a 1 Hz sine (0.3 rad on joints 1 and 4) instead of holding still
  robot::Vec6 q_start;
  bool have_start = false;
  Client(common::Bus& b, const robot::Model& m) : bus(b), model(m), ch_cmd(b.channel(hdrac::channels::kCommand)) {
    b.subscribe(hdrac::channels::kState, states);
    b.subscribe(hdrac::channels::kPlantStatus, statuses);
    common::prepare(st, 6);
    common::prepare(cmd, 6);
  }
  robot::Vec6 q() const { return Eigen::Map<const robot::Vec6>(st.position.data()); }
  robot::Vec6 qd() const { return Eigen::Map<const robot::Vec6>(st.velocity.data()); }
  void fill_answer() {
    // Gravity compensation with damping, as computed torque (qdd* = -5 qd): a plain -kd qd on the light
    // wrist links would be unstable under a 3 ms hold (kd T / I > 2).
    robot::Vec6 a = -5.0 * qd();
    if (!have_start) {
      q_start = q();
      have_start = true;
    }
    if (move) {  // computed torque on r(t) = q_start + 0.3 sin(2 pi t) e1,4 with Kp = 64, Kd = 16
      const double t = double(st.seq) * g_period, w = 2 * M_PI;
      robot::Vec6 r = q_start, rd = robot::Vec6::Zero(), rdd = robot::Vec6::Zero();
      for (int i : {0, 3}) {
        r[i] += 0.3 * std::sin(w * t);
        rd[i] = 0.3 * w * std::cos(w * t);
        rdd[i] = -0.3 * w * w * std::sin(w * t);
      }
      a = rdd + 64 * (r - q()) + 16 * (rd - qd());
    }
    const robot::Vec6 tau = robot::inverse_dynamics(model, q(), qd(), a, robot::Vec3(0, 0, -9.81));
    cmd.utime = st.utime;
    cmd.state_seq = st.seq;
    cmd.num_joints = 6;
    cmd.torque.resize(6);
    for (int i = 0; i < 6; ++i) cmd.torque[size_t(i)] = tau[i];
    cmd.flags = 0;
  }
  void answer() {
    fill_answer();
    bus.publish(ch_cmd, cmd);
  }
  // Next state (true) within `timeout_s`; plant statuses are absorbed on the way.
  bool next_state(double timeout_s) {
    const int64_t end = mono_ns() + int64_t(timeout_s * 1e9);
    for (;;) {
      common::Received rx;
      if (states.pop(rx)) {
        if (record) {
          const uint32_t n = uint32_t(rx.size);
          std::fwrite(&n, 4, 1, record);
          std::fwrite(rx.data, 1, n, record);
        }
        if (common::decode_joint_state(rx, 6, st) != common::DecodeResult::Ok) fail("undecodable HDRAC_STATE");
        return true;
      }
      if (mono_ns() >= end) return false;
      bus.handle_until(end);
      absorb_status();
    }
  }
  void absorb_status() {
    common::Received rx;
    while (statuses.pop(rx)) {
      if (record_status) {
        const uint32_t n = uint32_t(rx.size);
        std::fwrite(&n, 4, 1, record_status);
        std::fwrite(rx.data, 1, n, record_status);
      }
      if (have_ps) ps_prev = ps;
      if (common::decode_plant_status(rx, ps) != common::DecodeResult::Ok) fail("undecodable HDRAC_PLANT_STATUS");
      have_ps = true;
    }
  }
  // The status for state `seq` (it follows the state on the wire).
  bool status_for(int64_t seq, double timeout_s) {
    const int64_t end = mono_ns() + int64_t(timeout_s * 1e9);
    for (;;) {
      absorb_status();
      if (have_ps && ps.seq == seq) return true;
      if (mono_ns() >= end) return false;
      bus.handle_until(end);
    }
  }
};

void on_alarm(int) {
  const char msg[] = "plant_testctl: FAIL: watchdog: no end after 60 s\n";
  ssize_t r = write(2, msg, sizeof msg - 1);
  (void)r;
  _exit(1);
}

std::string arg(int argc, char** argv, const char* name, const char* def) {
  for (int i = 1; i + 1 < argc; ++i)
    if (!std::strcmp(argv[i], name)) return argv[i + 1];
  return def;
}

// ---- modes ---------------------------------------------------------------------------------------------------
int run_gravity(Client& c, int64_t n_states) {
  int64_t last = -1, resends = 0;
  while (c.next_state(3.0)) {
    if (c.st.flags & S::FLAG_FAULT) fail("plant fault at state %lld", (long long)c.st.seq);
    if (c.st.flags & S::FLAG_RESEND) ++resends;
    for (double v : c.st.position)
      if (!std::isfinite(v)) fail("non-finite position");
    if (c.st.seq != last + 1 && !(c.st.flags & S::FLAG_RESEND)) fail("seq jumped from %lld to %lld", (long long)last, (long long)c.st.seq);
    last = c.st.seq;
    if (c.st.utime != c.st.seq * std::llround(g_period * 1e6)) fail("lockstep utime %lld at seq %lld", (long long)c.st.utime, (long long)c.st.seq);
    c.answer();
    if (last >= n_states) break;
  }
  if (last != n_states) fail("got states up to %lld, wanted %lld", (long long)last, (long long)n_states);
  if (!c.status_for(n_states, 1.0)) fail("no plant status for the last state");
  std::printf("gravity: %lld states, %lld resends, final q2 %.6f qd_max %.3g\n", (long long)last + 1, (long long)resends,
              c.st.position[1], c.qd().cwiseAbs().maxCoeff());
  return 0;
}

int run_silent_after(Client& c, int64_t at, int expect_resends) {
  int copies = 0;
  bool fault = false;
  while (c.next_state(3.0)) {
    if (c.st.seq < at) {
      c.answer();
      continue;
    }
    if (c.st.seq != at) fail("state %lld after going silent at %lld", (long long)c.st.seq, (long long)at);
    if (c.st.flags & S::FLAG_FAULT) {
      fault = true;
      break;
    }
    ++copies;
    if (copies > 1 && !(c.st.flags & S::FLAG_RESEND)) fail("a repeated state %lld without FLAG_RESEND", (long long)at);
  }
  if (!fault) fail("no FLAG_FAULT state after %d copies of state %lld", copies, (long long)at);
  if (copies - 1 != expect_resends) fail("%d resends, expected %d", copies - 1, expect_resends);
  if (!c.status_for(at, 1.0) || c.ps.resends != expect_resends) fail("plant status resends %lld", (long long)c.ps.resends);
  std::printf("silent-after %lld: %d resends then FLAG_FAULT, status resends %lld\n", (long long)at, copies - 1, (long long)c.ps.resends);
  return 0;
}

int run_drop_once(Client& c, int64_t at, int64_t n_states) {
  bool dropped = false;
  int resends = 0;
  while (c.next_state(3.0)) {
    if (c.st.flags & S::FLAG_RESEND) {
      ++resends;
      if (c.st.seq != at) fail("resend of state %lld, not %lld", (long long)c.st.seq, (long long)at);
    }
    if (c.st.seq == at && !dropped) {
      dropped = true;
      continue;
    }
    c.answer();
    if (c.st.seq >= n_states) break;
  }
  if (c.st.seq != n_states) fail("ended at state %lld", (long long)c.st.seq);
  if (resends != 1) fail("%d resends, expected 1", resends);
  if (!c.status_for(n_states, 1.0) || c.ps.resends != 1) fail("status resends %lld", (long long)c.ps.resends);
  std::printf("drop-once %lld: 1 resend, run completed to state %lld\n", (long long)at, (long long)n_states);
  return 0;
}

int run_validate(Client& c, const std::string& action, const robot::Vec6& limits) {
  enum Kind { NumJoints, NaN, Inf, SeqFuture, SeqOld, Random, Fingerprint, Truncated, Utime, Implausible, OverLimit,
              Duplicate, kKinds };
  const char* names[kKinds] = {"num_joints", "nan", "inf", "seq_future", "seq_old", "random_bytes", "fingerprint",
                               "truncated", "utime", "implausible", "over_limit", "duplicate"};
  int kind = 0;
  int64_t inject_at = -1;
  int checked = 0;
  while (kind < kKinds && c.next_state(3.0)) {
    if (c.st.flags & S::FLAG_FAULT) fail("plant fault at %lld", (long long)c.st.seq);
    const int64_t k = c.st.seq;
    if (inject_at >= 0 && k == inject_at + 1) {
      // Check the state after the injection and its status.
      if (!c.status_for(k, 1.0)) fail("no status for state %lld", (long long)k);
      const plant_status_t& a = c.ps_prev;
      const plant_status_t& b = c.ps;
      if (a.seq != k - 1) fail("status of state %lld missing", (long long)(k - 1));
      struct D { const char* n; int64_t d; } d[] = {
          {"rejected_num_joints", b.rejected_num_joints - a.rejected_num_joints},
          {"rejected_non_finite", b.rejected_non_finite - a.rejected_non_finite},
          {"rejected_seq", b.rejected_seq - a.rejected_seq},
          {"rejected_undecodable", b.rejected_undecodable - a.rejected_undecodable},
          {"rejected_over_limit", b.rejected_over_limit - a.rejected_over_limit},
          {"rejected_utime", b.rejected_utime - a.rejected_utime},
          {"clipped", b.clipped - a.clipped},
          {"duplicates", b.duplicates - a.duplicates}};
      const char* want = nullptr;
      int32_t want_flag = S::FLAG_CMD_REJECTED;
      switch (kind) {
        case NumJoints: want = "rejected_num_joints"; break;
        case NaN: case Inf: want = "rejected_non_finite"; break;
        case SeqFuture: case SeqOld: want = "rejected_seq"; break;
        case Random: case Fingerprint: case Truncated: want = "rejected_undecodable"; break;
        case Utime: want = "rejected_utime"; break;
        case Implausible: want = "rejected_over_limit"; break;
        case OverLimit:
          want = action == "reject" ? "rejected_over_limit" : "clipped";
          want_flag = action == "reject" ? int32_t(S::FLAG_CMD_REJECTED) : int32_t(S::FLAG_TORQUE_CLIPPED);
          break;
        case Duplicate: want = "duplicates"; want_flag = 0; break;
      }
      for (auto& x : d) {
        const int64_t expect = std::strcmp(x.n, want) == 0 ? 1 : 0;
        if (x.d != expect) fail("%s: %s moved by %lld, expected %lld", names[kind], x.n, (long long)x.d, (long long)expect);
      }
      const int32_t flag_mask = S::FLAG_CMD_REJECTED | S::FLAG_TORQUE_CLIPPED;
      if ((c.st.flags & flag_mask) != want_flag) fail("%s: state flags %d, expected %d", names[kind], c.st.flags, want_flag);
      if (b.flags != c.st.flags) fail("status flags %d != state flags %d", b.flags, c.st.flags);
      if (b.rejected != b.rejected_undecodable + b.rejected_num_joints + b.rejected_non_finite + b.rejected_seq +
                            b.rejected_over_limit + b.rejected_utime)
        fail("rejected is not the sum of its reasons");
      if (kind == OverLimit && action == "clip") {
        if (std::abs(c.st.torque_applied[1] - limits[1]) > 1e-12 || std::abs(c.st.torque_applied[2] + limits[2]) > 1e-12)
          fail("over_limit: torque_applied %g %g, limits %g %g", c.st.torque_applied[1], c.st.torque_applied[2], limits[1], limits[2]);
      }
      for (int i = 0; i < 6; ++i)
        if (!std::isfinite(c.st.position[size_t(i)]) || !std::isfinite(c.st.torque_applied[size_t(i)])) fail("non-finite state");
      std::printf("validate %-12s -> %-20s +1, flags %d\n", names[kind], want, c.st.flags);
      ++checked;
      ++kind;
      inject_at = -1;
    }
    if (k >= 5 && inject_at < 0 && k % 3 == 0) {
      inject_at = k;
      c.fill_answer();
      joint_torque_t bad = c.cmd;
      std::vector<uint8_t> raw;
      auto send = [&](const joint_torque_t& m) { c.bus.publish(c.ch_cmd, m); };
      switch (kind) {
        case NumJoints: bad.num_joints = 5; bad.torque.resize(5); send(bad); break;
        case NaN: bad.torque[3] = NAN; send(bad); break;
        case Inf: bad.torque[0] = -INFINITY; send(bad); break;
        case SeqFuture: bad.state_seq = k + 1000; send(bad); break;
        case SeqOld: bad.state_seq = k - 1000; send(bad); break;
        case Random:
          raw.resize(80);
          for (size_t i = 0; i < raw.size(); ++i) raw[i] = uint8_t(i * 37 + 11);
          c.bus.publish_raw(c.ch_cmd, raw.data(), int(raw.size()));
          break;
        case Fingerprint: c.bus.publish(c.ch_cmd, c.st); break;  // a joint_state_t on the command channel
        case Truncated:
          raw.resize(size_t(bad.getEncodedSize()));
          bad.encode(raw.data(), 0, int(raw.size()));
          c.bus.publish_raw(c.ch_cmd, raw.data(), 50);
          break;
        case Utime: bad.utime += 5'000'000; send(bad); break;  // 5 s from the state's utime
        case Implausible: bad.torque[4] = 1e308; send(bad); break;  // rejected even when clipping
        case OverLimit:
          bad.torque[1] = 3 * limits[1];
          bad.torque[2] = -3 * limits[2];
          send(bad);
          if (action == "clip") continue;  // applied clipped: that is the answer
          break;
        case Duplicate: {
          // A valid answer to the previous (already answered) state, then the real answer.
          joint_torque_t dup = c.cmd;
          dup.state_seq = k - 1;
          send(dup);
          break;
        }
      }
      // Give the bad packet a head start so it is validated before the good one arrives.
      const timespec ts = common::to_timespec(2'000'000);
      nanosleep(&ts, nullptr);
    }
    c.answer();
  }
  if (checked != kKinds) fail("checked %d of %d kinds", checked, int(kKinds));
  std::printf("validate (%s): all %d kinds counted and flagged\n", action.c_str(), checked);
  return 0;
}

int run_stale(Client& c, int stale_periods) {
  const double T1 = 1.0, T2 = 0.5, T3 = 0.7;
  const int64_t t0 = mono_ns();
  int64_t last_answered = -1, silent_since = 0, first_brake = -1, brake_wall = 0, resume_seq = -1, release = -1;
  int64_t t_resume = 0;  // CLOCK_MONOTONIC ns of the first answer after the silence
  int64_t spurious = 0, spurious_events = 0, states = 0, answered_phase1 = 0, answered = 0;
  bool was_braking = true;
  double qd_end_silence = 1e9, qd_at_silence = 0;
  // The silence begins after T1 of wall time, at a state where the --move sine (simulated time, seq x period)
  // is near its fastest, so that the arm is moving however many periods the host let the plant keep (one run
  // that kept a quarter of them stopped the commands near the sine's turn, at 0.12 rad/s); at T1 + 3 s at the
  // latest. The later phases count from it.
  double t_silence = -1;
  while (c.next_state(1.0)) {
    ++states;
    const double wall = double(mono_ns() - t0) * 1e-9;
    if (t_silence < 0 && wall >= T1 &&
        (!c.move || std::abs(std::cos(2 * M_PI * double(c.st.seq) * g_period)) >= 0.9 || wall >= T1 + 3.0))
      t_silence = wall;
    const double t = t_silence < 0 ? std::min(wall, T1 * (1 - 1e-12)) : T1 + (wall - t_silence);
    const bool braking = c.st.flags & S::FLAG_BRAKING;
    // Braking while answering (a latency spike beyond stale_periods on a loaded machine) is spurious; the
    // start (before the first answers land) and the brake release after the silence are not.
    const bool answering = (t < T1 && answered_phase1 > 20) || (t >= T1 + T2 && release >= 0);
    if (answering && braking) {
      ++spurious;
      if (!was_braking) ++spurious_events;
    }
    was_braking = braking;
    if (t < T1) {
      c.answer();
      last_answered = c.st.seq;
      ++answered_phase1;
      ++answered;
      silent_since = mono_ns();
    } else if (t < T1 + T2) {
      if (first_brake < 0) qd_at_silence = std::max(qd_at_silence, c.qd().cwiseAbs().maxCoeff());
      if (braking && first_brake < 0) {
        first_brake = c.st.seq;
        brake_wall = mono_ns() - silent_since;
      }
      qd_end_silence = c.qd().cwiseAbs().maxCoeff();
    } else if (t < T1 + T2 + T3) {
      if (resume_seq < 0) {
        resume_seq = c.st.seq;
        t_resume = mono_ns();
      }
      if (!braking && release < 0 && resume_seq >= 0 && c.st.seq > resume_seq) release = c.st.seq;
      c.answer();
      ++answered;
    } else {
      break;
    }
  }
  c.status_for(c.st.seq, 0.5);
  const double period = g_period;
  std::printf("stale: %lld states; last answer to state %lld, first braking state %lld (%lld states later, %.1f ms "
              "after the last answer); max |qd| before the brake %.3f rad/s, at the end of the silence %.2e rad/s; answers resumed at state %lld, "
              "brake released at state %lld; spurious braking states while answering %lld (%lld episodes); plant stale_events %lld, "
              "overruns %lld, max lateness %.2f ms, max step %.1f us\n",
              (long long)states, (long long)last_answered, (long long)first_brake, (long long)(first_brake - last_answered),
              brake_wall * 1e-6, qd_at_silence, qd_end_silence, (long long)resume_seq, (long long)release, (long long)spurious, (long long)spurious_events,
              (long long)c.ps.stale_events, (long long)c.ps.overruns, c.ps.max_lateness_ns * 1e-6, c.ps.max_step_ns * 1e-3);
  const int64_t t_end = mono_ns();
  // The first second only sets the arm moving (checked below, |qd| >= 0.3): how many of its periods the plant
  // published is the host's punctuality (hdrac bench, jitter), so only a run too short to mean anything fails.
  if (answered_phase1 < 100) fail("only %lld states answered in the first second (at least 100)", (long long)answered_phase1);
  if (first_brake < 0) fail("the plant never braked");
  if (first_brake - last_answered > stale_periods + 2)
    fail("braking began %lld states after the last answer (stale_periods %d)", (long long)(first_brake - last_answered), stale_periods);
  const int64_t brake_bound_ns = int64_t((stale_periods + 2) * period * 1e9) + 30'000'000;
  if (brake_wall > brake_bound_ns)
    fail_bound(brake_bound_ns * 1e-6, brake_wall * 1e-6, silent_since, silent_since + brake_wall,
               "braking began %.1f ms after the last answer (<= stale_periods + 2 periods + 30 ms)", brake_wall * 1e-6);
  if (qd_end_silence > 1e-3) fail("the brake left |qd| = %g rad/s", qd_end_silence);
  if (c.move && qd_at_silence < 0.3) fail("the arm was not moving when the commands stopped (|qd| %g)", qd_at_silence);
  // Release: the first fresh command acts at the plant's next tick; allow LCM's latency on top (2 ms).
  const int64_t release_bound = 2 + int64_t(std::ceil(2e-3 / period));
  if (release < 0 || release - resume_seq > release_bound)
    fail_bound(double(release_bound) * period * 1e3, double(release < 0 ? states : release - resume_seq) * period * 1e3, t_resume,
               t_end, "brake released at %lld, answers resumed at %lld (<= %lld states)", (long long)release,
               (long long)resume_seq, (long long)release_bound);
  // spurious braking: the plant went stale_periods without a fresh command while we answered (a stall)
  if (spurious > answered / 10)
    fail_bound(double(answered / 10 + stale_periods) * period * 1e3, double(spurious + stale_periods) * period * 1e3, t0, t_end,
               "%lld spurious braking states of %lld answered (<= 10 %%)", (long long)spurious, (long long)answered);
  // One stale event for the silence, plus one per spurious episode (the count may lag the last state by one).
  if (c.ps.stale_events < 1 || c.ps.stale_events > 2 + spurious_events)
    fail("stale_events %lld (spurious episodes %lld)", (long long)c.ps.stale_events, (long long)spurious_events);
  return 0;
}
// Counts HDRAC_STATE packets for `seconds` without answering; expects exactly `expect` (e.g. 0 on another prefix).
int run_count(Client& c, double seconds, int64_t expect) {
  int64_t n = 0;
  const int64_t end = mono_ns() + int64_t(seconds * 1e9);
  while (mono_ns() < end)
    if (c.next_state(double(end - mono_ns()) * 1e-9)) ++n;
  if (n != expect) fail("heard %lld states, expected %lld", (long long)n, (long long)expect);
  std::printf("count: %lld states in %.1f s, as expected\n", (long long)n, seconds);
  return 0;
}
}  // namespace

int main(int argc, char** argv) {
  const std::string url = arg(argc, argv, "--lcm-url", common::kDefaultLcmUrl);
  const std::string prefix = arg(argc, argv, "--channel-prefix", "");
  const std::string mode = arg(argc, argv, "--mode", "gravity");
  const std::string urdf = arg(argc, argv, "--urdf", HDRAC_DEFAULT_URDF);
  const std::string record = arg(argc, argv, "--record", "");
  const int64_t n_states = std::atoll(arg(argc, argv, "--states", "333").c_str());
  const int64_t at = std::atoll(arg(argc, argv, "--at", "10").c_str());
  const int expect_resends = std::atoi(arg(argc, argv, "--expect-resends", "3").c_str());
  const std::string action = arg(argc, argv, "--limit-action", "clip");
  const int stale = std::atoi(arg(argc, argv, "--stale-periods", "3").c_str());
  g_period = std::atof(arg(argc, argv, "--period", "0.003").c_str());
  const double count_seconds = std::atof(arg(argc, argv, "--seconds", "1").c_str());
  const int64_t expect_count = std::atoll(arg(argc, argv, "--expect", "0").c_str());
  std::signal(SIGALRM, on_alarm);
  alarm(60);  // no mode takes more than a few seconds: a hang fails loudly instead of timing ctest out
  const robot::Model model = robot::Model::load(urdf);
  if (arg(argc, argv, "--rt", "0") == std::string("1")) common::setup_realtime("plant_testctl", 70);
  common::Bus bus(url, prefix);
  Client c(bus, model);
  c.move = arg(argc, argv, "--move", "0") == std::string("1");
  const std::string record_status = arg(argc, argv, "--record-status", "");
  if (!record_status.empty() && !(c.record_status = std::fopen(record_status.c_str(), "wb"))) fail("cannot write %s", record_status.c_str());
  if (!record.empty()) {
    c.record = std::fopen(record.c_str(), "wb");
    if (!c.record) fail("cannot write %s", record.c_str());
  }
  int rc = 1;
  if (mode == "gravity") rc = run_gravity(c, n_states);
  else if (mode == "silent-after") rc = run_silent_after(c, at, expect_resends);
  else if (mode == "drop-once") rc = run_drop_once(c, at, n_states);
  else if (mode == "validate") rc = run_validate(c, action, model.effort_limits());
  else if (mode == "stale") rc = run_stale(c, stale);
  else if (mode == "count") rc = run_count(c, count_seconds, expect_count);
  else fail("unknown mode %s", mode.c_str());
  if (c.record) std::fclose(c.record);
  if (c.record_status) std::fclose(c.record_status);
  return rc;
}
