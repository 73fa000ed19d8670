#include <hdrac/control/damping.hpp>
#include <hdrac/control/dddlsm.hpp>
#include <hdrac/control/law.hpp>
#include <hdrac/control/orientation.hpp>
#include <hdrac/control/singular.hpp>

#include "svd_law.hpp"

#include <algorithm>
#include <cmath>

namespace hdrac::control {
namespace {

using detail::copy_singular_values;
using detail::LawResult;
using detail::scheme_rho_r;
using detail::SvdLaw;

DirectionDamping direction_damping(const ControllerConfig& c, const robot::Singularity& sg, bool with_s5) {
  DirectionDamping d;
  if (c.scheme == Scheme::RAC) return d;
  d.rho_M = damping_factor(c.damping, c.damping_params, sg.M);
  d.rho_N = damping_factor(c.damping, c.damping_params, sg.N);
  d.rho_S5 = with_s5 ? damping_factor_s5(c.damping, c.damping_params, sg.S5) : 0.0;
  return d;
}

LawResult dd_settings(const ControllerConfig& c, const robot::Singularity& sg, bool with_s5) {
  LawResult r;
  r.sigma_min = std::min(std::fabs(sg.M), std::fabs(sg.N));
  if (with_s5) r.sigma_min = std::min(r.sigma_min, std::fabs(sg.S5));
  const DirectionDamping d = direction_damping(c, sg, with_s5);
  r.rho_M = d.rho_M;
  r.rho_N = d.rho_N;
  r.rho_S5 = d.rho_S5;
  r.rho = std::max(d.rho_M, std::max(d.rho_N, d.rho_S5));
  r.rho_r = scheme_rho_r(c.scheme, r.sigma_min, c);
  r.singular = c.scheme == Scheme::RAC && !(r.sigma_min >= kRacSingularTolerance);
  return r;
}

// controller.arrival_rate on the svd/dlsm settings r: u_n, v_n the smallest direction's singular vectors (the
// position task's in their first three entries, the rest 0)
LawResult with_arrival_rate(const ControllerConfig& c, const TaskKinematics& k, LawResult r, const Vec6& u_n,
                            const Vec6& v_n, const Vec6& qd) {
  if (!(c.arrival_rate && c.scheme == Scheme::HDRAC && k.jdot_along)) return r;
  Vec6 jv;
  k.jdot_along(k.jdot_ctx, v_n, jv);
  r.rho_r = detail::arrival_rho_r(r.rho_r, c.period, r.sigma_min, u_n.dot(jv), v_n.dot(qd));
  return r;
}

// the schemes whose scale mode bounds the approach to the singularity (Controller::step)
bool has_rate_brake(Scheme s) { return s == Scheme::HDRAC || s == Scheme::DRRAC; }

}  // namespace

template <int N>
Status check_input(const InputN<N>& in, Vec4& q_d) noexcept {
  if (!(in.q.allFinite() && in.qd.allFinite() && in.target_position.allFinite() &&
        in.target_orientation.allFinite() && in.desired_velocity.allFinite() &&
        in.desired_acceleration.allFinite() && in.hold_q456.allFinite()))
    return Status::BadInput;
  const double qn = in.target_orientation.norm();
  if (!(qn > 1e-9)) return Status::BadInput;
  q_d = in.target_orientation / qn;
  return Status::Ok;
}

Status task_law(const robot::Model& m, const ControllerConfig& c, const Input& in, const Vec4& q_d,
                const TaskKinematics& k, Vec6& qdd, Diagnostics& d, LawParts* parts) noexcept {
  d.target_position = in.target_position;
  d.target_orientation = q_d;
  robot::Singularity sg;
  if (m.puma.valid) sg = robot::singularity(m.puma, in.q);
  d.M = sg.M;
  d.N = sg.N;
  d.S5 = sg.S5;

  qdd = Vec6::Zero();
  if (parts) *parts = LawParts();
  LawResult law;
  Status status = Status::Ok;
  const bool dd = c.variant == Variant::DDDLSM;

  if (c.task == Task::Pose) {
    d.task_dof = 6;
    d.controlled_point = k.tool_p;
    const Mat6& J = k.J;
    const Vec6 v = J * in.qd;
    Vec6 eps;
    eps.head<3>() = in.target_position - k.tool_p;
    eps.tail<3>().setZero();
    double theta = 0.0;
    if (in.use_orientation) {
      const Mat3 R_d = robot::rotation_from_quaternion(q_d);
      Vec3 e;
      if (!orientation_error(c.orientation_error, k.tool_R, R_d, e, theta)) status = Status::OrientationUndefined;
      eps.tail<3>() = e;
      d.orientation_error = theta;
    }
    Eigen::JacobiSVD<Mat6> svd;  // svd and dlsm only
    if (!dd) {
      svd.compute(J, Eigen::ComputeFullU | Eigen::ComputeFullV);
      copy_singular_values(svd.singularValues().data(), 6, d.singular_values);
      if (parts) {
        parts->sigma_n = svd.singularValues()[5];
        parts->u_n = svd.matrixU().col(5);
        parts->v_n = svd.matrixV().col(5);
      }
    } else if (parts && has_rate_brake(c.scheme)) {
      // dddlsm: the status's singular values are deferred (deferred_singular_values); the bound's direction
      // with Table I's |det J| = |M N S5|
      parts->direction_fallback =
          !smallest_singular_6x6(J, std::fabs(sg.M * sg.N * sg.S5), parts->sigma_n, parts->u_n, parts->v_n);
    }
    const SvdLaw<6> sl(c, svd, !dd);
    if (dd) law = dd_settings(c, sg, true);
    else law = with_arrival_rate(c, k, sl.r, svd.matrixU().col(5), Vec6(svd.matrixV().col(5)), in.qd);
    // (44)-(52): qdd = xi - rho_r qd with xi the degenerated-direction solve of abar = Js-frame (a + rho_r v)
    const auto solve = [&](const Vec6& a, double rho_r, Vec6& out) {
      if (dd) {
        Vec6 abar;
        abar.head<3>() = k.R03.transpose() * (a.head<3>() + rho_r * v.head<3>());
        abar.tail<3>() = k.R05.transpose() * (a.tail<3>() + rho_r * v.tail<3>());
        Vec6 xi;
        dddlsm_solve_pose(m.puma, in.q, abar, {law.rho_M, law.rho_N, law.rho_S5}, xi);
        out = xi - rho_r * in.qd;
      } else {
        sl.solve(a, in.qd, rho_r, out);
      }
    };
    if (!law.singular) {
      if (!parts) {
        const Vec6 a = in.desired_acceleration + c.kd * (in.desired_velocity - v) + c.kp * eps - k.jdqd;
        solve(a, law.rho_r, qdd);
      } else {
        const Vec6 a_brake = -(c.kd * v) - k.jdqd;
        solve(a_brake, law.rho_r, parts->qdd[kBrake]);
        const Vec6 a_pull = in.desired_acceleration + c.kd * in.desired_velocity + c.kp * eps;
        solve(a_pull, 0.0, parts->qdd[kPull]);
        if (c.position_resolve) {
          parts->task_dof = 6;
          parts->J = J;
          parts->a_task[kBrake] = a_brake;
          parts->a_task[kPull] = a_pull;
        }
      }
    }
    const Mat6 A = J.transpose() * J + law.rho * law.rho * Mat6::Identity();
    d.lyapunov = 0.5 * c.kp * eps.head<3>().squaredNorm() +
                 (in.use_orientation ? c.kp * orientation_potential(c.orientation_error, theta) : 0.0) +
                 0.5 * in.qd.dot(A * in.qd);
  } else {
    d.task_dof = 3;
    d.controlled_point = k.wrist_center;
    const Mat3 J = k.J.topLeftCorner<3, 3>();
    const Vec3 jdqd = k.jdqd.head<3>();
    const Vec3 qd3 = in.qd.head<3>();
    const Vec3 v = J * qd3;
    const Vec3 eps = in.target_position - k.wrist_center;
    Eigen::JacobiSVD<Mat3> svd;  // svd and dlsm only
    if (!dd) {
      svd.compute(J, Eigen::ComputeFullU | Eigen::ComputeFullV);
      copy_singular_values(svd.singularValues().data(), 3, d.singular_values);
      if (parts) {
        parts->sigma_n = svd.singularValues()[2];
        parts->u_n.head<3>() = svd.matrixU().col(2);
        parts->v_n.head<3>() = svd.matrixV().col(2);
      }
    } else {
      // dddlsm: closed form, with Table I's |det J| = |M N|
      Vec3 s, u, w;
      const bool vectors = parts && has_rate_brake(c.scheme);
      singular_values_3x3(J, std::fabs(sg.M * sg.N), s, vectors ? &u : nullptr, vectors ? &w : nullptr);
      copy_singular_values(s.data(), 3, d.singular_values);
      if (vectors) {
        parts->sigma_n = s[2];
        parts->u_n.head<3>() = u;
        parts->v_n.head<3>() = w;
      }
    }
    const SvdLaw<3> sl(c, svd, !dd);
    if (dd) law = dd_settings(c, sg, false);
    else {
      Vec6 v_n = Vec6::Zero(), u_n = Vec6::Zero();
      v_n.head<3>() = svd.matrixV().col(2);
      u_n.head<3>() = svd.matrixU().col(2);
      law = with_arrival_rate(c, k, sl.r, u_n, v_n, in.qd);
    }
    const auto solve = [&](const Vec3& a, double rho_r, Vec3& out) {
      if (dd) {
        const Vec3 abar = k.R03.transpose() * (a + rho_r * v);
        Vec3 xi;
        dddlsm_solve_position(m.puma, in.q, abar, {law.rho_M, law.rho_N, 0.0}, xi);
        out = xi - rho_r * qd3;
      } else {
        sl.solve(a, qd3, rho_r, out);
      }
    };
    // joints 4-6: a PD on the hold posture with the task's gains
    const Vec3 hold = c.kp * (in.hold_q456 - in.q.tail<3>()) - c.kd * in.qd.tail<3>();
    if (!parts) {
      Vec3 qdd3 = Vec3::Zero();
      if (!law.singular) {
        const Vec3 a = in.desired_acceleration.head<3>() + c.kd * (in.desired_velocity.head<3>() - v) + c.kp * eps - jdqd;
        solve(a, law.rho_r, qdd3);
      }
      qdd.head<3>() = qdd3;
      qdd.tail<3>() = hold;
    } else {
      parts->qdd[kHold].tail<3>() = hold;
      if (!law.singular) {
        Vec3 brake, pull;
        const Vec3 a_brake = -(c.kd * v) - jdqd;
        solve(a_brake, law.rho_r, brake);
        const Vec3 a_pull = in.desired_acceleration.head<3>() + c.kd * in.desired_velocity.head<3>() + c.kp * eps;
        solve(a_pull, 0.0, pull);
        parts->qdd[kBrake].head<3>() = brake;
        parts->qdd[kPull].head<3>() = pull;
        if (c.position_resolve) {
          parts->task_dof = 3;
          parts->J.topLeftCorner<3, 3>() = J;
          parts->a_task[kBrake].head<3>() = a_brake;
          parts->a_task[kPull].head<3>() = a_pull;
        }
      }
    }
    const Mat3 A = J.transpose() * J + law.rho * law.rho * Mat3::Identity();
    d.lyapunov = 0.5 * c.kp * eps.squaredNorm() + 0.5 * qd3.dot(A * qd3);
  }
  d.position_error = (in.target_position - d.controlled_point).norm();
  return detail::close_law(status, law, c, in.qd, qdd, parts, d);
}

bool singular_values_deferred(const ControllerConfig& c) noexcept {
  return c.variant == Variant::DDDLSM && c.task == Task::Pose;
}

void deferred_singular_values(const robot::Model& m, const Vec6& q, double (&singular_values)[6]) noexcept {
  robot::Kinematics k;
  robot::forward_kinematics(m, q, k);
  Mat6 J;
  robot::tool_jacobian(m, k, J);
  const Eigen::JacobiSVD<Mat6> svd(J);
  for (int i = 0; i < 6; ++i) singular_values[i] = svd.singularValues()[i];
}

template <int N>
Status finish_tick(Status s, robot::VecOf<N>& qdd, robot::VecOf<N> tau, OutputN<N>& out) noexcept {
  if (!tau.allFinite()) {
    s = Status::NonFiniteOutput;
    qdd.setZero();
    tau.setZero();
  }
  out.qdd = qdd;
  out.tau = tau;
  out.diag.qdd = qdd;
  out.diag.torque = tau;
  return s;
}

template Status check_input<6>(const InputN<6>&, Vec4&) noexcept;
template Status check_input<7>(const InputN<7>&, Vec4&) noexcept;
template Status finish_tick<6>(Status, robot::Vec6&, robot::Vec6, OutputN<6>&) noexcept;
template Status finish_tick<7>(Status, robot::Vec7&, robot::Vec7, OutputN<7>&) noexcept;

}  // namespace hdrac::control
