#include <hdrac/control/initial_pose.hpp>

#include <cmath>
#include <sstream>

namespace hdrac::control {
namespace {

double wrap(double a) { return std::atan2(std::sin(a), std::cos(a)); }

}  // namespace

bool initial_joints(const robot::Model& m, Task task, const robot::Vec3& position, const Eigen::Vector4d& orientation,
                    int arm, int elbow, robot::Vec6& q, std::string* why) {
  auto fail = [&](const std::string& s) {
    if (why) *why = s;
    return false;
  };
  if (!m.puma.valid) return fail("initial pose: the model lacks the PUMA 560 shape (wrist IK)");
  const double n = orientation.norm();
  if (!(n > 1e-9)) return fail("initial pose: zero orientation quaternion");
  const robot::Mat3 R_tool = robot::rotation_from_quaternion(orientation / n);
  const robot::Mat3 R6 = R_tool * m.tool.R.transpose();
  const robot::Vec3 wc = task == Task::Pose ? robot::Vec3(position - R6 * m.tool.p) : position;
  double q1, q2, q3;
  if (!robot::wrist_ik(m.puma, wc, arm, elbow, q1, q2, q3)) {
    std::ostringstream s;
    s << "initial pose: wrist centre (" << wc.transpose() << ") out of reach";
    return fail(s.str());
  }
  q << q1, q2, q3, 0, 0, 0;
  robot::Kinematics k;
  robot::forward_kinematics(m, q, k);
  const robot::Mat3 W = m.joints[3].origin.R.transpose() * k.frame[2].R.transpose() * R6;
  const double sb = std::hypot(W(0, 2), W(1, 2));
  double a, b, c;
  if (sb < 1e-12) {
    a = 0.0;
    b = W(2, 2) > 0 ? 0.0 : M_PI;
    c = W(2, 2) > 0 ? std::atan2(W(1, 0), W(0, 0)) : std::atan2(W(1, 0), -W(0, 0));
  } else {
    a = std::atan2(W(1, 2), W(0, 2));
    b = std::atan2(sb, W(2, 2));
    c = std::atan2(W(2, 1), -W(2, 0));
    if (std::fabs(a) > M_PI / 2) {
      a = wrap(a + M_PI);
      b = -b;
      c = wrap(c + M_PI);
    }
  }
  q[3] = a;
  q[4] = b;
  q[5] = c;
  robot::forward_kinematics(m, q, k);
  const robot::Vec3 got = task == Task::Pose ? k.tool.p : k.wrist_center;
  const double ep = (got - position).norm(), eR = (k.tool.R - R_tool).norm();
  if (ep > 1e-9 || eR > 1e-9) {
    std::ostringstream s;
    s << "initial pose: forward kinematics misses the requested pose by " << ep << " m, " << eR
      << " in rotation (the ZYZ wrist reading does not fit this model)";
    return fail(s.str());
  }
  return true;
}

robot::Vec3 offset_from_circle(const robot::Vec3& p, double offset) {
  const double r = std::hypot(p.x(), p.y());
  if (r == 0.0) return p;
  const double s = (r + offset) / r;
  return robot::Vec3(p.x() * s, p.y() * s, p.z());
}

}  // namespace hdrac::control
