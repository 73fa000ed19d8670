// Kinematics of the 6-joint model (the 7-joint instantiation is in kinematics7.cpp), and the PUMA's
// J^s and the quaternion conversions.
#include "kinematics_impl.hpp"

namespace hdrac::robot {

HDRAC_KINEMATICS(6)

void jacobian_s(const Kinematics& k, const Mat6& J, Mat6& Js) {
  Js.topRows<3>() = k.frame[2].R.transpose() * J.topRows<3>();
  Js.bottomRows<3>() = k.frame[4].R.transpose() * J.bottomRows<3>();
}

Eigen::Vector4d quaternion_from_rotation(const Mat3& R) {
  Eigen::Quaterniond q(R);
  q.normalize();
  if (q.w() < 0) q.coeffs() = -q.coeffs();
  return {q.w(), q.x(), q.y(), q.z()};
}

Mat3 rotation_from_quaternion(const Eigen::Vector4d& wxyz) {
  return Eigen::Quaterniond(wxyz[0], wxyz[1], wxyz[2], wxyz[3]).normalized().toRotationMatrix();
}

}  // namespace hdrac::robot
