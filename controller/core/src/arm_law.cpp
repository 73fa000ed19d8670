// The law of an N-joint arm (svd, dlsm): the tool point (position task) or the tool frame (pose task) by
// every joint, the null space of a redundant task damped as a degenerated direction (svd_law.hpp).
#include <hdrac/control/law.hpp>
#include <hdrac/control/orientation.hpp>

#include "svd_law.hpp"

namespace hdrac::control {
namespace {

// qdd* of the m-row task (J, eps, Jdot qdot) and its part of the Lyapunov function (32); with parts, qdd*'s
// brake and pull parts instead (law.hpp).
template <int m, int N>
detail::LawResult damped_task(const ControllerConfig& c, const InputN<N>& in, const Eigen::Matrix<double, m, N>& J,
                              const Eigen::Matrix<double, m, 1>& eps, const Eigen::Matrix<double, m, 1>& jdqd,
                              const ArmKinematics<N>& ak, robot::VecOf<N>& qdd, DiagnosticsN<N>& d,
                              LawPartsN<N>* parts) {
  using TaskVec = Eigen::Matrix<double, m, 1>;
  const TaskVec v = J * in.qd;
  const Eigen::JacobiSVD<Eigen::Matrix<double, m, N>> svd(J, Eigen::ComputeFullU | Eigen::ComputeFullV);
  detail::copy_singular_values(svd.singularValues().data(), detail::SvdLaw<m, N>::k, d.singular_values);
  const detail::SvdLaw<m, N> sl(c, svd, true);
  constexpr int k = detail::SvdLaw<m, N>::k;
  detail::LawResult r = sl.r;
  if (c.arrival_rate && c.scheme == Scheme::HDRAC && ak.jdot_along) {
    const robot::VecOf<N> v_n = svd.matrixV().col(k - 1);
    Vec6 jv;
    ak.jdot_along(ak.jdot_ctx, v_n, jv);
    r.rho_r = detail::arrival_rho_r(r.rho_r, c.period, svd.singularValues()[k - 1],
                                    svd.matrixU().col(k - 1).dot(jv.template head<m>()), v_n.dot(in.qd));
  }
  if (parts) {
    parts->sigma_n = svd.singularValues()[k - 1];
    parts->u_n.template head<m>() = svd.matrixU().col(k - 1);
    parts->v_n = svd.matrixV().col(k - 1);
  }
  if (!r.singular && !parts) {
    const TaskVec a = in.desired_acceleration.template head<m>() +
                      c.kd * (in.desired_velocity.template head<m>() - v) + c.kp * eps - jdqd;
    sl.solve(a, in.qd, r.rho_r, qdd, sl.rho_r_null);
  } else if (!r.singular) {
    const TaskVec a_brake = -(c.kd * v) - jdqd;
    sl.solve(a_brake, in.qd, r.rho_r, parts->qdd[kBrake], sl.rho_r_null);
    const TaskVec a_pull =
        in.desired_acceleration.template head<m>() + c.kd * in.desired_velocity.template head<m>() + c.kp * eps;
    sl.solve(a_pull, in.qd, 0.0, parts->qdd[kPull]);
    if (c.position_resolve) {
      parts->task_dof = m;
      parts->J.template topRows<m>() = J;
      parts->a_task[kBrake].template head<m>() = a_brake;
      parts->a_task[kPull].template head<m>() = a_pull;
      parts->rho_r0 = sl.rho_r_null;
    }
  }
  const robot::MatOf<N> A = J.transpose() * J + r.rho * r.rho * robot::MatOf<N>::Identity();
  d.lyapunov = 0.5 * c.kp * eps.template head<3>().squaredNorm() + 0.5 * in.qd.dot(A * in.qd);
  return r;
}

}  // namespace

template <int N>
Status arm_task_law(const ControllerConfig& c, const InputN<N>& in, const Vec4& q_d, const ArmKinematics<N>& k,
                    robot::VecOf<N>& qdd, DiagnosticsN<N>& d, LawPartsN<N>* parts) noexcept {
  d.target_position = in.target_position;
  d.target_orientation = q_d;
  d.controlled_point = k.tool_p;
  qdd.setZero();
  if (parts) *parts = LawPartsN<N>();
  Status status = Status::Ok;
  detail::LawResult law;
  const Vec3 ep = in.target_position - k.tool_p;
  if (c.task == Task::Pose) {
    d.task_dof = 6;
    Vec6 eps;
    eps.head<3>() = ep;
    eps.tail<3>().setZero();
    double theta = 0.0;
    if (in.use_orientation) {
      Vec3 e;
      if (!orientation_error(c.orientation_error, k.tool_R, robot::rotation_from_quaternion(q_d), e, theta))
        status = Status::OrientationUndefined;
      eps.tail<3>() = e;
      d.orientation_error = theta;
    }
    law = damped_task<6, N>(c, in, k.J, eps, k.jdqd, k, qdd, d, parts);
    if (in.use_orientation) d.lyapunov += c.kp * orientation_potential(c.orientation_error, theta);
  } else {
    d.task_dof = 3;
    const robot::PointJacobianOf<N> J = k.J.template topRows<3>();
    law = damped_task<3, N>(c, in, J, ep, Vec3(k.jdqd.template head<3>()), k, qdd, d, parts);
  }
  d.position_error = ep.norm();
  return detail::close_law(status, law, c, in.qd, qdd, parts, d);
}

template Status arm_task_law<6>(const ControllerConfig&, const InputN<6>&, const Vec4&, const ArmKinematics<6>&,
                                robot::Vec6&, DiagnosticsN<6>&, LawPartsN<6>*) noexcept;
template Status arm_task_law<7>(const ControllerConfig&, const InputN<7>&, const Vec4&, const ArmKinematics<7>&,
                                robot::Vec7&, DiagnosticsN<7>&, LawPartsN<7>*) noexcept;

}  // namespace hdrac::control
