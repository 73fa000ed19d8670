// Validation of HDRAC_COMMAND packets. The checks, in order:
//   1. undecodable: wrong fingerprint, truncated, malformed;
//   2. num_joints other than the robot's (read before decoding: a hostile count allocates nothing);
//   3. a NaN or Inf torque;
//   4. a state_seq that answers no recent state: negative, newer than the newest state, or older than
//      `window`;
//   5. a utime that is not the answered state's: a command echoes the utime of the state it answers
//      (joint_torque_t.lcm); one more than kUtimeTolerance off is inconsistent (a stray or forged packet);
//   6. an implausible torque, rejected in every mode as over-limit: beyond kImplausibleTorque N m, a value
//      no control law produces (1e308, a corrupt packet); a large but honest request is not implausible;
//   7. a valid answer to a state already answered (after a resend, or a copy): a Duplicate, ignored;
//   8. beyond the URDF effort, only when plant.enforce_torque_limits: clipped (sign kept) however far beyond
//      (a real drive saturates), or rejected when torque_limit_action = reject.
// Every packet gets exactly one verdict and one counter; none is applied raw.
#pragma once

#include <hdrac/joint_torque_t.hpp>
#include <hdrac/runtime/bus.hpp>
#include <hdrac/robot/model.hpp>

#include <cstdint>

namespace hdrac::plant {

enum class Verdict {
  Apply,          // valid: torque in `tau` (possibly clipped: see clipped)
  Duplicate,      // a valid answer to an already-answered recent state (after a resend): ignored, not flagged
  Undecodable,
  NumJoints,
  NonFinite,
  BadSeq,
  BadUtime,       // utime is not the answered state's
  OverLimit,      // rejected for exceeding a limit (or an implausible torque)
};
const char* to_string(Verdict);

struct CommandCounters {
  int64_t received = 0, applied = 0, duplicates = 0;
  int64_t undecodable = 0, num_joints = 0, non_finite = 0, bad_seq = 0, bad_utime = 0, over_limit = 0, clipped = 0;
  int64_t rejected() const { return undecodable + num_joints + non_finite + bad_seq + bad_utime + over_limit; }
};

constexpr int64_t kUtimeTolerance = 1000000;   // us: a command's utime within 1 s of its state's
constexpr double kImplausibleTorque = 1e7;      // N m (the paper's ideal-actuator worst is ~3e4)

// For an N-joint robot: commands of another num_joints are rejected (NumJoints).
template <int N>
class CommandValidatorN {
 public:
  using Vec = robot::VecOf<N>;
  // limits: |tau_i| <= limits[i] when enforce; window: states older than newest - window answer nothing.
  CommandValidatorN(const Vec& limits, bool enforce, bool reject_over_limit, int64_t window = 32);

  // Records the utime of a published state (call for every state, resends included).
  void record_state(int64_t seq, int64_t utime);

  // Classifies one packet. `newest` is the seq of the newest published state; `answered` the newest state
  // already answered by an applied command (-1: none); a valid command whose state_seq <= answered is a
  // Duplicate. On Apply, tau holds the torque to apply and clipped tells whether it was clipped.
  Verdict check(const common::Received& rx, int64_t newest, int64_t answered, Vec& tau, bool& clipped);

  const CommandCounters& counters() const { return c_; }
  const hdrac::joint_torque_t& last() const { return msg_; }  // the last decoded command

 private:
  Vec limits_;
  bool enforce_, reject_;
  int64_t window_;
  static constexpr int kRing = 64;  // > window
  int64_t ring_seq_[kRing], ring_utime_[kRing];
  hdrac::joint_torque_t msg_;
  CommandCounters c_;
};

using CommandValidator = CommandValidatorN<6>;

}  // namespace hdrac::plant
