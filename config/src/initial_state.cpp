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

robot::Vec6 initial_joints(const robot::Model& m, const Scenario& s) {
  const InitialConfig& ic = s.initial;
  if (ic.has_joints) return ic.joints;
  if (!ic.has_position) return robot::Vec6::Zero();
  Eigen::Vector3d p = ic.position;
  if (ic.singular_offset != 0) {
    // the offset moves the wrist centre; in the pose task the tool point follows it
    const robot::Mat3 R6 = robot::rotation_from_quaternion(ic.orientation) * m.tool.R.transpose();
    const Eigen::Vector3d to_tool = s.controller.task == Task::Pose ? Eigen::Vector3d(R6 * m.tool.p) : Eigen::Vector3d::Zero();
    p = radial_offset(p - to_tool, ic.singular_offset) + to_tool;
  }
  return start_joints(m, s.controller.task, p, ic.orientation, ic.arm, ic.elbow);
}

}  // namespace hdrac
