#include "hdrac/config/initial_state.hpp"

#include <sstream>

namespace hdrac {

Eigen::Vector3d radial_offset(const Eigen::Vector3d& p, double offset) {
  const Eigen::Vector3d radial(p.x(), p.y(), 0);
  if (radial.norm() < 1e-9) throw ConfigError("initial.singular_offset: the point is on the joint-1 axis");
  return p + offset * radial.normalized();
}

robot::Vec6 start_joints(const robot::Model& m, Task task, const Eigen::Vector3d& position,
                         const Eigen::Vector4d& orientation, int arm, int elbow) {
  if (!m.puma.valid) throw ConfigError(m.source + ": a start position needs the PUMA shape for its inverse kinematics");
  if (!(orientation.norm() > 1e-9)) throw ConfigError("initial.orientation: zero quaternion");
  robot::Pose tool;
  tool.R = robot::rotation_from_quaternion(orientation.normalized());
  const robot::Mat3 R6 = tool.R * m.tool.R.transpose();
  const Eigen::Vector3d wc = task == Task::Position ? position : Eigen::Vector3d(position - R6 * m.tool.p);
  tool.p = wc + R6 * m.tool.p;
  robot::Vec6 q;
  std::ostringstream o;
  if (!robot::pose_ik(m, tool, arm, elbow, +1, q)) {
    o << "initial.position (" << position.transpose() << ") is out of reach on the " << (arm < 0 ? "right" : "left")
      << "/" << (elbow > 0 ? "up" : "down") << " branch";
    throw ConfigError(o.str());
  }
  robot::Kinematics k;
  robot::forward_kinematics(m, q, k);
  const double ep = (k.wrist_center - wc).norm(), er = (k.tool.R - tool.R).norm();
  if (!(ep < 1e-9 && er < 1e-9)) {
    o << "initial: inverse kinematics missed the start pose by " << ep << " m / " << er << " (rotation)";
    throw ConfigError(o.str());
  }
  return q;
}

template <int N>
robot::VecOf<N> joint_list(const robot::ModelN<N>& m, const JointList& v, const char* key,
                           const robot::VecOf<N>& fallback) {
  if (v.size() == 0) return fallback;
  if (v.size() != N) {
    std::ostringstream o;
    o << key << " has " << v.size() << " entries, but " << m.source << " has " << N << " joints";
    throw ConfigError(o.str());
  }
  return v;
}

template <int N>
robot::VecOf<N> initial_joints(const robot::ModelN<N>& m, const Scenario& s) {
  const InitialConfig& ic = s.initial;
  if (ic.has_joints) return joint_list(m, ic.joints, "initial.joints");
  if (!ic.has_position) return robot::VecOf<N>::Zero();
  if constexpr (N != 6) {
    throw ConfigError("initial.position needs the PUMA's inverse kinematics; " + m.source + " has " +
                      std::to_string(N) + " joints: give initial.joints");
  } else {
  Eigen::Vector3d p = ic.position;
  if (ic.singular_offset != 0) {
    // the offset moves the wrist centre; in the pose task the tool point follows it
    const robot::Mat3 R6 = robot::rotation_from_quaternion(ic.orientation) * m.tool.R.transpose();
    const Eigen::Vector3d to_tool = s.controller.task == Task::Pose ? Eigen::Vector3d(R6 * m.tool.p) : Eigen::Vector3d::Zero();
    p = radial_offset(p - to_tool, ic.singular_offset) + to_tool;
  }
  return start_joints(m, s.controller.task, p, ic.orientation, ic.arm, ic.elbow);
  }
}

template <int N>
robot::VecOf<N> initial_velocities(const robot::ModelN<N>& m, const Scenario& s, const robot::VecOf<N>& q0) {
  const InitialConfig& ic = s.initial;
  robot::VecOf<N> qd = joint_list(m, ic.velocities, "initial.velocities");
  if (ic.null_speed == 0.0) return qd;
  if constexpr (N == 6) {
    throw ConfigError("initial.null_speed: " + m.source + " has 6 joints, so the tool Jacobian has no null space");
  } else {
    robot::KinematicsN<N> k;
    robot::forward_kinematics(m, q0, k);
    robot::JacobianOf<N> J;
    robot::tool_jacobian(m, k, J);
    const Eigen::JacobiSVD<robot::JacobianOf<N>> svd(J, Eigen::ComputeFullV);
    robot::VecOf<N> v = svd.matrixV().col(N - 1);
    Eigen::Index i_max = 0;
    v.cwiseAbs().maxCoeff(&i_max);
    if (v[i_max] < 0) v = -v;
    return qd + ic.null_speed * v;
  }
}

template robot::VecOf<6> initial_velocities(const robot::ModelN<6>&, const Scenario&, const robot::VecOf<6>&);
template robot::VecOf<7> initial_velocities(const robot::ModelN<7>&, const Scenario&, const robot::VecOf<7>&);
template robot::VecOf<6> initial_joints(const robot::ModelN<6>&, const Scenario&);
template robot::VecOf<7> initial_joints(const robot::ModelN<7>&, const Scenario&);
template robot::VecOf<6> joint_list(const robot::ModelN<6>&, const JointList&, const char*, const robot::VecOf<6>&);
template robot::VecOf<7> joint_list(const robot::ModelN<7>&, const JointList&, const char*, const robot::VecOf<7>&);

}  // namespace hdrac
