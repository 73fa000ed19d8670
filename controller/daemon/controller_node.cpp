#include "controller_node.hpp"

#include <cmath>

namespace hdrac::controller {

const char* to_string(Reject r) {
  switch (r) {
    case Reject::None: return "none";
    case Reject::NonFinite: return "non-finite value";
    case Reject::WrongNumJoints: return "wrong num_joints";
    case Reject::OutOfOrder: return "out-of-order seq";
    case Reject::BadQuaternion: return "not a unit quaternion";
    case Reject::OutOfRange: return "value out of range";
    case Reject::Duplicate: return "duplicate seq";
    case Reject::FutureUtime: return "utime far in the future";
    default: return "?";
  }
}

namespace {

template <typename T>
bool finite(const T* v, int n) {
  for (int i = 0; i < n; ++i)
    if (!std::isfinite(v[i])) return false;
  return true;
}

template <typename T>
bool within(const T* v, int n, double bound) {
  for (int i = 0; i < n; ++i)
    if (!(std::abs(v[i]) <= bound)) return false;
  return true;
}

}  // namespace

ControllerNode::ControllerNode(Scenario s) : scenario_(std::move(s)) {
  robot::Model model = robot::Model::load(scenario_.robot_path);
  core_ = std::make_unique<control::Controller>(std::move(model), scenario_.controller, scenario_.gravity);
  config_json_ = to_json(scenario_);
}

Reject ControllerNode::check_state(const hdrac::joint_state_t& st) {
  Reject r = Reject::None;
  if (st.num_joints != robot::kDof || int(st.position.size()) != robot::kDof || int(st.velocity.size()) != robot::kDof ||
      int(st.torque_applied.size()) != robot::kDof)
    r = Reject::WrongNumJoints;
  else if (!finite(st.position.data(), robot::kDof) || !finite(st.velocity.data(), robot::kDof) ||
           !finite(st.torque_applied.data(), robot::kDof))
    r = Reject::NonFinite;
  else if (!within(st.position.data(), robot::kDof, kMaxJointAngle) ||
           !within(st.velocity.data(), robot::kDof, kMaxJointRate) ||
           !within(st.torque_applied.data(), robot::kDof, kMaxAppliedTorque))
    r = Reject::OutOfRange;
  else if (have_state_ && st.seq < last_seq_ && st.seq != 0)
    r = Reject::OutOfOrder;
  else if (have_state_ && st.seq == last_seq_ && !(st.flags & hdrac::joint_state_t::FLAG_RESEND))
    r = Reject::Duplicate;
  if (r != Reject::None) count_rejected(r);
  return r;
}

Reject ControllerNode::accept_target(const hdrac::cartesian_target_t& t) {
  Reject r = Reject::None;
  if (!finite(t.position, 3) || !finite(t.orientation, 4))
    r = Reject::NonFinite;
  else if (Eigen::Map<const Eigen::Vector3d>(t.position).norm() > kMaxTargetDistance)
    r = Reject::OutOfRange;
  else if (std::abs(Eigen::Map<const Eigen::Vector4d>(t.orientation).norm() - 1.0) > 1e-6)
    r = Reject::BadQuaternion;
  if (r != Reject::None) {
    count_rejected(r);
    return r;
  }
  TargetConfig& tc = scenario_.target;
  tc.has_position = true;
  tc.position = Eigen::Map<const Eigen::Vector3d>(t.position);
  tc.orientation = Eigen::Map<const Eigen::Vector4d>(t.orientation).normalized();
  tc.use_orientation = t.use_orientation;
  changed();
  return r;
}

bool ControllerNode::take_config_changed() {
  const bool c = config_changed_;
  config_changed_ = false;
  return c;
}

void ControllerNode::tick(const hdrac::joint_state_t& st, hdrac::joint_torque_t& cmd,
                          hdrac::controller_status_t& status) {
  in_.q = Eigen::Map<const robot::Vec6>(st.position.data());
  in_.qd = Eigen::Map<const robot::Vec6>(st.velocity.data());
  if (!have_state_) {
    ControllerConfig& cc = scenario_.controller;
    bool captured = false;
    if (cc.task == Task::Position && !cc.has_hold) {
      cc.has_hold = true;
      cc.hold_q456 = in_.q.tail<3>();
      captured = true;
    }
    if (!scenario_.target.has_position) {
      robot::Kinematics k;
      robot::forward_kinematics(core_->model(), in_.q, k);
      TargetConfig& tc = scenario_.target;
      tc.has_position = true;
      tc.position = cc.task == Task::Position ? k.wrist_center : k.tool.p;
      tc.orientation = robot::quaternion_from_rotation(k.tool.R);
      tc.use_orientation = cc.task == Task::Pose;
      captured = true;
    }
    if (captured) changed();
  }
  have_state_ = true;
  last_seq_ = st.seq;
  ++ticks_;

  const TargetConfig& tc = scenario_.target;
  in_.target_position = tc.position;
  in_.target_orientation = tc.orientation;
  in_.use_orientation = tc.use_orientation;
  in_.hold_q456 = scenario_.controller.hold_q456;
  last_status_ = core_->step(in_, out_);

  cmd.utime = st.utime;
  cmd.state_seq = st.seq;
  cmd.num_joints = robot::kDof;
  cmd.torque.resize(robot::kDof);  // capacity reserved by the caller: no allocation
  for (int i = 0; i < robot::kDof; ++i) cmd.torque[i] = out_.tau[i];
  cmd.flags = last_status_ == control::Status::Ok ? 0 : hdrac::joint_torque_t::FLAG_HOLD;

  const control::Diagnostics& d = out_.diag;
  status.utime = st.utime;
  status.state_seq = st.seq;
  for (int i = 0; i < 3; ++i) {
    status.ee_position[i] = d.ee_position[i];
    status.wrist_center[i] = d.wrist_center[i];
    status.target_position[i] = d.target_position[i];
  }
  for (int i = 0; i < 4; ++i) {
    status.ee_orientation[i] = d.ee_orientation[i];
    status.target_orientation[i] = d.target_orientation[i];
  }
  status.position_error = d.position_error;
  status.orientation_error = d.orientation_error;
  status.num_joints = robot::kDof;
  status.qdd_command.resize(robot::kDof);  // capacity reserved by the caller (prepare): no allocation
  status.torque_command.resize(robot::kDof);
  for (int i = 0; i < 6; ++i) status.singular_values[i] = d.singular_values[i];
  for (int i = 0; i < robot::kDof; ++i) {
    status.qdd_command[size_t(i)] = out_.qdd[i];
    status.torque_command[size_t(i)] = out_.tau[i];
  }
  for (int k = 0; k < control::kLimitParts; ++k) {
    status.limit_scale[k] = d.limits.scale[k];
    status.limit_joint[k] = d.limits.joint[k];
    status.limit_kind[k] = static_cast<int32_t>(d.limits.kind[k]);
  }
  status.limit_flags = (d.limits.infeasible ? hdrac::controller_status_t::LIMIT_INFEASIBLE : 0) |
                       (d.limits.speed_exceeded ? hdrac::controller_status_t::LIMIT_SPEED_EXCEEDED : 0);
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
