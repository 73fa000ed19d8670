// The controller's admission of its inputs: every rule that decides whether a packet on HDRAC_STATE,
// HDRAC_TARGET (or, in --replay, HDRAC_CONFIG) is used, and the watchdog. No I/O and no clock of its own:
// the monotonic time is an argument of every call that needs it, so a test replays any timing exactly.
//
// A state packet, in order:
//   1. undecodable: wrong fingerprint, truncated, malformed (common::decode_joint_state);
//   2. num_joints (or an array's size) is not the robot's, read before decoding: a hostile count
//      allocates nothing;
//   3. a NaN or Inf position, velocity or applied torque;
//   4. out of range: |q| > kMaxJointAngle, |qd| > kMaxJointRate, |tau| > kMaxAppliedTorque (finite but absurd);
//   5. a negative seq, or a seq older than the last state used, unless it is a restarted plant: seq 0, or,
//      in real time, after a silence longer than the watchdog interval, a seq older than the last used
//      with a utime newer than its (a real-time plant's utime is its wall clock, so a new plant whose
//      first states were lost or discarded still restarts the sequence; a replayed old state does not);
//   6. the seq of the last state used again, without FLAG_RESEND: a duplicate;
//   7. too far ahead: a seq beyond the last used by more than the periods elapsed since it arrived plus
//      kSeqSlack (BadSeq), or a utime beyond the last used's by more than one period per seq step plus the
//      time elapsed plus kFutureSlackUs (BadUtime; lockstep's simulation time runs faster than the wall,
//      hence the per-step allowance). One such packet would otherwise make every genuine state look old;
//   8. real time, while resyncing after a loop stall longer than the watchdog (begin_period): valid, but
//      discarded (Resyncing);
//   9. FLAG_RESEND with the seq of the last state used (passed rule 6): lockstep answers it again (Use),
//      real time has answered it already (Repeat);
//  10. real time, newest per period: a state not newer than the period's newest so far (seq 0 excepted) is
//      a Duplicate (same seq) or BadSeq (older); a newer one replaces it (the older is Superseded).
// Every state packet gets exactly one verdict and one counter. take() hands out the newest admitted state
// and records it as used (the reference of rules 5-7 and of the watchdog).
//
// A target packet: undecodable, non-finite, farther than kMaxTargetDistance from the base (OutOfRange), or
// an orientation that is not a unit quaternion to 1e-6 (BadQuaternion); else Use.
//
// Watchdog (stale_due): real time, no state used for watchdog_periods periods -> a stale fault every period
// until a state is used; lockstep, where the plant waits for the controller and silence means it is gone,
// after max(watchdog_periods periods, kLockstepMinSilenceNs) of silence, then again after each such interval.
//
// No allocation after construction (admit_config decodes strings: call it outside the tick).
#pragma once

#include <hdrac/cartesian_target_t.hpp>
#include <hdrac/trajectory_t.hpp>
#include <hdrac/config_t.hpp>
#include <hdrac/joint_state_t.hpp>

#include <cstdint>

#include "hdrac/runtime/bus.hpp"

namespace hdrac::controller {

enum class Verdict {
  Use,            // admitted (a state: the newest so far, for take(); a target: apply it)
  Repeat,         // real time: a resend of the state already answered; ignored
  Superseded,     // (counter only) a newer state replaced it within one real-time period
  Resyncing,      // valid, discarded while resyncing after a loop stall
  Undecodable,
  NumJoints,
  NonFinite,
  OutOfRange,
  BadQuaternion,  // a target's orientation
  BadSeq,         // older than the last used, negative, too far ahead, or older than the period's newest
  Duplicate,      // the seq of the last used again without FLAG_RESEND, or of the period's newest
  BadUtime,       // utime beyond what the time elapsed allows
};
const char* to_string(Verdict);

// Plausibility bounds of an input: generous (the PUMA 560's joints turn less than 5 rad and 10 rad/s, the
// paper's ideal actuators reach ~1e4 N m), so that only corrupt or hostile values fail them.
constexpr double kMaxJointAngle = 100.0;      // rad
constexpr double kMaxJointRate = 100.0;       // rad/s
constexpr double kMaxAppliedTorque = 1e7;     // N m
constexpr double kMaxTargetDistance = 100.0;  // m from the base
constexpr size_t kMaxTrajectoryText = 4000;    // bytes of a trajectory block
constexpr double kQuaternionTolerance = 1e-6;  // | |q| - 1 |
constexpr double kSeqSlack = 1000;            // seq steps beyond the periods elapsed
constexpr double kFutureSlackUs = 10e6;       // us beyond the time elapsed
constexpr int64_t kLockstepMinSilenceNs = 100'000'000;  // a slow lockstep plant is not a dead one

struct GateConfig {
  int num_joints = 6;
  int64_t period_ns = 3'000'000;
  int watchdog_periods = 3;
  bool lockstep = true;
};

// Totals since construction. rejected() is what HDRAC_STATUS calls rejected (with the receive queues'
// oversize drops, which never reach the gate).
struct GateCounters {
  int64_t states = 0, used = 0, repeats = 0, superseded = 0, resyncing = 0;
  int64_t targets = 0, targets_used = 0;
  int64_t trajectories = 0, trajectories_used = 0;
  int64_t undecodable = 0, num_joints = 0, non_finite = 0, out_of_range = 0, bad_quaternion = 0, bad_seq = 0,
          duplicate = 0, bad_utime = 0;
  int64_t stale_events = 0;  // transitions into the stale fault
  int64_t restarts = 0;      // states used that restarted the sequence (rule 5's restarted plant)
  int64_t rejected() const {
    return undecodable + num_joints + non_finite + out_of_range + bad_quaternion + bad_seq + duplicate + bad_utime;
  }
};

class StateGate {
 public:
  explicit StateGate(const GateConfig& c);

  // Real time: call once per period, right after the loop's wait(), with the slots that wait() skipped.
  // A skip of watchdog_periods or more starts a resync: for one watchdog interval from now_ns every state
  // is judged (so that every bad one is counted) and discarded, then control resumes on the newest.
  void begin_period(int64_t now_ns, int64_t missed_slots);
  bool resyncing() const { return resyncing_; }

  // Judges one packet from HDRAC_STATE; now_ns: the monotonic time of the judgement. On Use the state is
  // held as the newest (replacing, Superseded, an older one of this period) until take().
  Verdict admit_state(const common::Received& rx, int64_t now_ns);
  // The same for a state already decoded (rules 2-10); recv_ns: when it arrived.
  Verdict admit_state(const hdrac::joint_state_t& st, int64_t recv_ns, int64_t now_ns);
  // Rules 1-4 only (one packet's content, no history) into `out` (prepared for num_joints), counted like
  // admit_state: what a log reader can judge without the controller's clock.
  Verdict inspect_state(const common::Received& rx, hdrac::joint_state_t& out);

  bool has_newest() const { return have_newest_; }
  // The newest admitted state, recorded as used (rules 5-7 and the watchdog refer to it from now on);
  // nullptr when none is held. recv_ns: its arrival. The pointer is valid until the next admit_state().
  const hdrac::joint_state_t* take(int64_t* recv_ns = nullptr);

  // Judges one packet from HDRAC_TARGET into `out` (Use: apply it).
  Verdict admit_target(const common::Received& rx, hdrac::cartesian_target_t& out);
  // A trajectory packet: undecodable, or a text longer than kMaxTrajectoryText (OutOfRange); its block is
  // judged by the node (trajectory_applied: Use or OutOfRange).
  Verdict admit_trajectory(const common::Received& rx, hdrac::trajectory_t& out);
  void trajectory_applied(bool ok);
  Verdict check_target(const hdrac::cartesian_target_t& t);
  // Decodes one packet from HDRAC_CONFIG (--replay) into `out`: Use or Undecodable. Allocates.
  Verdict admit_config(const common::Received& rx, hdrac::config_t& out);

  // Watchdog: true when a stale-state fault is due at now_ns (see the top of this file). Never before the
  // first state is used.
  bool stale_due(int64_t now_ns);
  bool stale() const { return stale_; }
  // Lockstep: the monotonic time of the next watchdog decision (serve the bus until then).
  int64_t watchdog_deadline_ns() const { return have_used_ ? next_report_ns_ : INT64_MAX; }

  bool has_used() const { return have_used_; }
  int64_t last_seq() const { return last_seq_; }
  int64_t last_utime() const { return last_utime_; }
  int64_t silence_ns() const { return silence_ns_; }
  const GateConfig& config() const { return cfg_; }
  const GateCounters& counters() const { return c_; }

 private:
  Verdict judge(const hdrac::joint_state_t& st, int64_t now_ns);
  bool restarts_sequence(const hdrac::joint_state_t& st, int64_t now_ns) const;
  Verdict count(Verdict v);

  GateConfig cfg_;
  int64_t watchdog_ns_, silence_ns_;
  hdrac::joint_state_t scratch_, newest_;
  bool have_newest_ = false;
  bool newest_restarts_ = false;
  int64_t newest_recv_ns_ = 0;
  bool have_used_ = false;
  int64_t last_seq_ = -1, last_utime_ = 0, last_recv_ns_ = 0;
  int64_t next_report_ns_ = 0;
  bool stale_ = false;
  int64_t resync_until_ns_ = INT64_MIN;
  bool resyncing_ = false;
  GateCounters c_;
};

}  // namespace hdrac::controller
