#include <hdrac/control/orientation.hpp>

#include <cmath>

namespace hdrac::control {

bool orientation_error(OrientationError kind, const Eigen::Matrix3d& R, const Eigen::Matrix3d& R_d,
                       Eigen::Vector3d& eps, double& theta) {
  // Quaternion (w, v) of R_e = R_d R^T with w >= 0: v = sin(theta/2) u, w = cos(theta/2).
  const Eigen::Matrix3d Re = R_d * R.transpose();
  Eigen::Quaterniond qe(Re);
  qe.normalize();
  double w = qe.w();
  Eigen::Vector3d v = qe.vec();
  if (w < 0.0) {
    w = -w;
    v = -v;
  }
  const double s = v.norm();
  theta = 2.0 * std::atan2(s, w);
  switch (kind) {
    case OrientationError::SinHalf:
      eps = v;
      return true;
    case OrientationError::Sin:
      eps = 2.0 * w * v;
      return true;
    case OrientationError::TanHalf:
      if (!(w > 1e-9)) {  // theta within 2e-9 of pi: tan(theta/2) > 5e8
        eps.setZero();
        return false;
      }
      eps = v / w;
      return true;
    case OrientationError::Theta:
      // theta u = (theta / sin(theta/2)) v; the factor tends to 2/w as s -> 0.
      eps = (s > 1e-12 ? theta / s : 2.0 / w) * v;
      return true;
  }
  eps.setZero();
  return false;
}

double orientation_potential(OrientationError kind, double theta) {
  switch (kind) {
    case OrientationError::Theta: return 0.5 * theta * theta;
    case OrientationError::TanHalf: return -2.0 * std::log(std::fabs(std::cos(0.5 * theta)));
    case OrientationError::Sin: return 1.0 - std::cos(theta);
    case OrientationError::SinHalf: return 2.0 * (1.0 - std::cos(0.5 * theta));
  }
  return 0.0;
}

}  // namespace hdrac::control
