// The controller as both the daemon and the replay tool run it: a scenario in, then per joint state one
// command and one status, computed by the core. It owns everything that must be identical in a live run
// and in its replay — validation of states and targets, the hold posture and default target captured from
// the first state (written back into the configuration, which the daemon republishes), the core call, the
// messages — and nothing that is not: no LCM, no clocks, no I/O.
#pragma once

#include <hdrac/cartesian_target_t.hpp>
#include <hdrac/controller_status_t.hpp>
#include <hdrac/joint_state_t.hpp>
#include <hdrac/joint_torque_t.hpp>

#include <cstdint>
#include <memory>
#include <string>

#include "hdrac/common/config_io.hpp"
#include "hdrac/control/controller.hpp"

namespace hdrac::controller {

// Why a state or target was not used; each is counted.
enum class Reject { None, NonFinite, WrongNumJoints, OutOfOrder, BadQuaternion, OutOfRange, Duplicate, FutureUtime, Count_ };

// Plausibility bounds of an input (finite but absurd values such as 1e308 are rejected, OutOfRange): joint
// angles beyond kMaxJointAngle rad, rates beyond kMaxJointRate rad/s, applied torques beyond
// kMaxAppliedTorque N m, target positions farther than kMaxTargetDistance m from the base. Generous: the
// PUMA 560's joints turn less than 5 rad and 10 rad/s, the paper's ideal actuators reach ~1e4 N m.
constexpr double kMaxJointAngle = 100.0, kMaxJointRate = 100.0, kMaxAppliedTorque = 1e7, kMaxTargetDistance = 100.0;
const char* to_string(Reject);

class ControllerNode {
 public:
  // Loads the robot model named by the scenario and builds the core. Throws ConfigError, ModelError or
  // control::ConfigError with a one-line reason.
  explicit ControllerNode(Scenario scenario);

  // A decoded state: 6 joints, finite positions, velocities and applied torques within the plausibility
  // bounds, seq newer than the last one used (equal only with FLAG_RESEND, a lockstep resend; otherwise a
  // Duplicate; seq 0 after a higher one is a restarted plant). Counts rejections.
  Reject check_state(const hdrac::joint_state_t& st);
  // One tick for an accepted state: fills `cmd` and `status` (timing fields compute_ns, overruns and the
  // counters are the caller's). On the first state it captures the hold posture of joints 4..6 (position
  // task) and, without a configured target, the current pose as the target; config_changed() then says so.
  void tick(const hdrac::joint_state_t& st, hdrac::joint_torque_t& cmd, hdrac::controller_status_t& status);

  // A target from HDRAC_TARGET: finite, within kMaxTargetDistance, unit quaternion (to 1e-6). An accepted one replaces the target
  // from the next tick on and changes the configuration.
  Reject accept_target(const hdrac::cartesian_target_t& t);

  const Scenario& scenario() const { return scenario_; }
  // The effective configuration as JSON, rendered again only when it changes (the first state, a target),
  // so that republishing it once a second allocates nothing.
  const std::string& config_json() const { return config_json_; }
  // True once after a tick or target that changed the effective configuration.
  bool take_config_changed();

  int64_t rejected() const { return rejected_total_; }
  int64_t rejected(Reject r) const { return rejected_[static_cast<int>(r)]; }
  void count_rejected(Reject r) {
    ++rejected_[static_cast<int>(r)];
    ++rejected_total_;
  }
  control::Status last_status() const { return last_status_; }
  int64_t ticks() const { return ticks_; }

 private:
  Scenario scenario_;
  std::unique_ptr<control::Controller> core_;
  control::Input in_;
  control::Output out_;
  control::Status last_status_ = control::Status::Ok;
  bool have_state_ = false;
  int64_t last_seq_ = -1;
  bool config_changed_ = false;
  std::string config_json_;
  void changed() {
    config_changed_ = true;
    config_json_ = to_json(scenario_);
  }
  int64_t ticks_ = 0;
  int64_t rejected_[static_cast<int>(Reject::Count_)] = {};
  int64_t rejected_total_ = 0;
};

}  // namespace hdrac::controller
