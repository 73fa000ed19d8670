#include "controller_node.hpp"

#include <algorithm>
#include <cmath>
#include <type_traits>
#include <variant>

#include <hdrac/control/law.hpp>
#include <hdrac/control/trajectory.hpp>

namespace hdrac::controller {

ControllerNode::ControllerNode(Scenario s) : scenario_(std::move(s)) {
  robot::AnyModel any = robot::load_any(scenario_.robot_path, scenario_.tool_link);
  std::visit(
      [&](auto& model) {
        constexpr int N = std::decay_t<decltype(model)>::dof;
        auto core = std::make_unique<Core<N>>(
            control::ControllerN<N>(std::move(model), scenario_.controller, scenario_.gravity));
        if constexpr (N == 6) core6_ = std::move(core);
        else core7_ = std::move(core);
      },
      any);
  config_json_ = to_json(scenario_);
}

void ControllerNode::set_target(const hdrac::cartesian_target_t& t) {
  TargetConfig& tc = scenario_.target;
  tc.has_position = true;
  tc.position = Eigen::Map<const Eigen::Vector3d>(t.position);
  tc.orientation = Eigen::Map<const Eigen::Vector4d>(t.orientation).normalized();
  tc.use_orientation = t.use_orientation;
  scenario_.trajectory = TrajectoryConfig();  // a step target replaces the motion
  motion_ready_ = false;
  changed();
}

bool ControllerNode::set_trajectory(const std::string& text, std::string& why) {
  TrajectoryConfig tr;
  try {
    tr = parse_scenario("trajectory: " + text, "HDRAC_TRAJECTORY").trajectory;
  } catch (const ConfigError& e) {
    why = e.what();
    return false;
  }
  if (tr.kind == TrajectoryKind::None) {
    why = "HDRAC_TRAJECTORY: trajectory.kind must be line, circle, waypoints or samples";
    return false;
  }
  bool far = tr.to.norm() > kMaxTrajectoryDistance || tr.center.norm() + tr.radius > kMaxTrajectoryDistance;
  for (int k = 0; k < tr.num_points; ++k) far = far || tr.points[k].norm() > kMaxTrajectoryDistance;
  for (int k = 0; tr.samples && k < tr.samples->rows; ++k) far = far || tr.samples->p[size_t(k)].norm() > kMaxTrajectoryDistance;
  if (far) {
    why = "HDRAC_TRAJECTORY: the motion leaves the 100 m around the base";
    return false;
  }
  tr.has_from_rates = false;
  tr.from_velocity.setZero();
  tr.from_acceleration.setZero();
  if (have_state_) {  // from the current set-point, now (else both are captured from the first state)
    tr.has_from = true;
    tr.from = core6_ ? core6_->in.target_position : core7_->in.target_position;
    tr.has_origin = true;
    tr.origin_utime = utime_;
    // with its velocity and acceleration (a waypoints block its angular ones too), unless the block says
    // from_rest; the configuration says so only when they are not zero, so a start at rest is logged as before
    const bool line = tr.kind == TrajectoryKind::Line, waypoints = tr.kind == TrajectoryKind::Waypoints;
    if ((line || waypoints) && tr.start == 0 && !tr.from_rest) {
      tr.from_velocity = core6_ ? core6_->in.desired_velocity : core7_->in.desired_velocity;
      tr.from_acceleration = core6_ ? core6_->in.desired_acceleration : core7_->in.desired_acceleration;
      tr.has_from_rates = (tr.from_velocity.array() != 0.0).any() || (tr.from_acceleration.array() != 0.0).any();
      // a turn's limits bound the norms of omega_d and omega_d'; a line brings the turn it replaces to rest
      // within the limits of the turn
      if (waypoints && tr.starts_turning()) tr.norm_limits = true;
      const TrajectoryConfig& was = scenario_.trajectory;
      if (line && tr.starts_turning() && (was.kind == TrajectoryKind::Waypoints || was.kind == TrajectoryKind::Line)) {
        tr.max_angular_velocity = was.max_angular_velocity;
        tr.max_angular_acceleration = was.max_angular_acceleration;
        tr.max_angular_jerk = was.max_angular_jerk;
      }
    }
    const Eigen::Vector4d q = (core6_ ? core6_->in.target_orientation : core7_->in.target_orientation).normalized();
    tr.has_from_orientation = (waypoints || line) && tr.oriented();
    if (tr.has_from_orientation) tr.from_orientation = q;
    // after a motion that turned the tool, what holds the orientation from now on is where it left it
    if (oriented_motion()) scenario_.target.orientation = q;
  } else {
    tr.has_from = tr.has_origin = tr.has_from_orientation = false;
  }
  control::Motion motion;
  if (have_state_) {  // timed now, off the tick; a block Ruckig cannot time is refused, nothing changed
    const std::string failed = motion.prepare(tr);
    if (!failed.empty()) {
      why = "HDRAC_TRAJECTORY: " + failed;
      return false;
    }
  }
  scenario_.trajectory = tr;
  motion_ready_ = have_state_;
  if (motion_ready_) motion_ = std::move(motion);
  changed();
  return true;
}

bool ControllerNode::take_config_changed() {
  const bool c = config_changed_;
  config_changed_ = false;
  return c;
}

void ControllerNode::tick(const hdrac::joint_state_t& st, hdrac::joint_torque_t& cmd,
                          hdrac::controller_status_t& status) {
  tick(st, cmd);
  fill_status(status);
}

void ControllerNode::tick(const hdrac::joint_state_t& st, hdrac::joint_torque_t& cmd) {
  if (core6_) tick(*core6_, st, cmd);
  else tick(*core7_, st, cmd);
}

void ControllerNode::fill_status(hdrac::controller_status_t& status) {
  if (core6_) fill_status(*core6_, status);
  else fill_status(*core7_, status);
}

template <int N>
void ControllerNode::tick(Core<N>& core, const hdrac::joint_state_t& st, hdrac::joint_torque_t& cmd) {
  control::InputN<N>& in_ = core.in;
  const control::OutputN<N>& out_ = core.out;
  in_.q = Eigen::Map<const robot::VecOf<N>>(st.position.data());
  in_.qd = Eigen::Map<const robot::VecOf<N>>(st.velocity.data());
  if (!have_state_) {
    ControllerConfig& cc = scenario_.controller;
    const bool wrist = core.ctl.wrist_task();
    bool captured = false;
    if (wrist && !cc.has_hold) {
      cc.has_hold = true;
      cc.hold_q456 = in_.q.template tail<3>();
      captured = true;
    }
    TrajectoryConfig& tr = scenario_.trajectory;
    const bool moving = tr.kind != TrajectoryKind::None;
    const bool turning = (tr.kind == TrajectoryKind::Waypoints || tr.kind == TrajectoryKind::Line) && tr.oriented() &&
                         !tr.has_from_orientation;
    if (!scenario_.target.has_position || (moving && !tr.has_from) || turning) {
      robot::KinematicsN<N> k;
      robot::forward_kinematics(core.ctl.model(), in_.q, k);
      const Eigen::Vector3d here = wrist ? k.wrist_center : k.tool.p;
      if (!scenario_.target.has_position) {
        TargetConfig& tc = scenario_.target;
        tc.has_position = true;
        tc.position = here;
        tc.orientation = robot::quaternion_from_rotation(k.tool.R);
        tc.use_orientation = cc.task == Task::Pose;
      }
      if (moving && !tr.has_from) {
        tr.has_from = true;
        tr.from = here;
      }
      if (turning) {
        tr.has_from_orientation = true;
        tr.from_orientation = robot::quaternion_from_rotation(k.tool.R);
      }
      captured = true;
    }
    if (moving && !tr.has_origin) {
      tr.has_origin = true;
      tr.origin_utime = st.utime;
      captured = true;
    }
    if (captured) changed();
  }
  have_state_ = true;
  ++ticks_;

  const TargetConfig& tc = scenario_.target;
  const TrajectoryConfig& tr = scenario_.trajectory;
  if (tr.kind == TrajectoryKind::None) {
    in_.target_position = tc.position;
    in_.desired_velocity.setZero();
    in_.desired_acceleration.setZero();
    segment_ = -1;
  } else {
    // x_d(t), x_d', x_d'' of the trajectory; with orientations R_d(t), omega_d, omega_d' too, else the pose
    // task holds the target orientation (omega_d = 0)
    if (!motion_ready_) {  // (the first tick of a motion: waypoints are timed here, once)
      motion_.prepare(tr);
      motion_ready_ = true;
    }
    control::Setpoint sp;
    const double t = double(st.utime - tr.origin_utime) * 1e-6;
    motion_.evaluate(t, sp);
    segment_ = motion_.segment(t);
    in_.target_position = sp.p;
    if (tr.oriented()) {
      in_.desired_velocity << sp.v, sp.w;
      in_.desired_acceleration << sp.a, sp.dw;
      in_.target_orientation = sp.q;
    } else {
      in_.desired_velocity << sp.v, Eigen::Vector3d::Zero();
      in_.desired_acceleration << sp.a, Eigen::Vector3d::Zero();
    }
  }
  if (!oriented_motion()) in_.target_orientation = tc.orientation;
  in_.use_orientation = tc.use_orientation;
  in_.hold_q456 = scenario_.controller.hold_q456;
  in_.sample_interval = sample_interval(st.seq);
  last_status_ = core.ctl.step(in_, core.out);

  cmd.utime = st.utime;
  cmd.state_seq = st.seq;
  cmd.num_joints = N;
  cmd.torque.resize(N);  // capacity reserved by the caller: no allocation
  for (int i = 0; i < N; ++i) cmd.torque[size_t(i)] = out_.tau[i];
  cmd.flags = last_status_ == control::Status::Ok ? 0 : hdrac::joint_torque_t::FLAG_HOLD;
  utime_ = st.utime;
  seq_ = st.seq;
  have_previous_ = true;
}

double ControllerNode::sample_interval(int64_t seq) const {
  const ControllerConfig& c = scenario_.controller;
  if (!c.measured_interval || !have_previous_ || seq - seq_ <= 1) return 0.0;
  return double(std::min<int64_t>(seq - seq_, c.watchdog_periods)) * c.period;
}

void ControllerNode::follow(const ControllerNode& before) {
  if (!before.have_previous_) return;
  utime_ = before.utime_;
  seq_ = before.seq_;
  have_previous_ = true;
}

template <int N>
void ControllerNode::fill_status(Core<N>& core, hdrac::controller_status_t& status) {
  const control::OutputN<N>& out_ = core.out;
  control::DiagnosticsN<N>& d = core.out.diag;
  control::complete_deferred(core.ctl, core.in.q, last_status_, d);
  status.utime = utime_;
  status.state_seq = seq_;
  for (int i = 0; i < 3; ++i) {
    status.ee_position[i] = d.ee_position[i];
    status.wrist_center[i] = d.wrist_center[i];
    status.target_position[i] = d.target_position[i];
    status.desired_position[i] = core.in.target_position[i];
    status.desired_velocity[i] = core.in.desired_velocity[i];
  }
  status.segment = segment_;
  for (int i = 0; i < 4; ++i) {
    status.ee_orientation[i] = d.ee_orientation[i];
    status.target_orientation[i] = d.target_orientation[i];
    status.desired_orientation[i] = d.target_orientation[i];
  }
  for (int i = 0; i < 3; ++i) status.desired_angular_velocity[i] = core.in.desired_velocity[3 + i];
  status.position_error = d.position_error;
  status.orientation_error = d.orientation_error;
  status.num_joints = N;
  status.qdd_command.resize(N);  // capacity reserved by the caller (prepare): no allocation
  status.torque_command.resize(N);
  for (int i = 0; i < 6; ++i) status.singular_values[i] = d.singular_values[i];
  for (int i = 0; i < N; ++i) {
    status.qdd_command[size_t(i)] = out_.qdd[i];
    status.torque_command[size_t(i)] = out_.tau[i];
  }
  for (int k = 0; k < control::kLimitParts; ++k) {
    status.limit_scale[k] = d.limits.scale[k];
    status.limit_joint[k] = d.limits.joint[k];
    status.limit_kind[k] = static_cast<int32_t>(d.limits.kind[k]);
  }
  status.limit_flags = (d.limits.infeasible ? hdrac::controller_status_t::LIMIT_INFEASIBLE : 0) |
                       (d.limits.speed_exceeded ? hdrac::controller_status_t::LIMIT_SPEED_EXCEEDED : 0) |
                       (d.limits.resolved > 0 ? hdrac::controller_status_t::LIMIT_RESOLVED : 0);
  status.sing_M = d.M;
  status.sing_N = d.N;
  status.sing_S5 = d.S5;
  status.sigma_min = d.sigma_min;
  status.rho = d.rho;
  status.rho_M = d.rho_M;
  status.rho_N = d.rho_N;
  status.rho_S5 = d.rho_S5;
  status.rho_r = d.rho_r;
  status.faults = last_status_ == control::Status::Ok ? 0 : hdrac::controller_status_t::FAULT_CORE_ERROR;
}

}  // namespace hdrac::controller
