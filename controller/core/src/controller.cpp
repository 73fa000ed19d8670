#include <hdrac/control/controller.hpp>
#include <hdrac/control/damping.hpp>
#include <hdrac/control/dddlsm.hpp>
#include <hdrac/control/orientation.hpp>

#include <algorithm>
#include <cmath>
#include <sstream>

namespace hdrac::control {
namespace {

template <typename D>
bool finite(const Eigen::MatrixBase<D>& m) {
  return m.allFinite();
}

// The law's damping and velocity-rate settings of one tick.
struct LawResult {
  double sigma_min = 0, rho = 0, rho_M = 0, rho_N = 0, rho_S5 = 0, rho_r = 0;
  bool singular = false;
};

double scheme_rho_r(Scheme s, double sigma_min, const ControllerConfig& c) {
  switch (s) {
    case Scheme::HDRAC: return velocity_damping_rate(sigma_min, c.period, c.delta);
    // DRRAC (31) read as damping the next-sample velocity qd + dt qdd*: HDRAC with rho_r = 1/dt everywhere.
    case Scheme::DRRAC: return 1.0 / c.period;
    case Scheme::RAC:
    case Scheme::DARAC: return 0.0;
  }
  return 0.0;
}

// svd / dlsm: qdd = sum_i [s_i/(s_i^2+r_i^2) (u_i^T a) - rho_r r_i^2/(s_i^2+r_i^2) (v_i^T qd)] v_i,
// i.e. (23) with each direction's own rho (svd) or one rho (dlsm); RAC has r_i = 0, rho_r = 0.
template <int n>
LawResult svd_law(const ControllerConfig& c, const Eigen::JacobiSVD<Eigen::Matrix<double, n, n>>& svd,
                  const Eigen::Matrix<double, n, 1>& a, const Eigen::Matrix<double, n, 1>& qd,
                  Eigen::Matrix<double, n, 1>& qdd) {
  LawResult r;
  const auto& s = svd.singularValues();
  r.sigma_min = s[n - 1];
  const bool damped = c.scheme != Scheme::RAC;
  const double rho_min = damped ? damping_factor(c.damping, c.damping_params, r.sigma_min) : 0.0;
  r.rho = r.rho_M = rho_min;
  r.rho_r = scheme_rho_r(c.scheme, r.sigma_min, c);
  if (!damped && !(r.sigma_min >= kRacSingularTolerance)) {
    r.singular = true;
    return r;
  }
  const auto& U = svd.matrixU();
  const auto& V = svd.matrixV();
  qdd.setZero();
  for (int i = 0; i < n; ++i) {
    double rho_i = 0.0;
    if (damped) rho_i = c.variant == Variant::SVD ? damping_factor(c.damping, c.damping_params, s[i]) : rho_min;
    const double coef = damped_inverse(s[i], rho_i) * U.col(i).dot(a) -
                        r.rho_r * damped_share(s[i], rho_i) * V.col(i).dot(qd);
    qdd += coef * V.col(i);
  }
  return r;
}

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

void copy_singular_values(const double* s, int n, Diagnostics& d) {
  for (int i = 0; i < 6; ++i) d.singular_values[i] = i < n ? s[i] : 0.0;
}

}  // namespace

const char* to_string(Status s) {
  switch (s) {
    case Status::Ok: return "ok";
    case Status::BadInput: return "bad input (non-finite value or zero quaternion)";
    case Status::Singular: return "singular Jacobian (RAC)";
    case Status::OrientationUndefined: return "orientation error undefined (tan(theta/2) at theta = pi)";
    case Status::NonFiniteOutput: return "non-finite command";
  }
  return "unknown";
}

std::string validate(const robot::Model& m, const ControllerConfig& c, const Vec3& gravity) {
  std::ostringstream e;
  auto positive = [](double x) { return std::isfinite(x) && x > 0.0; };
  if (!positive(c.period)) e << "controller.period must be a positive number of seconds (got " << c.period << ")";
  else if (!positive(c.kp)) e << "controller.kp must be positive (got " << c.kp << ")";
  else if (!positive(c.kd)) e << "controller.kd must be positive (got " << c.kd << ")";
  else if (!positive(c.delta)) e << "controller.delta must be positive (got " << c.delta << ")";
  else if (!positive(c.damping_params.s5_scale))
    e << "controller.damping_params.s5_scale must be positive (got " << c.damping_params.s5_scale << ")";
  else if (c.watchdog_periods < 1) e << "controller.watchdog_periods must be at least 1 (got " << c.watchdog_periods << ")";
  else if (!gravity.allFinite()) e << "gravity must be finite";
  if (!e.str().empty()) return e.str();
  const struct { const char* name; const DampingShape& s; } shapes[] = {
      {"rho1", c.damping_params.rho1}, {"rho2", c.damping_params.rho2},
      {"rho3", c.damping_params.rho3}, {"rho4", c.damping_params.rho4}};
  for (const auto& sh : shapes) {
    if (!(std::isfinite(sh.s.rho_max) && sh.s.rho_max >= 0.0))
      return std::string("controller.damping_params.") + sh.name + ".rho_max must be >= 0";
    if (!positive(sh.s.epsilon)) return std::string("controller.damping_params.") + sh.name + ".epsilon must be > 0";
  }
  if (c.variant == Variant::DDDLSM && !m.puma.valid)
    return "variant dddlsm needs the PUMA 560 shape of Figure 3 (Table I); model '" + m.name + "' (" + m.source +
           ") lacks it: use svd or dlsm";
  if (c.task == Task::Position) {
    // The position task moves the wrist centre with joints 1-3 only: it needs a wrist centre that joints 4-6
    // do not move.
    const Vec6 probes[] = {(Vec6() << 0.1, -0.7, 0.9, 0.3, 0.8, -0.4).finished(),
                           (Vec6() << -1.2, 0.4, -0.3, 2.1, -1.3, 1.7).finished()};
    for (const Vec6& q : probes) {
      robot::Kinematics k;
      robot::forward_kinematics(m, q, k);
      robot::Mat36 Jw;
      robot::wrist_jacobian(m, k, Jw);
      if (Jw.rightCols<3>().norm() > 1e-9 * (1.0 + Jw.leftCols<3>().norm()))
        return "task position needs a wrist centre that joints 4-6 do not move; model '" + m.name + "' (" +
               m.source + ") has none: use task pose";
    }
  }
  return {};
}

Controller::Controller(robot::Model model, const ControllerConfig& config, const Vec3& gravity)
    : model_(std::move(model)), config_(config), gravity_(gravity) {
  const std::string why = validate(model_, config_, gravity_);
  if (!why.empty()) throw ConfigError(why);
}

Status Controller::step(const Input& in, Output& out) const noexcept {
  const ControllerConfig& c = config_;
  out = Output();
  Diagnostics& d = out.diag;
  if (!(finite(in.q) && finite(in.qd) && finite(in.target_position) && finite(in.target_orientation) &&
        finite(in.desired_velocity) && finite(in.desired_acceleration) && finite(in.hold_q456)))
    return Status::BadInput;
  const double qn = in.target_orientation.norm();
  if (!(qn > 1e-9)) return Status::BadInput;
  const Vec4 q_d = in.target_orientation / qn;

  robot::Kinematics k;
  robot::forward_kinematics(model_, in.q, k);
  d.ee_position = k.tool.p;
  d.ee_orientation = robot::quaternion_from_rotation(k.tool.R);
  d.wrist_center = k.wrist_center;
  d.target_position = in.target_position;
  d.target_orientation = q_d;
  robot::Singularity sg;
  if (model_.puma.valid) sg = robot::singularity(model_.puma, in.q);
  d.M = sg.M;
  d.N = sg.N;
  d.S5 = sg.S5;

  Vec6 qdd = Vec6::Zero();
  LawResult law;
  Status status = Status::Ok;
  const bool dd = c.variant == Variant::DDDLSM;

  if (c.task == Task::Pose) {
    d.task_dof = 6;
    d.controlled_point = k.tool.p;
    Mat6 J;
    robot::tool_jacobian(model_, k, J);
    Vec6 jdqd;
    robot::tool_jdot_qdot(model_, k, in.qd, jdqd);
    const Vec6 v = J * in.qd;
    Vec6 eps;
    eps.head<3>() = in.target_position - k.tool.p;
    eps.tail<3>().setZero();
    double theta = 0.0;
    if (in.use_orientation) {
      const Mat3 R_d = robot::rotation_from_quaternion(q_d);
      Vec3 e;
      if (!orientation_error(c.orientation_error, k.tool.R, R_d, e, theta)) status = Status::OrientationUndefined;
      eps.tail<3>() = e;
      d.orientation_error = theta;
    }
    const Vec6 a = in.desired_acceleration + c.kd * (in.desired_velocity - v) + c.kp * eps - jdqd;
    const Eigen::JacobiSVD<Mat6> svd(J, Eigen::ComputeFullU | Eigen::ComputeFullV);
    copy_singular_values(svd.singularValues().data(), 6, d);
    if (dd) {
      law = dd_settings(c, sg, true);
      if (!law.singular) {
        Vec6 abar;
        abar.head<3>() = k.frame[2].R.transpose() * (a.head<3>() + law.rho_r * v.head<3>());
        abar.tail<3>() = k.frame[4].R.transpose() * (a.tail<3>() + law.rho_r * v.tail<3>());
        Vec6 xi;
        dddlsm_solve_pose(model_.puma, in.q, abar, {law.rho_M, law.rho_N, law.rho_S5}, xi);
        qdd = xi - law.rho_r * in.qd;
      }
    } else {
      law = svd_law<6>(c, svd, a, in.qd, qdd);
    }
    const Mat6 A = J.transpose() * J + law.rho * law.rho * Mat6::Identity();
    d.lyapunov = 0.5 * c.kp * eps.head<3>().squaredNorm() +
                 (in.use_orientation ? c.kp * orientation_potential(c.orientation_error, theta) : 0.0) +
                 0.5 * in.qd.dot(A * in.qd);
  } else {
    d.task_dof = 3;
    d.controlled_point = k.wrist_center;
    robot::Mat36 Jw;
    robot::wrist_jacobian(model_, k, Jw);
    const Mat3 J = Jw.leftCols<3>();
    Vec3 jdqd;
    robot::wrist_jdot_qdot(model_, k, in.qd, jdqd);
    const Vec3 qd3 = in.qd.head<3>();
    const Vec3 v = J * qd3;
    const Vec3 eps = in.target_position - k.wrist_center;
    const Vec3 a = in.desired_acceleration.head<3>() + c.kd * (in.desired_velocity.head<3>() - v) + c.kp * eps - jdqd;
    const Eigen::JacobiSVD<Mat3> svd(J, Eigen::ComputeFullU | Eigen::ComputeFullV);
    copy_singular_values(svd.singularValues().data(), 3, d);
    Vec3 qdd3 = Vec3::Zero();
    if (dd) {
      law = dd_settings(c, sg, false);
      if (!law.singular) {
        const Vec3 abar = k.frame[2].R.transpose() * (a + law.rho_r * v);
        Vec3 xi;
        dddlsm_solve_position(model_.puma, in.q, abar, {law.rho_M, law.rho_N, 0.0}, xi);
        qdd3 = xi - law.rho_r * qd3;
      }
    } else {
      law = svd_law<3>(c, svd, a, qd3, qdd3);
    }
    qdd.head<3>() = qdd3;
    qdd.tail<3>() = c.kp * (in.hold_q456 - in.q.tail<3>()) - c.kd * in.qd.tail<3>();
    const Mat3 A = J.transpose() * J + law.rho * law.rho * Mat3::Identity();
    d.lyapunov = 0.5 * c.kp * eps.squaredNorm() + 0.5 * qd3.dot(A * qd3);
  }
  d.position_error = (in.target_position - d.controlled_point).norm();
  d.sigma_min = law.sigma_min;
  d.rho = law.rho;
  d.rho_M = law.rho_M;
  d.rho_N = law.rho_N;
  d.rho_S5 = law.rho_S5;
  d.rho_r = law.rho_r;

  if (law.singular) status = Status::Singular;
  if (status == Status::Ok && !finite(qdd)) status = Status::NonFiniteOutput;
  if (status != Status::Ok) qdd = -c.kd * in.qd;  // brake
  Vec6 tau = robot::inverse_dynamics(model_, in.q, in.qd, qdd, gravity_);
  if (!finite(tau)) {
    status = Status::NonFiniteOutput;
    qdd.setZero();
    tau.setZero();
  }
  out.qdd = qdd;
  out.tau = tau;
  d.qdd = qdd;
  d.torque = tau;
  return status;
}

}  // namespace hdrac::control
