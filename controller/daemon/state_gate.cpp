#include "state_gate.hpp"

#include <algorithm>
#include <cmath>

#include "hdrac/runtime/joint_codec.hpp"

namespace hdrac::controller {

const char* to_string(Verdict v) {
  switch (v) {
    case Verdict::Use: return "use";
    case Verdict::Repeat: return "resend of the state answered";
    case Verdict::Superseded: return "superseded by a newer state";
    case Verdict::Resyncing: return "discarded while resyncing";
    case Verdict::Undecodable: return "undecodable";
    case Verdict::NumJoints: return "wrong num_joints";
    case Verdict::NonFinite: return "non-finite value";
    case Verdict::OutOfRange: return "value out of range";
    case Verdict::BadQuaternion: return "not a unit quaternion";
    case Verdict::BadSeq: return "seq out of order or too far ahead";
    case Verdict::Duplicate: return "duplicate seq";
    case Verdict::BadUtime: return "utime far in the future";
  }
  return "?";
}

namespace {

bool finite(const double* v, int n) {
  for (int i = 0; i < n; ++i)
    if (!std::isfinite(v[i])) return false;
  return true;
}

bool within(const double* v, int n, double bound) {
  for (int i = 0; i < n; ++i)
    if (!(std::abs(v[i]) <= bound)) return false;
  return true;
}

double norm(const double* v, int n) {
  double s = 0;
  for (int i = 0; i < n; ++i) s += v[i] * v[i];
  return std::sqrt(s);
}

}  // namespace

StateGate::StateGate(const GateConfig& c)
    : cfg_(c),
      watchdog_ns_(int64_t(c.watchdog_periods) * c.period_ns),
      silence_ns_(std::max<int64_t>(watchdog_ns_, kLockstepMinSilenceNs)) {
  common::prepare(scratch_, c.num_joints);
  common::prepare(newest_, c.num_joints);
}

void StateGate::begin_period(int64_t now_ns, int64_t missed_slots) {
  if (missed_slots >= cfg_.watchdog_periods) resync_until_ns_ = now_ns + watchdog_ns_;
  resyncing_ = now_ns < resync_until_ns_;
}

Verdict StateGate::count(Verdict v) {
  switch (v) {
    case Verdict::Use: break;
    case Verdict::Repeat: ++c_.repeats; break;
    case Verdict::Superseded: ++c_.superseded; break;
    case Verdict::Resyncing: ++c_.resyncing; break;
    case Verdict::Undecodable: ++c_.undecodable; break;
    case Verdict::NumJoints: ++c_.num_joints; break;
    case Verdict::NonFinite: ++c_.non_finite; break;
    case Verdict::OutOfRange: ++c_.out_of_range; break;
    case Verdict::BadQuaternion: ++c_.bad_quaternion; break;
    case Verdict::BadSeq: ++c_.bad_seq; break;
    case Verdict::Duplicate: ++c_.duplicate; break;
    case Verdict::BadUtime: ++c_.bad_utime; break;
  }
  return v;
}

namespace {
Verdict content(const hdrac::joint_state_t& st, int n) {
  if (st.num_joints != n || int(st.position.size()) != n || int(st.velocity.size()) != n ||
      int(st.torque_applied.size()) != n)
    return Verdict::NumJoints;
  if (!finite(st.position.data(), n) || !finite(st.velocity.data(), n) || !finite(st.torque_applied.data(), n))
    return Verdict::NonFinite;
  if (!within(st.position.data(), n, kMaxJointAngle) || !within(st.velocity.data(), n, kMaxJointRate) ||
      !within(st.torque_applied.data(), n, kMaxAppliedTorque))
    return Verdict::OutOfRange;
  return Verdict::Use;
}
}  // namespace

namespace {
Verdict decode(const common::Received& rx, int n, hdrac::joint_state_t& out) {
  switch (common::decode_joint_state(rx, n, out)) {
    case common::DecodeResult::Ok: return Verdict::Use;
    case common::DecodeResult::WrongNumJoints: return Verdict::NumJoints;
    case common::DecodeResult::Undecodable: break;
  }
  return Verdict::Undecodable;
}
}  // namespace

Verdict StateGate::inspect_state(const common::Received& rx, hdrac::joint_state_t& out) {
  ++c_.states;
  const Verdict v = decode(rx, cfg_.num_joints, out);
  return count(v == Verdict::Use ? content(out, cfg_.num_joints) : v);
}

bool StateGate::restarts_sequence(const hdrac::joint_state_t& st, int64_t now_ns) const {
  if (!have_used_ || st.seq >= last_seq_) return false;
  if (st.seq == 0) return true;
  return !cfg_.lockstep && st.utime > last_utime_ && now_ns - last_recv_ns_ > watchdog_ns_;
}

Verdict StateGate::judge(const hdrac::joint_state_t& st, int64_t now_ns) {
  const Verdict v = content(st, cfg_.num_joints);
  if (v != Verdict::Use) return v;
  if (st.seq < 0) return Verdict::BadSeq;
  const bool restart = restarts_sequence(st, now_ns);
  if (have_used_) {
    if (st.seq < last_seq_ && !restart) return Verdict::BadSeq;
    if (st.seq == last_seq_ && !(st.flags & hdrac::joint_state_t::FLAG_RESEND)) return Verdict::Duplicate;
    const double elapsed_ns = double(now_ns - last_recv_ns_);
    const double steps = st.seq > last_seq_ ? double(st.seq) - double(last_seq_) : 1.0;
    if (double(st.seq) > double(last_seq_) + elapsed_ns / double(cfg_.period_ns) + kSeqSlack) return Verdict::BadSeq;
    if (double(st.utime) >
        double(last_utime_) + steps * double(cfg_.period_ns) * 1e-3 + elapsed_ns * 1e-3 + kFutureSlackUs)
      return Verdict::BadUtime;
  }
  if (resyncing_) return Verdict::Resyncing;
  if (have_used_ && st.seq == last_seq_) return cfg_.lockstep ? Verdict::Use : Verdict::Repeat;
  // a restart replaces the period's newest; after one, the newest's own restart sets the order
  if (have_newest_ && st.seq <= newest_.seq && st.seq != 0 && !(restart && !newest_restarts_))
    return st.seq == newest_.seq ? Verdict::Duplicate : Verdict::BadSeq;
  return Verdict::Use;
}

Verdict StateGate::admit_state(const common::Received& rx, int64_t now_ns) {
  ++c_.states;
  Verdict v = decode(rx, cfg_.num_joints, scratch_);
  if (v != Verdict::Use) return count(v);
  v = judge(scratch_, now_ns);
  if (v != Verdict::Use) return count(v);
  if (have_newest_) count(Verdict::Superseded);
  newest_restarts_ = restarts_sequence(scratch_, now_ns);
  std::swap(scratch_, newest_);  // both keep their capacity: no allocation
  have_newest_ = true;
  newest_recv_ns_ = rx.recv_mono_ns;
  return v;
}

Verdict StateGate::admit_state(const hdrac::joint_state_t& st, int64_t recv_ns, int64_t now_ns) {
  ++c_.states;
  const Verdict v = judge(st, now_ns);
  if (v != Verdict::Use) return count(v);
  if (have_newest_) count(Verdict::Superseded);
  newest_restarts_ = restarts_sequence(st, now_ns);
  newest_ = st;  // same sizes as prepared (rule 2): the vectors' storage is reused
  have_newest_ = true;
  newest_recv_ns_ = recv_ns;
  return v;
}

const hdrac::joint_state_t* StateGate::take(int64_t* recv_ns) {
  if (!have_newest_) return nullptr;
  have_newest_ = false;
  if (newest_restarts_) ++c_.restarts;
  newest_restarts_ = false;
  have_used_ = true;
  last_seq_ = newest_.seq;
  last_utime_ = newest_.utime;
  last_recv_ns_ = newest_recv_ns_;
  next_report_ns_ = newest_recv_ns_ + silence_ns_;
  stale_ = false;
  ++c_.used;
  if (recv_ns) *recv_ns = newest_recv_ns_;
  return &newest_;
}

Verdict StateGate::check_target(const hdrac::cartesian_target_t& t) {
  if (!finite(t.position, 3) || !finite(t.orientation, 4)) return Verdict::NonFinite;
  if (norm(t.position, 3) > kMaxTargetDistance) return Verdict::OutOfRange;
  if (std::abs(norm(t.orientation, 4) - 1.0) > kQuaternionTolerance) return Verdict::BadQuaternion;
  return Verdict::Use;
}

Verdict StateGate::admit_target(const common::Received& rx, hdrac::cartesian_target_t& out) {
  ++c_.targets;
  if (out.decode(rx.data, 0, rx.size) != rx.size) return count(Verdict::Undecodable);
  const Verdict v = check_target(out);
  if (v == Verdict::Use) ++c_.targets_used;
  return count(v);
}

Verdict StateGate::admit_trajectory(const common::Received& rx, hdrac::trajectory_t& out) {
  ++c_.trajectories;
  if (out.decode(rx.data, 0, rx.size) != rx.size) return count(Verdict::Undecodable);
  if (out.text.size() > kMaxTrajectoryText) return count(Verdict::OutOfRange);
  return Verdict::Use;  // counted by trajectory_applied
}

void StateGate::trajectory_applied(bool ok) {
  if (ok) ++c_.trajectories_used;
  count(ok ? Verdict::Use : Verdict::OutOfRange);
}

Verdict StateGate::admit_config(const common::Received& rx, hdrac::config_t& out) {
  if (common::decode_config(rx, out) != common::DecodeResult::Ok) return count(Verdict::Undecodable);
  return Verdict::Use;
}

bool StateGate::stale_due(int64_t now_ns) {
  if (!have_used_) return false;
  if (cfg_.lockstep) {
    if (now_ns <= next_report_ns_) return false;
    next_report_ns_ = now_ns + silence_ns_;
  } else if (now_ns - last_recv_ns_ <= watchdog_ns_) {
    return false;
  }
  if (!stale_) {
    stale_ = true;
    ++c_.stale_events;
  }
  return true;
}

}  // namespace hdrac::controller
