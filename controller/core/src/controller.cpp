#include <hdrac/control/controller.hpp>
#include <hdrac/control/damping.hpp>
#include <hdrac/control/dddlsm.hpp>
#include <hdrac/control/law.hpp>
#include <hdrac/control/orientation.hpp>

#include "part_resolve.hpp"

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

namespace {

// True when joints 4-6 do not move the model's wrist centre (a spherical wrist): the position task then
// moves the wrist centre with joints 1-3.
bool has_fixed_wrist_center(const robot::Model& m) {
  const Vec6 probes[] = {(Vec6() << 0.1, -0.7, 0.9, 0.3, 0.8, -0.4).finished(),
                         (Vec6() << -1.2, 0.4, -0.3, 2.1, -1.3, 1.7).finished()};
  for (const Vec6& q : probes) {
    robot::Kinematics k;
    robot::forward_kinematics(m, q, k);
    robot::Mat36 Jw;
    robot::wrist_jacobian(m, k, Jw);
    if (Jw.rightCols<3>().norm() > 1e-9 * (1.0 + Jw.leftCols<3>().norm())) return false;
  }
  return true;
}

template <int N>
bool wrist_task_of(const robot::ModelN<N>& m, const ControllerConfig& c) {
  if constexpr (N == 6) return c.task == Task::Position && has_fixed_wrist_center(m);
  return false;
}

}  // namespace

template <int N>
std::string validate(const robot::ModelN<N>& m, const ControllerConfig& c, const Vec3& gravity) {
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
  if (c.arrival_rate && c.variant == Variant::DDDLSM)
    return "controller.arrival_rate needs variant svd or dlsm (the smallest singular value's direction)";
  return {};
}

template <int N>
ControllerN<N>::ControllerN(robot::ModelN<N> model, const ControllerConfig& config, const Vec3& gravity)
    : model_(std::move(model)), config_(config), gravity_(gravity) {
  const std::string why = validate(model_, config_, gravity_);
  if (!why.empty()) throw ConfigError(why);
  limits_ = JointLimitsN<N>::of(model_, config_.limits == Limits::Scale && config_.position_limits);
  wrist_task_ = wrist_task_of(model_, config_);
}

namespace {

// controller.limits: scale. The law's own command (qdd, from task_law or arm_task_law with its parts), when it
// keeps every limit, is sent as is (one Newton-Euler call, as with limits ignore); otherwise its parts are
// scaled (limits.hpp). wrist: the position task moves the wrist centre (else the tool point).
template <int N>
Status scaled_tick(const robot::ModelN<N>& model_, const ControllerConfig& config_, const Vec3& gravity_,
                   const JointLimitsN<N>& limits_, const robot::KinematicsN<N>& k, const InputN<N>& in,
                   const Status s, robot::VecOf<N>& qdd, const LawPartsN<N>& parts, bool wrist,
                   OutputN<N>& out) noexcept {
  using Vec = robot::VecOf<N>;
  DiagnosticsN<N>& d = out.diag;
  const Vec tau_law = robot::inverse_dynamics(model_, k, in.qd, qdd, gravity_);
  const double dt = config_.period;
  ApproachN<N> ap;
  if (s == Status::Ok && (config_.scheme == Scheme::HDRAC || config_.scheme == Scheme::DRRAC))
    ap = approach_direction(model_, k, config_.task == Task::Pose ? 6 : 3, parts.sigma_n, parts.u_n, parts.v_n,
                            wrist);
  PositionBoundN<N> pb;
  if (limits_.position)
    position_bound(limits_, dt, in.q, in.qd, robot::inverse_dynamics(model_, k, in.qd, Vec(Vec::Zero()), gravity_),
                   robot::mass_matrix(model_, in.q), pb);
  if (within_limits(limits_, dt, in.qd, qdd, tau_law) && (!limits_.position || within_position(pb, dt, in.qd, qdd))) {
    // the bound is evaluated (f and M r, one pass) only for a command that approaches the singularity
    const double y = ap.active ? -ap.r.dot(in.qd + dt * qdd) : 0.0;
    bool keeps = true;
    if (y > 0.0) {
      Vec f;
      robot::inverse_dynamics_parts(model_, k, in.qd, gravity_, &ap.r, 1, f, &ap.tau_r);
      d.limits.approach_bound = approach_bound(limits_, f, ap);
      d.limits.approach_speed = y;
      keeps = y <= d.limits.approach_bound;
    }
    if (keeps) {
      for (int i = 0; i < N; ++i)
        if (std::fabs(in.qd[i]) > limits_.velocity[i]) d.limits.speed_exceeded = true;
      d.limits.direction_fallback = parts.direction_fallback;
      return finish_tick(s, qdd, tau_law, out);
    }
  }
  if (ap.active) {
    // The bound can bind only if some share of the parts moves toward the singularity: the largest y over
    // factors in [0, 1] (the approach brake only lowers it).
    double y_top = -ap.r.dot(in.qd);
    for (const Vec& p : parts.qdd) y_top += dt * std::max(0.0, -ap.r.dot(p));
    ap.active = y_top > 0.0;
  }
  // f, M hold, M brake and M r in one pass; the pull's torque by linearity: tau_law = f + sum_k M qdd_k
  const Vec in_pass[3] = {parts.qdd[kHold], parts.qdd[kBrake], ap.r};
  Vec f, out_pass[3];
  robot::inverse_dynamics_parts(model_, k, in.qd, gravity_, in_pass, ap.active ? 3 : 2, f, out_pass);
  const bool no_pull = (parts.qdd[kPull].array() == 0.0).all();
  const Vec tau_part[kLimitParts] = {out_pass[0], out_pass[1],
                                     no_pull ? Vec(Vec::Zero()) : Vec(tau_law - f - out_pass[0] - out_pass[1])};
  if (ap.active) ap.tau_r = out_pass[2];
  Vec tau;
  const PartResolveContext<N> rc{config_, parts, in.qd, model_, k, wrist};
  PartSolverN<N> solver;
  scale_to_limits(limits_, dt, in.qd, f, parts.qdd, tau_part, qdd, tau, d.limits, &ap,
                  limits_.position ? &pb : nullptr, limits_.position ? part_solver(rc, solver) : nullptr);
  d.limits.direction_fallback = parts.direction_fallback;
  return finish_tick(s, qdd, tau, out);
}

// J'(v) v for controller.arrival_rate: the tool's, or with wrist the wrist centre's in the first three rows
template <int N>
struct JdotContext {
  const robot::ModelN<N>& m;
  const robot::KinematicsN<N>& k;
  bool wrist;
};

template <int N>
void jdot_along(const void* ctx, const robot::VecOf<N>& v, Vec6& jv) {
  const auto& c = *static_cast<const JdotContext<N>*>(ctx);
  if constexpr (N == 6) {
    if (c.wrist) {
      Vec3 w;
      robot::wrist_jdot_qdot(c.m, c.k, v, w);
      jv.setZero();
      jv.head<3>() = w;
      return;
    }
  }
  robot::tool_jdot_qdot(c.m, c.k, v, jv);
}

// Any N, svd/dlsm: the tool point or tool frame by every joint (arm_task_law).
template <int N>
Status arm_step(const robot::ModelN<N>& m, const ControllerConfig& c, const Vec3& gravity,
                const JointLimitsN<N>& limits, const InputN<N>& in, OutputN<N>& out) noexcept {
  out = OutputN<N>();
  Vec4 q_d;
  if (check_input(in, q_d) != Status::Ok) return Status::BadInput;
  robot::KinematicsN<N> k;
  robot::forward_kinematics(m, in.q, k);
  ArmKinematics<N> t;
  t.tool_p = k.tool.p;
  t.tool_R = k.tool.R;
  robot::tool_jacobian(m, k, t.J);
  robot::tool_jdot_qdot(m, k, in.qd, t.jdqd);
  const JdotContext<N> jc{m, k, false};
  t.jdot_along = &jdot_along<N>;
  t.jdot_ctx = &jc;
  DiagnosticsN<N>& d = out.diag;
  d.ee_position = k.tool.p;
  d.ee_orientation = robot::quaternion_from_rotation(k.tool.R);
  d.wrist_center = k.wrist_center;
  robot::VecOf<N> qdd;
  if (c.limits == Limits::Ignore) {
    const Status s = arm_task_law(c, in, q_d, t, qdd, d);
    return finish_tick(s, qdd, robot::inverse_dynamics(m, k, in.qd, qdd, gravity), out);
  }
  LawPartsN<N> parts;
  const Status s = arm_task_law(c, in, q_d, t, qdd, d, &parts);
  return scaled_tick(m, c, gravity, limits, k, in, s, qdd, parts, false, out);
}

// The 6-joint law of task_law: the PUMA's forms (dddlsm, the wrist-centre task) and the limit-aware law.
Status step6(const robot::Model& model_, const ControllerConfig& config_, const Vec3& gravity_,
             const JointLimits& limits_, const Input& in, Output& out) noexcept {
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
  const JdotContext<6> jc{model_, k, config_.task != Task::Pose};
  t.jdot_along = &jdot_along<6>;
  t.jdot_ctx = &jc;
  Diagnostics& d = out.diag;
  d.ee_position = k.tool.p;
  d.ee_orientation = robot::quaternion_from_rotation(k.tool.R);
  d.wrist_center = k.wrist_center;
  Vec6 qdd;
  if (config_.limits == Limits::Ignore) {
    const Status s = task_law(model_, config_, in, q_d, t, qdd, d);
    return finish_tick(s, qdd, robot::inverse_dynamics(model_, k, in.qd, qdd, gravity_), out);
  }
  // controller.limits: scale
  LawParts parts;
  const Status s = task_law(model_, config_, in, q_d, t, qdd, d, &parts);
  return scaled_tick(model_, config_, gravity_, limits_, k, in, s, qdd, parts, true, out);
}

}  // namespace

template <int N>
Status ControllerN<N>::step(const InputN<N>& in, OutputN<N>& out) const noexcept {
  // Another sampling interval than the period: the same law with that Delta t (a copy on the stack)
  ControllerConfig held;
  const ControllerConfig* c = &config_;
  if (in.sample_interval > 0.0 && std::isfinite(in.sample_interval) && in.sample_interval != config_.period) {
    held = config_;
    held.period = in.sample_interval;
    c = &held;
  }
  if constexpr (N == 6)
    if (c->task == Task::Pose || wrist_task_) return step6(model_, *c, gravity_, limits_, in, out);
  return arm_step(model_, *c, gravity_, limits_, in, out);
}

template std::string validate<6>(const robot::ModelN<6>&, const ControllerConfig&, const Vec3&);
template std::string validate<7>(const robot::ModelN<7>&, const ControllerConfig&, const Vec3&);
template class ControllerN<6>;
template class ControllerN<7>;

}  // namespace hdrac::control
