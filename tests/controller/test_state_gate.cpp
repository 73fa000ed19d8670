// Check suite of the controller's StateGate (controller/daemon/state_gate.hpp): each admission rule, the
// resync after a stall and the watchdog, reason by reason, on real encoded packets and a clock passed in
// (no sleeping, no bus). Each test asserts the verdict and the counter of its reason.
#include <cmath>
#include <cstdint>
#include <vector>

#include "check_main.h"  // (check.h) after the standard headers: it defines a macro named fail

#include "alloc_count.h"
#include "hdrac/runtime/joint_codec.hpp"
#include "state_gate.hpp"

using namespace hdrac;
using controller::GateConfig;
using controller::GateCounters;
using controller::StateGate;
using controller::Verdict;

namespace {

constexpr int64_t P = 3'000'000;       // the period, ns
constexpr int64_t T0 = 5'000'000'000;  // an arbitrary monotonic origin, ns

GateConfig config(bool lockstep, int64_t period_ns = P, int watchdog_periods = 3) {
  GateConfig c;
  c.num_joints = 6;
  c.period_ns = period_ns;
  c.watchdog_periods = watchdog_periods;
  c.lockstep = lockstep;
  return c;
}

// A plausible state: utime one period (in us) per seq step, as a plant publishes.
joint_state_t state(int64_t seq, int32_t flags = 0, int n = 6) {
  joint_state_t m;
  common::prepare(m, n);
  m.seq = seq;
  m.utime = seq * (P / 1000);
  for (int i = 0; i < n; ++i) {
    m.position[size_t(i)] = 0.1 * i;
    m.velocity[size_t(i)] = -0.2;
    m.torque_applied[size_t(i)] = 3.0;
  }
  m.flags = flags;
  return m;
}

struct Packet {
  std::vector<uint8_t> bytes;
  int64_t recv_ns = 0;
  common::Received rx() const { return common::Received{bytes.data(), int(bytes.size()), recv_ns, 0}; }
};

template <class T>
Packet encode(const T& m, int64_t recv_ns) {
  Packet p;
  p.bytes.resize(size_t(m.getEncodedSize()));
  m.encode(p.bytes.data(), 0, int(p.bytes.size()));
  p.recv_ns = recv_ns;
  return p;
}

// A state packet arriving at `t` and judged at once.
Verdict offer(StateGate& g, const joint_state_t& m, int64_t t) { return g.admit_state(encode(m, t).rx(), t); }

// Admits and answers a state (the lockstep path), asserting that it was used.
void use(StateGate& g, int64_t seq, int64_t t, int32_t flags = 0) {
  ck_assert(offer(g, state(seq, flags), t) == Verdict::Use);
  int64_t recv = -1;
  const joint_state_t* st = g.take(&recv);
  ck_assert_ptr_nonnull(st);
  ck_assert_int_eq(st->seq, seq);
  ck_assert_int_eq(recv, t);
}

cartesian_target_t target(double x, double y, double z, double qw, double qx = 0, double qy = 0, double qz = 0) {
  cartesian_target_t t{};
  t.position[0] = x;
  t.position[1] = y;
  t.position[2] = z;
  t.orientation[0] = qw;
  t.orientation[1] = qx;
  t.orientation[2] = qy;
  t.orientation[3] = qz;
  return t;
}

}  // namespace

START_TEST(states_in_order_are_used) {
  StateGate g(config(true));
  for (int64_t k = 0; k < 5; ++k) use(g, k, T0 + k * P);
  const GateCounters& c = g.counters();
  ck_assert_int_eq(c.states, 5);
  ck_assert_int_eq(c.used, 5);
  ck_assert_int_eq(c.rejected(), 0);
  ck_assert(g.take() == nullptr);  // nothing held after a take
  ck_assert_int_eq(g.last_seq(), 4);
  ck_assert_int_eq(g.last_utime(), 4 * 3000);
}
END_TEST

START_TEST(undecodable) {
  StateGate g(config(true));
  const Packet good = encode(state(1), T0);
  Packet truncated = good, fingerprint = good, trailing = good;
  truncated.bytes.resize(good.bytes.size() - 9);
  fingerprint.bytes[5] ^= 0x21;
  trailing.bytes.push_back(0);
  ck_assert(g.admit_state(truncated.rx(), T0) == Verdict::Undecodable);
  ck_assert(g.admit_state(fingerprint.rx(), T0) == Verdict::Undecodable);
  ck_assert(g.admit_state(trailing.rx(), T0) == Verdict::Undecodable);
  ck_assert(g.admit_state(encode(target(0.1, 0.2, 0.3, 1), T0).rx(), T0) == Verdict::Undecodable);  // another type
  ck_assert_int_eq(g.counters().undecodable, 4);
  ck_assert_int_eq(g.counters().rejected(), 4);
  ck_assert(!g.has_newest());
  ck_assert(g.admit_state(good.rx(), T0) == Verdict::Use);
}
END_TEST

START_TEST(num_joints) {
  StateGate g(config(true));
  ck_assert(offer(g, state(1, 0, 5), T0) == Verdict::NumJoints);
  ck_assert(offer(g, state(1, 0, 7), T0) == Verdict::NumJoints);
  Packet huge = encode(state(1), T0);  // num_joints 2^31 - 1 over a 6-joint payload: refused before decoding
  huge.bytes[24] = 0x7f;
  huge.bytes[25] = huge.bytes[26] = huge.bytes[27] = 0xff;
  ck_assert(g.admit_state(huge.rx(), T0) == Verdict::NumJoints);
  joint_state_t inconsistent = state(1);  // decoded elsewhere: num_joints says 6, an array holds 5
  inconsistent.velocity.resize(5);
  ck_assert(g.admit_state(inconsistent, T0, T0) == Verdict::NumJoints);
  ck_assert_int_eq(g.counters().num_joints, 4);
  ck_assert_int_eq(g.counters().rejected(), 4);
}
END_TEST

START_TEST(non_finite) {
  StateGate g(config(true));
  joint_state_t a = state(1), b = state(1), c = state(1);
  a.position[2] = NAN;
  b.velocity[0] = INFINITY;
  c.torque_applied[5] = -INFINITY;
  c.seq = -7;  // the content is judged before the seq
  ck_assert(offer(g, a, T0) == Verdict::NonFinite);
  ck_assert(offer(g, b, T0) == Verdict::NonFinite);
  ck_assert(offer(g, c, T0) == Verdict::NonFinite);
  ck_assert_int_eq(g.counters().non_finite, 3);
  ck_assert_int_eq(g.counters().rejected(), 3);
}
END_TEST

START_TEST(out_of_range) {
  StateGate g(config(true));
  joint_state_t q = state(1), qd = state(1), tau = state(1), edge = state(1);
  q.position[0] = 100.5;  // rad
  qd.velocity[3] = -1e308;
  tau.torque_applied[1] = 2e7;  // N m
  ck_assert(offer(g, q, T0) == Verdict::OutOfRange);
  ck_assert(offer(g, qd, T0) == Verdict::OutOfRange);
  ck_assert(offer(g, tau, T0) == Verdict::OutOfRange);
  edge.position[0] = controller::kMaxJointAngle;  // the bounds themselves are admitted
  edge.velocity[0] = -controller::kMaxJointRate;
  edge.torque_applied[0] = controller::kMaxAppliedTorque;
  ck_assert(offer(g, edge, T0) == Verdict::Use);
  ck_assert_int_eq(g.counters().out_of_range, 3);
  ck_assert_int_eq(g.counters().rejected(), 3);
}
END_TEST

START_TEST(seq_order) {
  StateGate g(config(true));
  ck_assert(offer(g, state(-1), T0) == Verdict::BadSeq);  // negative, even as the first state
  use(g, 10, T0);
  ck_assert(offer(g, state(9), T0 + P) == Verdict::BadSeq);
  ck_assert(offer(g, state(2), T0 + P) == Verdict::BadSeq);
  ck_assert(offer(g, state(-5), T0 + P) == Verdict::BadSeq);
  ck_assert_int_eq(g.counters().bad_seq, 4);
  use(g, 11, T0 + P);
  ck_assert_int_eq(g.counters().rejected(), 4);
  ck_assert_int_eq(g.counters().used, 2);
}
END_TEST

START_TEST(duplicate) {
  StateGate g(config(true));
  use(g, 10, T0);
  ck_assert(offer(g, state(10), T0 + 1000) == Verdict::Duplicate);  // same seq, no FLAG_RESEND
  ck_assert_int_eq(g.counters().duplicate, 1);
  ck_assert_int_eq(g.counters().rejected(), 1);
  ck_assert(!g.has_newest());
}
END_TEST

// FLAG_RESEND with the seq answered: lockstep answers it again (the plant waits for that answer); in real
// time it has been answered already and is ignored, without counting it as bad.
START_TEST(lockstep_resend) {
  StateGate ls(config(true));
  use(ls, 10, T0);
  use(ls, 10, T0 + 20'000'000, joint_state_t::FLAG_RESEND);
  ck_assert_int_eq(ls.counters().used, 2);
  ck_assert_int_eq(ls.counters().rejected(), 0);
  ck_assert(offer(ls, state(9, joint_state_t::FLAG_RESEND), T0 + 40'000'000) == Verdict::BadSeq);  // not the last

  StateGate rt(config(false));
  use(rt, 10, T0);
  rt.begin_period(T0 + P, 0);
  ck_assert(offer(rt, state(10, joint_state_t::FLAG_RESEND), T0 + P) == Verdict::Repeat);
  ck_assert(rt.take() == nullptr);
  ck_assert_int_eq(rt.counters().repeats, 1);
  ck_assert_int_eq(rt.counters().rejected(), 0);
}
END_TEST

START_TEST(restart_at_seq_0) {
  StateGate g(config(true));
  use(g, 500, T0);
  use(g, 0, T0 + P);  // a restarted plant (its utime restarts too)
  ck_assert_int_eq(g.last_utime(), 0);
  use(g, 1, T0 + 2 * P);
  ck_assert(offer(g, state(1), T0 + 3 * P) == Verdict::Duplicate);  // the order rules go on from the restart
  use(g, 0, T0 + 3 * P);  // seq 0 again is another restart: LCM cannot tell a spoofed one
  ck_assert_int_eq(g.counters().used, 4);
  ck_assert_int_eq(g.counters().duplicate, 1);
  ck_assert_int_eq(g.counters().rejected(), 1);
}
END_TEST

// Real time: a plant restarted after the old one went silent, whose seq 0 the controller never used (the
// controller's loop stalled as the new plant started, and its resync discarded the first states), restarts
// the sequence with its next state: a lower seq with a newer utime after a silence beyond the watchdog.
// Within the watchdog interval, or with an old utime, a lower seq stays a BadSeq.
START_TEST(restart_after_lost_first_state) {
  StateGate g(config(false));  // watchdog 3 periods
  use(g, 1466, T0);            // the old plant's last state, utime 1466 periods
  const int64_t back = T0 + 500 * P;  // the new plant's first state comes 1.5 s later
  g.begin_period(back, 3);            // the controller's loop skipped 3 slots as it came: a resync
  joint_state_t s0 = state(0);
  s0.utime = (1466 + 500) * (P / 1000);
  ck_assert(offer(g, s0, back) == Verdict::Resyncing);
  g.begin_period(back + 3 * P, 0);
  ck_assert(!g.resyncing());
  joint_state_t s3 = state(3);
  s3.utime = s0.utime + 3 * (P / 1000);
  ck_assert(offer(g, s3, back + 3 * P) == Verdict::Use);
  ck_assert_int_eq(g.take()->seq, 3);
  ck_assert_int_eq(g.counters().restarts, 1);
  joint_state_t s4 = state(4);
  s4.utime = s3.utime + P / 1000;
  use(g, 4, back + 4 * P);  // (state(4)'s own utime is old, but the order rules now run from seq 3)
  ck_assert_int_eq(g.counters().restarts, 1);
  // No silence: a lower seq with a newer utime is out of order, not a restart.
  StateGate h(config(false));
  use(h, 100, T0);
  joint_state_t low = state(50);
  low.utime = 101 * (P / 1000);
  ck_assert(offer(h, low, T0 + P) == Verdict::BadSeq);
  // Silence, but an old utime (a replayed state): BadSeq.
  joint_state_t old = state(50);
  ck_assert(offer(h, old, T0 + 100 * P) == Verdict::BadSeq);
  // Silence and a newer utime: the restart, which also replaces an old-sequence state held this period.
  h.begin_period(T0 + 100 * P, 0);
  joint_state_t late = state(101);
  ck_assert(offer(h, late, T0 + 100 * P) == Verdict::Use);
  ck_assert(offer(h, low, T0 + 100 * P) == Verdict::Use);
  ck_assert_int_eq(h.take()->seq, 50);
  ck_assert_int_eq(h.counters().restarts, 1);
  ck_assert_int_eq(h.counters().superseded, 1);
  // Lockstep restarts only at seq 0 (its plant resends an unanswered state, seq 0 included).
  StateGate k(config(true));
  use(k, 100, T0);
  ck_assert(offer(k, low, T0 + 100 * P) == Verdict::BadSeq);
  ck_assert_int_eq(k.counters().restarts, 0);
}
END_TEST

// A seq may exceed the last used by the periods elapsed since it arrived plus kSeqSlack (1000).
START_TEST(too_far_ahead) {
  StateGate g(config(true));
  use(g, 10, T0);
  const int64_t now = T0 + P / 2;  // half a period later: at most 10 + 0.5 + 1000
  joint_state_t far = state(1011);
  far.utime = 11 * 3000;  // a plausible utime: only the seq is wrong
  ck_assert(offer(g, far, now) == Verdict::BadSeq);
  ck_assert_int_eq(g.counters().bad_seq, 1);
  joint_state_t edge = state(1010);
  edge.utime = 11 * 3000;
  ck_assert(offer(g, edge, now) == Verdict::Use);
  // 2000 periods later, 1011 is within reach.
  StateGate h(config(true));
  use(h, 10, T0);
  ck_assert(offer(h, far, T0 + 2000 * P) == Verdict::Use);
  ck_assert_int_eq(h.counters().rejected(), 0);
}
END_TEST

// A utime may exceed the last used by one period per seq step plus the time elapsed plus kFutureSlackUs (10 s).
START_TEST(future_utime) {
  StateGate g(config(true));
  use(g, 10, T0);  // utime 30 000 us
  const int64_t now = T0 + 1'000'000;  // 1 ms later
  joint_state_t next = state(11);
  next.utime = 30000 + 3000 + 1000 + 10'000'000 + 1;
  ck_assert(offer(g, next, now) == Verdict::BadUtime);
  joint_state_t far_future = state(11);
  far_future.utime = 30000 + 1'000'000'000'000LL;  // 11.6 days ahead
  ck_assert(offer(g, far_future, now) == Verdict::BadUtime);
  ck_assert_int_eq(g.counters().bad_utime, 2);
  ck_assert_int_eq(g.counters().rejected(), 2);
  next.utime -= 1;  // exactly at the bound
  ck_assert(offer(g, next, now) == Verdict::Use);
  // Ten seq steps allow ten periods more (lockstep's simulation time outruns the wall).
  StateGate h(config(true));
  use(h, 10, T0);
  joint_state_t ten = state(20);
  ten.utime = 30000 + 10 * 3000 + 1000 + 10'000'000;
  ck_assert(offer(h, ten, now) == Verdict::Use);
}
END_TEST

// Real time: several states in one period; the newest is used, the others are accounted for.
START_TEST(newest_per_period) {
  StateGate g(config(false));
  use(g, 4, T0);
  g.begin_period(T0 + P, 0);
  ck_assert(offer(g, state(5), T0 + P - 900'000) == Verdict::Use);
  ck_assert(offer(g, state(7), T0 + P - 600'000) == Verdict::Use);  // 5 is superseded
  ck_assert(offer(g, state(6), T0 + P - 300'000) == Verdict::BadSeq);
  ck_assert(offer(g, state(7), T0 + P - 200'000) == Verdict::Duplicate);
  ck_assert_int_eq(g.counters().superseded, 1);
  int64_t recv = 0;
  const joint_state_t* st = g.take(&recv);
  ck_assert_ptr_nonnull(st);
  ck_assert_int_eq(st->seq, 7);
  ck_assert_int_eq(recv, T0 + P - 600'000);
  ck_assert(g.take() == nullptr);
  const GateCounters& c = g.counters();
  ck_assert_int_eq(c.used, 2);
  ck_assert_int_eq(c.bad_seq, 1);
  ck_assert_int_eq(c.duplicate, 1);
  ck_assert_int_eq(c.rejected(), 2);
  // A restart (seq 0) within a period replaces the period's newest.
  g.begin_period(T0 + 2 * P, 0);
  ck_assert(offer(g, state(8), T0 + 2 * P - 500'000) == Verdict::Use);
  ck_assert(offer(g, state(0), T0 + 2 * P - 400'000) == Verdict::Use);
  ck_assert_int_eq(g.take()->seq, 0);
  ck_assert_int_eq(g.counters().superseded, 2);
}
END_TEST

// After a stall longer than the watchdog, one watchdog interval of states is discarded (still judged, so
// that every bad one is counted), then control resumes on the newest.
START_TEST(resync_after_stall) {
  StateGate g(config(false));  // watchdog 3 periods
  use(g, 1, T0);
  g.begin_period(T0 + P, 2);  // two slots skipped: no resync
  ck_assert(!g.resyncing());
  use(g, 2, T0 + P);
  const int64_t woke = T0 + 400 * P;
  g.begin_period(woke, 397);  // a 1.2 s stall
  ck_assert(g.resyncing());
  ck_assert(offer(g, state(3), woke) == Verdict::Resyncing);  // the backlog
  joint_state_t bad = state(4);
  bad.position[0] = NAN;
  ck_assert(offer(g, bad, woke) == Verdict::NonFinite);
  ck_assert(offer(g, state(1), woke) == Verdict::BadSeq);
  ck_assert(g.take() == nullptr);
  g.begin_period(woke + 2 * P, 0);
  ck_assert(g.resyncing());
  ck_assert(offer(g, state(401), woke + 2 * P) == Verdict::Resyncing);
  g.begin_period(woke + 3 * P, 0);  // one watchdog interval after the wake-up
  ck_assert(!g.resyncing());
  ck_assert(offer(g, state(402), woke + 3 * P) == Verdict::Use);
  ck_assert(offer(g, state(403), woke + 3 * P) == Verdict::Use);
  ck_assert_int_eq(g.take()->seq, 403);
  const GateCounters& c = g.counters();
  ck_assert_int_eq(c.resyncing, 2);
  ck_assert_int_eq(c.non_finite, 1);
  ck_assert_int_eq(c.bad_seq, 1);
  ck_assert_int_eq(c.superseded, 1);
  ck_assert_int_eq(c.used, 3);
  // The stall threshold is the watchdog: a skip of exactly watchdog_periods slots resyncs.
  g.begin_period(woke + 10 * P, 3);
  ck_assert(g.resyncing());
}
END_TEST

// Real time: no state used for more than watchdog_periods periods -> a stale fault every period until a
// state is used again; one stale event per silence.
START_TEST(stale_after_n_periods) {
  StateGate g(config(false));
  ck_assert(!g.stale_due(T0 + 1000 * P));  // no state yet: nothing to be stale
  use(g, 1, T0);
  ck_assert(!g.stale_due(T0 + 3 * P));
  ck_assert(!g.stale());
  ck_assert(g.stale_due(T0 + 3 * P + 1));
  ck_assert(g.stale());
  ck_assert(g.stale_due(T0 + 4 * P));
  ck_assert(g.stale_due(T0 + 5 * P));
  ck_assert_int_eq(g.counters().stale_events, 1);
  g.begin_period(T0 + 6 * P, 0);
  use(g, 2, T0 + 6 * P);  // a fresh state ends the fault
  ck_assert(!g.stale());
  ck_assert(!g.stale_due(T0 + 9 * P));
  ck_assert(g.stale_due(T0 + 10 * P));
  ck_assert_int_eq(g.counters().stale_events, 2);
  StateGate five(config(false, P, 5));  // watchdog_periods is the scenario's
  use(five, 1, T0);
  ck_assert(!five.stale_due(T0 + 5 * P));
  ck_assert(five.stale_due(T0 + 5 * P + 1));
}
END_TEST

// Lockstep: the plant waits for the controller, so silence means it is gone; the bound is
// max(watchdog_periods periods, 100 ms) of wall time, and the fault is reported once per such interval.
START_TEST(lockstep_silence) {
  StateGate g(config(true));  // 3 x 3 ms < 100 ms
  ck_assert_int_eq(g.silence_ns(), 100'000'000);
  ck_assert(g.watchdog_deadline_ns() == INT64_MAX);  // no state yet: wait for one as long as it takes
  ck_assert(!g.stale_due(T0 + 10'000'000'000));
  use(g, 1, T0);
  ck_assert_int_eq(g.watchdog_deadline_ns(), T0 + 100'000'000);
  ck_assert(!g.stale_due(T0 + 4 * P));  // the real-time bound would have fired here
  ck_assert(!g.stale_due(T0 + 100'000'000));
  ck_assert(g.stale_due(T0 + 100'000'001));
  ck_assert_int_eq(g.watchdog_deadline_ns(), T0 + 200'000'001);
  ck_assert(!g.stale_due(T0 + 150'000'000));  // not again before another interval
  ck_assert(g.stale_due(T0 + 200'000'002));
  ck_assert_int_eq(g.counters().stale_events, 1);
  use(g, 2, T0 + 300'000'000);
  ck_assert(!g.stale());
  ck_assert_int_eq(g.watchdog_deadline_ns(), T0 + 400'000'000);
  StateGate slow(config(true, 50'000'000, 3));  // 3 x 50 ms > 100 ms: the periods decide
  ck_assert_int_eq(slow.silence_ns(), 150'000'000);
  use(slow, 1, T0);
  ck_assert(!slow.stale_due(T0 + 150'000'000));
  ck_assert(slow.stale_due(T0 + 150'000'001));
}
END_TEST

START_TEST(targets) {
  StateGate g(config(false));
  cartesian_target_t out{};
  auto admit = [&](const cartesian_target_t& t) { return g.admit_target(encode(t, T0).rx(), out); };
  const double h = std::sqrt(0.5);
  ck_assert(admit(target(0.3, -0.2, 0.5, h, 0, h, 0)) == Verdict::Use);
  ck_assert(out.position[1] == -0.2 && out.orientation[2] == h);
  ck_assert(admit(target(0.3, 0, 0.5, 0.5)) == Verdict::BadQuaternion);
  ck_assert(admit(target(0.3, 0, 0.5, 0, 0, 0, 0)) == Verdict::BadQuaternion);
  ck_assert(admit(target(0.3, 0, 0.5, 1 + 2e-6)) == Verdict::BadQuaternion);
  ck_assert(admit(target(0.3, 0, 0.5, 1 + 5e-7)) == Verdict::Use);  // within 1e-6: normalised by the node
  ck_assert(admit(target(NAN, 0, 0.5, 1)) == Verdict::NonFinite);
  ck_assert(admit(target(0.3, 0, 0.5, 1, INFINITY)) == Verdict::NonFinite);
  ck_assert(admit(target(60, 0, 80.1, 1)) == Verdict::OutOfRange);  // 100.06 m from the base
  Packet cut = encode(target(0.3, 0, 0.5, 1), T0);
  cut.bytes.pop_back();
  ck_assert(g.admit_target(cut.rx(), out) == Verdict::Undecodable);
  const GateCounters& c = g.counters();
  ck_assert_int_eq(c.targets, 9);
  ck_assert_int_eq(c.targets_used, 2);
  ck_assert_int_eq(c.bad_quaternion, 3);
  ck_assert_int_eq(c.non_finite, 2);
  ck_assert_int_eq(c.out_of_range, 1);
  ck_assert_int_eq(c.undecodable, 1);
  ck_assert_int_eq(c.rejected(), 7);
  ck_assert_int_eq(c.states, 0);
}
END_TEST

// hdrac-replay's subset: the content rules without history or clock.
START_TEST(inspect_content_only) {
  StateGate g(config(true));
  joint_state_t out;
  common::prepare(out, 6);
  ck_assert(g.inspect_state(encode(state(9), T0).rx(), out) == Verdict::Use);
  ck_assert_int_eq(out.seq, 9);
  ck_assert(g.inspect_state(encode(state(3), T0).rx(), out) == Verdict::Use);  // no seq history
  joint_state_t bad = state(4);
  bad.velocity[1] = 1e9;
  ck_assert(g.inspect_state(encode(bad, T0).rx(), out) == Verdict::OutOfRange);
  ck_assert(g.inspect_state(encode(state(4, 0, 7), T0).rx(), out) == Verdict::NumJoints);
  ck_assert_int_eq(g.counters().states, 4);
  ck_assert_int_eq(g.counters().rejected(), 2);
  ck_assert(!g.has_used());
}
END_TEST

// Every state packet ends in exactly one counter, and judging allocates nothing.
START_TEST(one_counter_per_packet_no_allocation) {
  StateGate g(config(false));
  std::vector<Packet> ps;
  for (int64_t k = 2; k <= 41; ++k) {
    ps.push_back(encode(state(k), 0));
    ps.push_back(encode(state(k - 1), 0));  // older than the newest
    joint_state_t n = state(k);
    n.position[1] = NAN;
    ps.push_back(encode(n, 0));
    ps.push_back(encode(state(k, 0, 5), 0));
  }
  const long before = hdrac_alloc_count();
  hdrac_alloc_counting(1);
  int64_t t = T0;
  for (size_t i = 0; i < ps.size(); i += 4) {
    t += P;
    g.begin_period(t, 0);
    for (size_t j = i; j < i + 4; ++j) g.admit_state(ps[j].rx(), t);
    g.take();
  }
  hdrac_alloc_counting(0);
  ck_assert_int_eq(hdrac_alloc_count() - before, 0);
  const GateCounters& c = g.counters();
  ck_assert_int_eq(c.states, 160);
  ck_assert_int_eq(c.used, 40);
  ck_assert_int_eq(c.states, c.used + c.superseded + c.repeats + c.resyncing + c.rejected());
  ck_assert_int_eq(c.non_finite, 40);
  ck_assert_int_eq(c.num_joints, 40);
  ck_assert_int_eq(c.bad_seq + c.duplicate, 40);
}
END_TEST

int main() {
  Suite* s = hdrac_suite_create("state_gate");
  TCase* tc = tcase_create("rules");
  for (const TTest* t : {states_in_order_are_used, undecodable, num_joints, non_finite, out_of_range, seq_order, duplicate,
                         lockstep_resend, restart_at_seq_0, restart_after_lost_first_state, too_far_ahead, future_utime, newest_per_period,
                         resync_after_stall, stale_after_n_periods, lockstep_silence, targets, inspect_content_only,
                         one_counter_per_packet_no_allocation})
    tcase_add_test(tc, t);
  suite_add_tcase(s, tc);
  return hdrac_check_main();
}
