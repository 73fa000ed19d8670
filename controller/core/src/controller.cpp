#include <hdrac/control/controller.hpp>
#include <hdrac/control/damping.hpp>
#include <hdrac/control/dddlsm.hpp>
#include <hdrac/control/law.hpp>
#include <hdrac/control/orientation.hpp>

#include <algorithm>
#include <cmath>
#include <sstream>

namespace hdrac::control {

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
    : model_(std::move(model)),
      config_(config),
      gravity_(gravity),
      limits_(JointLimits::of(model_)),
      inertia_(InertiaBound::of(model_)) {
  const std::string why = validate(model_, config_, gravity_);
  if (!why.empty()) throw ConfigError(why);
}

Status Controller::step(const Input& in, Output& out) const noexcept {
  out = Output();
  Vec4 q_d;
  if (check_input(in, q_d) != Status::Ok) return Status::BadInput;
  robot::Kinematics k;
  robot::forward_kinematics(model_, in.q, k);
  TaskKinematics t;
  t.tool_p = k.tool.p;
  t.tool_R = k.tool.R;
  t.wrist_center = k.wrist_center;
  t.R03 = k.frame[2].R;
  t.R05 = k.frame[4].R;
  if (config_.task == Task::Pose) {
    robot::tool_jacobian(model_, k, t.J);
    robot::tool_jdot_qdot(model_, k, in.qd, t.jdqd);
  } else {
    robot::Mat36 Jw;
    robot::wrist_jacobian(model_, k, Jw);
    t.J.topLeftCorner<3, 3>() = Jw.leftCols<3>();
    Vec3 jdqd;
    robot::wrist_jdot_qdot(model_, k, in.qd, jdqd);
    t.jdqd.head<3>() = jdqd;
  }
  Diagnostics& d = out.diag;
  d.ee_position = k.tool.p;
  d.ee_orientation = robot::quaternion_from_rotation(k.tool.R);
  d.wrist_center = k.wrist_center;
  Vec6 qdd;
  if (config_.limits == Limits::Ignore) {
    const Status s = task_law(model_, config_, in, q_d, t, qdd, d);
    return finish_tick(s, qdd, robot::inverse_dynamics(model_, k, in.qd, qdd, gravity_), out);
  }
  // controller.limits: scale. The law's own command, when it keeps every limit, is sent as is (one Newton-Euler
  // call, as above); otherwise its parts are scaled (limits.hpp).
  LawParts parts;
  const Status s = task_law(model_, config_, in, q_d, t, qdd, d, &parts);
  const Vec6 tau_law = robot::inverse_dynamics(model_, k, in.qd, qdd, gravity_);
  const double dt = config_.period;
  Approach ap;
  if (s == Status::Ok && (config_.scheme == Scheme::HDRAC || config_.scheme == Scheme::DRRAC))
    ap = approach_direction(model_, k, config_.task == Task::Pose ? 6 : 3, parts.sigma_n, parts.u_n, parts.v_n);
  // f and M r only when needed: the bound is evaluated only where the command approaches the singularity
  // faster than a lower bound of y_max from the model's inertia bound (approach_bound_below) allows.
  Vec6 f;
  bool have_f = false, have_tau_r = false;
  const auto need_f = [&] {
    if (!have_f) f = robot::inverse_dynamics(model_, k, in.qd, Vec6::Zero(), gravity_);
    have_f = true;
  };
  const auto bound_can_bind = [&](double y) {
    if (!ap.active || !(y > 0.0)) return false;
    need_f();
    if (y <= approach_bound_below(limits_, f, ap, inertia_)) return false;
    ap.tau_r = robot::inverse_dynamics(model_, k, Vec6::Zero(), ap.r, Vec3::Zero());
    have_tau_r = true;
    return true;
  };
  if (within_limits(limits_, dt, in.qd, qdd, tau_law)) {
    const double y = ap.active ? -ap.r.dot(in.qd + dt * qdd) : 0.0;
    bool keeps = true;
    if (bound_can_bind(y)) {
      d.limits.approach_bound = approach_bound(limits_, f, ap);
      d.limits.approach_speed = y;
      keeps = y <= d.limits.approach_bound;
    }
    if (keeps) {
      for (int i = 0; i < robot::kDof; ++i)
        if (std::fabs(in.qd[i]) > limits_.velocity[i]) d.limits.speed_exceeded = true;
      return finish_tick(s, qdd, tau_law, out);
    }
  }
  need_f();
  if (ap.active && !have_tau_r) {
    // The bound can bind only if some share of the parts moves toward the singularity faster than its lower
    // bound: the largest y over factors in [0, 1] (the approach brake only lowers it).
    double y_top = -ap.r.dot(in.qd);
    for (const Vec6& p : parts.qdd) y_top += dt * std::max(0.0, -ap.r.dot(p));
    ap.active = bound_can_bind(y_top);
  }
  Vec6 tau_part[kLimitParts];
  for (int i = 0; i < kLimitParts - 1; ++i)
    tau_part[i] = (parts.qdd[i].array() == 0.0).all()
                      ? Vec6::Zero()
                      : robot::inverse_dynamics(model_, k, Vec6::Zero(), parts.qdd[i], Vec3::Zero());
  // the pull's torque by linearity: tau_law = f + sum_k M qdd_k
  tau_part[kLimitParts - 1] = (parts.qdd[kLimitParts - 1].array() == 0.0).all()
                                  ? Vec6::Zero()
                                  : Vec6(tau_law - f - tau_part[0] - tau_part[1]);
  Vec6 tau;
  scale_to_limits(limits_, dt, in.qd, f, parts.qdd, tau_part, qdd, tau, d.limits, &ap);
  return finish_tick(s, qdd, tau, out);
}

}  // namespace hdrac::control
