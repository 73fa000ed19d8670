// The controller as both the daemon and the replay tool run it: a scenario in, then per joint state one
// command and one status, computed by the core. It owns everything that must be identical in a live run
// and in its replay — the hold posture and default target captured from the first state (written back into
// the configuration, which the daemon republishes), the core call, the messages — and nothing that is not:
// no LCM, no clocks, no I/O. What it is given has passed the StateGate (state_gate.hpp).
#pragma once

#include <hdrac/cartesian_target_t.hpp>
#include <hdrac/controller_status_t.hpp>
#include <hdrac/joint_state_t.hpp>
#include <hdrac/joint_torque_t.hpp>

#include <cstdint>
#include <memory>
#include <string>

#include "hdrac/config/config_io.hpp"
#include "hdrac/control/controller.hpp"
#include "hdrac/control/trajectory.hpp"

namespace hdrac::controller {

// A trajectory received at run time must stay this close to the base, m (as a target: state_gate.hpp).
constexpr double kMaxTrajectoryDistance = 100.0;

class ControllerNode {
 public:
  // Loads the robot model named by the scenario and builds the core. Throws ConfigError, ModelError or
  // control::ConfigError with a one-line reason.
  explicit ControllerNode(Scenario scenario);

  // One tick for a state the gate admitted (num_joints() joints): fills `cmd` and `status` (timing fields
  // compute_ns, overruns and the counters are the caller's). On the first state it captures the hold posture
  // of joints 4..6 (wrist-centre position task) and, without a configured target, the current pose as the target;
  // with a trajectory, its time origin (this state's utime) and, without a configured start point, the
  // controlled point (and, for waypoints with orientations, the tool's orientation); config_changed() then
  // says so. With a trajectory every tick tracks its x_d(t), x_d'(t), x_d''(t) at t = (utime - origin) s
  // (control/trajectory.hpp), and with orientations R_d(t), omega_d(t), omega_d'(t).
  void tick(const hdrac::joint_state_t& st, hdrac::joint_torque_t& cmd, hdrac::controller_status_t& status);
  // The same in two steps, so that the command can be sent before the status is built: tick fills `cmd`;
  // fill_status then fills `status` from that tick (and computes what the core defers off the command's path:
  // law.hpp, deferred_singular_values). tick(st, cmd, status) is the two calls in a row.
  void tick(const hdrac::joint_state_t& st, hdrac::joint_torque_t& cmd);
  void fill_status(hdrac::controller_status_t& status);

  // A target from HDRAC_TARGET that the gate admitted: replaces the target (and any trajectory: the step
  // target holds from the next tick on) and changes the configuration.
  void set_target(const hdrac::cartesian_target_t& t);

  // A trajectory from HDRAC_TRAJECTORY (its trajectory: block as JSON or one-line YAML): replaces the motion or
  // step target from the next tick on, starting from the current set-point (x_d of the last tick, and for a
  // line or waypoints its velocity and acceleration, unless the block says from_rest) at the last state's
  // utime, and changes the configuration. False, with the reason in `why` and nothing changed, for a block
  // the configuration parser refuses or, once a state was seen, one whose waypoints Ruckig cannot time (they
  // are timed here). Allocates (parsing, timing): not a tick.
  bool set_trajectory(const std::string& text, std::string& why);

  const Scenario& scenario() const { return scenario_; }
  // The effective configuration as JSON, rendered again only when it changes (the first state, a target),
  // so that republishing it once a second allocates nothing.
  const std::string& config_json() const { return config_json_; }
  // True once after a tick or target that changed the effective configuration.
  bool take_config_changed();

  // A node rebuilt from a configuration the daemon republished (the replay, after a target or trajectory)
  // takes up where `before` left off: the state its last tick answered, from which the next tick's sampling
  // interval is measured (controller.sample_interval).
  void follow(const ControllerNode& before);
  // The controller answered the state numbered `seq`, on which this node did not tick (a replay whose log
  // lacks that state, or its command): the next tick measures its sampling interval from it.
  void answered(int64_t seq) {
    if (have_previous_ && seq <= seq_) return;
    seq_ = seq;
    have_previous_ = true;
  }

  control::Status last_status() const { return last_status_; }
  int64_t ticks() const { return ticks_; }
  // The robot's joint count (6 or 7, from its URDF): the size of every joint-indexed field on the wire.
  int num_joints() const { return core6_ ? 6 : 7; }

 private:
  template <int N>
  struct Core {
    explicit Core(control::ControllerN<N> c) : ctl(std::move(c)) {}
    control::ControllerN<N> ctl;
    control::InputN<N> in;
    control::OutputN<N> out;
  };
  template <int N>
  void tick(Core<N>& core, const hdrac::joint_state_t& st, hdrac::joint_torque_t& cmd);
  template <int N>
  void fill_status(Core<N>& core, hdrac::controller_status_t& status);
  Scenario scenario_;
  std::unique_ptr<Core<6>> core6_;  // exactly one of the two
  std::unique_ptr<Core<7>> core7_;
  control::Status last_status_ = control::Status::Ok;
  int64_t utime_ = 0, seq_ = 0;  // of the state of the last tick
  bool have_state_ = false;
  bool have_previous_ = false;   // seq_ is a state this node (or the one it follows) answered
  // The core's sample_interval for the state numbered `seq`: the plant's periods since the state the last tick
  // answered (seq counts one a period), at most watchdog_periods; 0 (the period) for one or fewer, for the
  // first state, and with sample_interval: period.
  double sample_interval(int64_t seq) const;
  bool config_changed_ = false;
  std::string config_json_;
  void changed() {
    config_changed_ = true;
    config_json_ = to_json(scenario_);
  }
  int64_t ticks_ = 0;
  control::Motion motion_;  // scenario_.trajectory, prepared at its first tick
  bool motion_ready_ = false;
  int segment_ = -1;        // the status's segment: -1 for the step target
  bool oriented_motion() const { return scenario_.trajectory.kind != TrajectoryKind::None && scenario_.trajectory.oriented(); }
};

}  // namespace hdrac::controller
