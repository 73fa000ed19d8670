// Validation of HDRAC_COMMAND packets, in the order they are checked: undecodable (fingerprint,
// truncation), num_joints != 6, a non-finite torque, a state_seq that answers no recent state, a torque
// beyond the URDF's effort (only when plant.enforce_torque_limits: clipped, or rejected when
// torque_limit_action = reject). Every packet gets exactly one verdict and one counter; none is applied raw.
#pragma once

#include <hdrac/joint_torque_t.hpp>
#include <hdrac/common/bus.hpp>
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
  OverLimit,      // rejected for exceeding a limit
};
const char* to_string(Verdict);

struct CommandCounters {
  int64_t received = 0, applied = 0, duplicates = 0;
  int64_t undecodable = 0, num_joints = 0, non_finite = 0, bad_seq = 0, over_limit = 0, clipped = 0;
  int64_t rejected() const { return undecodable + num_joints + non_finite + bad_seq + over_limit; }
};

class CommandValidator {
 public:
  // limits: |tau_i| <= limits[i] when enforce; window: states older than newest - window answer nothing.
  CommandValidator(const robot::Vec6& limits, bool enforce, bool reject_over_limit, int64_t window = 32);

  // Classifies one packet. `newest` is the seq of the newest published state; `answered` the newest state
  // already answered by an applied command (-1: none); a valid command whose state_seq <= answered is a
  // Duplicate. On Apply, tau holds the torque to apply and clipped tells whether it was clipped.
  Verdict check(const common::Received& rx, int64_t newest, int64_t answered, robot::Vec6& tau, bool& clipped);

  const CommandCounters& counters() const { return c_; }
  const hdrac::joint_torque_t& last() const { return msg_; }  // the last decoded command

 private:
  robot::Vec6 limits_;
  bool enforce_, reject_;
  int64_t window_;
  hdrac::joint_torque_t msg_;
  CommandCounters c_;
};

}  // namespace hdrac::plant
