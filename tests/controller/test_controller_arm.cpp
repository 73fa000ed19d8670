// The controller core on any arm (HDRAC_URDF: the UR5, the Panda, the PUMA): the N-joint law (svd, dlsm,
// tool point or tool frame) allocates nothing, damps the null space of a redundant task as a degenerated
// direction, converges in the ideal loop, keeps the URDF's limits with controller.limits: scale, refuses the
// PUMA-only form, and on the PUMA equals the 6-joint law bit for bit.
#define EIGEN_RUNTIME_NO_MALLOC
#include <hdrac/control/law.hpp>
#include <hdrac/control/simulate.hpp>

#include <cmath>
#include <cstdlib>
#include <cstring>
#include <random>
#include <string>
#include <variant>
#include <vector>

#include <check.h>  // after the standard headers: it defines a macro named fail

#include "check_suite.hpp"

extern "C" {
#include "alloc_count.h"
}

using namespace hdrac;
using namespace hdrac::control;

namespace {

const robot::AnyModel& any_model() {
  static const robot::AnyModel m = robot::load_any(std::getenv("HDRAC_URDF") ? std::getenv("HDRAC_URDF") : "");
  return m;
}

ControllerConfig cfg(Scheme s, Variant v, Task t) {
  ControllerConfig c;
  c.scheme = s;
  c.variant = v;
  c.task = t;
  return c;
}

constexpr Scheme kSchemes[] = {Scheme::RAC, Scheme::DARAC, Scheme::DRRAC, Scheme::HDRAC};

template <int N>
robot::VecOf<N> random_vec(std::mt19937_64& g, double scale) {
  std::uniform_real_distribution<double> u(-scale, scale);
  robot::VecOf<N> v;
  for (int i = 0; i < N; ++i) v[i] = u(g);
  return v;
}

// An input near the tool's pose at q (target 5 cm off, orientation held).
template <int N>
InputN<N> input_at(const robot::ModelN<N>& m, const robot::VecOf<N>& q, const robot::VecOf<N>& qd) {
  robot::KinematicsN<N> k;
  robot::forward_kinematics(m, q, k);
  InputN<N> in;
  in.q = q;
  in.qd = qd;
  in.target_position = k.tool.p + Vec3(0.03, -0.02, 0.04);
  in.target_orientation = robot::quaternion_from_rotation(k.tool.R);
  in.use_orientation = true;
  in.hold_q456 = q.template segment<3>(3);
  return in;
}

// Unit basis of the null space of the controlled point's (position) or tool's (pose) Jacobian at q.
template <int N>
Eigen::MatrixXd null_basis(const robot::ModelN<N>& m, const robot::VecOf<N>& q, Task task) {
  robot::KinematicsN<N> k;
  robot::forward_kinematics(m, q, k);
  robot::JacobianOf<N> J;
  robot::tool_jacobian(m, k, J);
  const int rows = task == Task::Pose ? 6 : 3;
  const Eigen::MatrixXd Jt = J.topRows(rows);
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(Jt, Eigen::ComputeFullV);
  return svd.matrixV().rightCols(N - rows);
}

template <int N>
void no_allocation(const robot::ModelN<N>& m) {
  std::vector<ControllerN<N>> ctls;
  for (Scheme s : kSchemes)
    for (Variant v : {Variant::SVD, Variant::DLSM})
      for (Task t : {Task::Pose, Task::Position})
        for (Limits l : {Limits::Ignore, Limits::Scale}) {
          ControllerConfig c = cfg(s, v, t);
          c.limits = l;
          ctls.emplace_back(m, c);
          if (l == Limits::Scale) {
            ControllerConfig p = c;
            p.position_limits = p.position_resolve = true;
            ctls.emplace_back(m, p);
          }
          if (s != Scheme::HDRAC) continue;
          c.arrival_rate = true;
          ctls.emplace_back(m, c);
        }
  std::mt19937_64 g(7);
  std::vector<InputN<N>> inputs;
  for (int i = 0; i < 4; ++i) inputs.push_back(input_at(m, random_vec<N>(g, 2.0), random_vec<N>(g, 1.0)));
  inputs.push_back(input_at(m, robot::VecOf<N>::Zero(), random_vec<N>(g, 0.5)));  // often singular at 0
  {
    // every joint at its upper limit, the target beyond them: the position bound stops brake and pull
    const JointLimitsN<N> lim = JointLimitsN<N>::of(m, true);
    robot::VecOf<N> q = robot::VecOf<N>::Zero();
    for (int i = 0; i < N; ++i)
      if (std::isfinite(lim.upper[i])) q[i] = lim.upper[i];
    const robot::VecOf<N> qt = q + robot::VecOf<N>::Constant(0.3);
    robot::KinematicsN<N> kt;
    robot::forward_kinematics(m, qt, kt);
    InputN<N> in = input_at(m, q, robot::VecOf<N>::Constant(0.05));
    in.target_position = kt.tool.p;
    inputs.push_back(in);
  }
  InputN<N> bad = inputs[0];
  bad.qd[1] = NAN;
  inputs.push_back(bad);
  OutputN<N> out;
  long steps = 0;
  Eigen::internal::set_is_malloc_allowed(false);
  const long before = hdrac_alloc_count();
  hdrac_alloc_counting(1);
  for (const ControllerN<N>& c : ctls)
    for (const InputN<N>& in : inputs) {
      c.step(in, out);
      ++steps;
    }
  hdrac_alloc_counting(0);
  Eigen::internal::set_is_malloc_allowed(true);
  const long during = hdrac_alloc_count() - before;
  // the limit-aware law also with the position bound re-solved, HDRAC also with arrival_rate
  ck_assert_int_eq(steps, (4 * 3 + 2) * 2 * 2 * 7);
  ck_assert_msg(during == 0, "%ld allocations in %ld steps (%d joints)", during, steps, N);
}

// The next-sample velocity qd + dt qdd* in the task's null space: HDRAC and DRRAC remove it (rho_r = 1/dt,
// rho(0) > 0), RAC and DARAC keep it; the tool's acceleration is the same for HDRAC and DARAC away from the
// singularity (the null term moves no tool point).
template <int N>
void null_space(const robot::ModelN<N>& m) {
  std::mt19937_64 g(11);
  int cases = 0;
  for (Task task : {Task::Pose, Task::Position}) {
    if (task == Task::Pose && N == 6) continue;  // 6 x 6: no null space
    const ControllerN<N> probe(m, cfg(Scheme::HDRAC, Variant::SVD, task));
    if (probe.wrist_task()) continue;  // the PUMA's position task: joints 4-6 are held, not free
    for (int trial = 0; trial < 20; ++trial) {
      const robot::VecOf<N> q = random_vec<N>(g, 2.0), qd = random_vec<N>(g, 1.0);
      const InputN<N> in = input_at(m, q, qd);
      const Eigen::MatrixXd Z = null_basis(m, q, task);
      const double dt = probe.config().period;
      OutputN<N> out[4];
      Status st[4];
      for (int s = 0; s < 4; ++s) st[s] = ControllerN<N>(m, cfg(kSchemes[s], Variant::SVD, task)).step(in, out[s]);
      if (st[0] != Status::Ok || out[3].diag.sigma_min < 0.05) continue;  // near a task singularity
      const Eigen::VectorXd z0 = Z.transpose() * qd;
      for (int s = 0; s < 4; ++s) {
        ck_assert_int_eq(int(st[s]), int(Status::Ok));
        const Eigen::VectorXd z = Z.transpose() * (qd + dt * out[s].qdd);
        const bool removes = kSchemes[s] == Scheme::HDRAC || kSchemes[s] == Scheme::DRRAC;
        if (removes)
          ck_assert_msg(z.norm() < 1e-9 * (1 + qd.norm()), "%s: null-space velocity %g left", to_string(kSchemes[s]), z.norm());
        else
          ck_assert_msg((z - z0).norm() < 1e-9 * (1 + qd.norm()), "%s: null-space velocity changed by %g",
                        to_string(kSchemes[s]), (z - z0).norm());
      }
      // HDRAC's command differs from DARAC's only in the null space (and by the task directions' rho_r,
      // 0 here: sigma_min >= delta)
      const robot::VecOf<N> diff = out[3].qdd - out[1].qdd;
      const Eigen::VectorXd outside = diff - Z * (Z.transpose() * diff);
      ck_assert_msg(outside.norm() < 1e-9 * (1 + diff.norm()), "hdrac - darac has %g outside the null space", outside.norm());
      ck_assert(out[3].diag.rho_r == 0.0);
      ++cases;
    }
  }
  if (N == 7) ck_assert_int_ge(cases, 10);
}

// The start joints of the robot's scenarios (the PUMA: away from its singularities).
template <int N>
robot::VecOf<N> start_of(const robot::ModelN<N>& m) {
  robot::VecOf<N> q0;
  if constexpr (N == 7) q0 << 0, -0.3, 0, -2.2, 0, 2.0, 0.8;
  else if (m.puma.valid) q0 << 0, -0.8, 0.9, 0.3, 0.7, 0.2;
  else q0 << 0, -1.2, 1.5, -1.9, -1.57, 0;
  return q0;
}

// The ideal loop from a start of the scenarios to a target 10 cm away: within 1e-6 m and at rest in 4 s.
template <int N>
void converges(const robot::ModelN<N>& m) {
  const robot::VecOf<N> q0 = start_of(m);
  for (Task task : {Task::Pose, Task::Position})
    for (Variant v : {Variant::SVD, Variant::DLSM})
      for (Scheme s : {Scheme::HDRAC, Scheme::DARAC}) {
        const ControllerN<N> c(m, cfg(s, v, task));
        if (task == Task::Position && c.wrist_task()) continue;  // the PUMA's: test_controller_core
        IdealSimSetupN<N> setup;
        setup.q0 = q0;
        setup.duration = 4.0;
        setup.target = input_at(m, q0, robot::VecOf<N>::Zero());
        setup.target.target_position += Vec3(0.05, 0.05, -0.04);
        setup.target.use_orientation = task == Task::Pose;
        const auto r = simulate_ideal(c, setup);
        const auto& last = r.back();
        ck_assert_msg(last.diag.position_error < 1e-6, "%s %s %s: final error %g m", to_string(s), to_string(v),
                      to_string(task), last.diag.position_error);
        if (s == Scheme::HDRAC || N * 1 == (task == Task::Pose ? 6 : 3))  // no self-motion left to move
          ck_assert_msg(last.qd.norm() < 1e-6, "%s %s %s: |qd| %g at the end", to_string(s), to_string(v),
                        to_string(task), last.qd.norm());
      }
}

template <int N>
void refuses(const robot::ModelN<N>& m) {
  if (m.puma.valid) return;
  auto message = [&](const ControllerConfig& c) {
    try {
      ControllerN<N> ctl(m, c);
    } catch (const ConfigError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  ck_assert(message(cfg(Scheme::HDRAC, Variant::DDDLSM, Task::Pose)).find("variant dddlsm needs the PUMA 560") == 0);
  ck_assert(message(cfg(Scheme::DARAC, Variant::DDDLSM, Task::Position)).find("variant dddlsm needs the PUMA 560") == 0);
  ck_assert(message(cfg(Scheme::HDRAC, Variant::SVD, Task::Position)).empty());
}

// controller.limits: scale on the N-joint law, in the ideal loop toward a target beyond reach (the torques
// of the paper's law run far past the efforts there): every command keeps the URDF's efforts and next-sample
// speeds; where the law's own command keeps them it is sent unchanged (its parts' sum: the law to rounding).
template <int N>
void keeps_limits(const robot::ModelN<N>& m) {
  const robot::VecOf<N> q0 = start_of(m);
  const JointLimitsN<N> lim = JointLimitsN<N>::of(m);
  int scaled = 0, same = 0;
  for (Task task : {Task::Pose, Task::Position})
    for (Scheme s : {Scheme::HDRAC, Scheme::DARAC}) {
      ControllerConfig c = cfg(s, Variant::SVD, task);
      c.limits = Limits::Scale;
      const ControllerN<N> ctl(m, c);
      if (task == Task::Position && ctl.wrist_task()) continue;  // the PUMA's: test_controller_core
      c.limits = Limits::Ignore;
      const ControllerN<N> ideal(m, c);
      IdealSimSetupN<N> setup;
      setup.q0 = q0;
      setup.duration = 2.0;
      setup.target = input_at(m, q0, robot::VecOf<N>::Zero());
      setup.target.target_position = Vec3(1.2, 0.0, 0.4);
      setup.target.use_orientation = task == Task::Pose;
      const auto r = simulate_ideal(ctl, setup);
      for (const auto& x : r) {
        ck_assert_int_eq(int(x.status), int(Status::Ok));
        for (int i = 0; i < N; ++i) {
          const double effort = m.joints[size_t(i)].effort;
          ck_assert_msg(std::fabs(x.diag.torque[i]) <= effort, "%s t %g joint %d: torque %.17g beyond %g",
                        to_string(s), x.t, i + 1, x.diag.torque[i], effort);
          if (std::fabs(x.qd[i]) <= lim.velocity[i])
            ck_assert(std::fabs(x.qd[i] + c.period * x.diag.qdd[i]) <= lim.velocity[i] * (1 + 1e-12));
        }
        InputN<N> in = setup.target;
        in.q = x.q;
        in.qd = x.qd;
        OutputN<N> y;
        ideal.step(in, y);
        const bool kept = x.diag.limits.scale[0] == 1 && x.diag.limits.scale[1] == 1 && x.diag.limits.scale[2] == 1 &&
                          x.diag.limits.approach_cut == 1 && x.diag.limits.approach_brake == 0;
        if (kept) {
          ck_assert_msg((y.qdd - x.diag.qdd).norm() <= 1e-12 * (1 + y.qdd.norm()), "t %g: |law - sent| %g", x.t,
                        (y.qdd - x.diag.qdd).norm());
          ++same;
        } else {
          ++scaled;
        }
      }
    }
  ck_assert_msg(scaled > 50 && same > 50, "%d scaled and %d unchanged commands", scaled, same);
}

// On the PUMA (6 x 6 pose task, svd and dlsm) the N-joint law gives the 6-joint law's qdd* bit for bit.
void same_as_task_law(const robot::Model& m) {
  if (!m.puma.valid) return;
  std::mt19937_64 g(3);
  int compared = 0;
  for (Scheme s : kSchemes)
    for (Variant v : {Variant::SVD, Variant::DLSM})
      for (int trial = 0; trial < 10; ++trial) {
        const ControllerConfig c = cfg(s, v, Task::Pose);
        const Vec6 q = random_vec<6>(g, 2.0), qd = random_vec<6>(g, 1.0);
        Input in = input_at(m, q, qd);
        in.desired_velocity = random_vec<6>(g, 0.1);
        in.desired_acceleration = random_vec<6>(g, 0.1);
        robot::Kinematics k;
        robot::forward_kinematics(m, q, k);
        TaskKinematics t;
        ArmKinematics<6> a;
        t.tool_p = a.tool_p = k.tool.p;
        t.tool_R = a.tool_R = k.tool.R;
        t.wrist_center = k.wrist_center;
        t.R03 = k.frame[2].R;
        t.R05 = k.frame[4].R;
        robot::tool_jacobian(m, k, t.J);
        robot::tool_jdot_qdot(m, k, qd, t.jdqd);
        a.J = t.J;
        a.jdqd = t.jdqd;
        Vec4 q_d;
        ck_assert(check_input(in, q_d) == Status::Ok);
        Vec6 qdd6, qddn;
        Diagnostics d6, dn;
        const Status s6 = task_law(m, c, in, q_d, t, qdd6, d6);
        const Status sn = arm_task_law(c, in, q_d, a, qddn, dn);
        ck_assert_int_eq(int(s6), int(sn));
        ck_assert_msg(std::memcmp(qdd6.data(), qddn.data(), sizeof(double) * 6) == 0, "%s %s: qdd differs by %g",
                      to_string(s), to_string(v), (qdd6 - qddn).norm());
        ck_assert(d6.sigma_min == dn.sigma_min && d6.rho == dn.rho && d6.rho_r == dn.rho_r);
        ++compared;
      }
  ck_assert_int_eq(compared, 80);
}

// controller.arrival_rate in the ideal loop toward a target beyond reach (orientation held): rho_r within
// [0, 1/dt] at every tick and not 0 at all of them; the arm at rest at the end (5 s) where the
// tool Jacobian's J^T eps vanishes; dddlsm refuses the option.
template <int N>
void arrival_rate(const robot::ModelN<N>& m) {
  const robot::VecOf<N> q0 = start_of(m);
  for (Task task : {Task::Pose, Task::Position}) {
    ControllerConfig c = cfg(Scheme::HDRAC, Variant::SVD, task);
    c.arrival_rate = true;
    const ControllerN<N> ctl(m, c);
    if (task == Task::Position && ctl.wrist_task()) continue;
    IdealSimSetupN<N> setup;
    setup.q0 = q0;
    setup.duration = 5.0;
    setup.target = input_at(m, q0, robot::VecOf<N>::Zero());
    setup.target.target_position = Vec3(1.2, 0.0, 0.4);
    setup.target.use_orientation = task == Task::Pose;
    const auto r = simulate_ideal(ctl, setup);
    int braked = 0;
    for (const auto& x : r) {
      ck_assert_int_eq(int(x.status), int(Status::Ok));
      ck_assert(x.diag.rho_r >= 0.0 && x.diag.rho_r <= 1.0 / c.period);
      braked += x.diag.rho_r > 0.0;
    }
    ck_assert_int_gt(braked, 0);
    const auto& last = r.back();
    robot::KinematicsN<N> k;
    robot::forward_kinematics(m, last.q, k);
    robot::JacobianOf<N> J;
    robot::tool_jacobian(m, k, J);
    Vec6 eps = Vec6::Zero();
    eps.head<3>() = setup.target.target_position - k.tool.p;
    if (task == Task::Pose) {
      const robot::Mat3 E = robot::rotation_from_quaternion(setup.target.target_orientation) * k.tool.R.transpose();
      eps.tail<3>() = 0.5 * Vec3(E(2, 1) - E(1, 2), E(0, 2) - E(2, 0), E(1, 0) - E(0, 1));
    }
    const int rows = task == Task::Pose ? 6 : 3;
    const double g = (J.topRows(rows).transpose() * eps.head(rows)).cwiseAbs().maxCoeff();
    ck_assert_msg(last.qd.norm() < 1e-3, "%s: |qd| %g at 5 s", to_string(task), last.qd.norm());
    ck_assert_msg(g < 1e-4, "%s: |J^T eps| %g at 5 s", to_string(task), g);
  }
  if (m.puma.valid) {
    ControllerConfig c = cfg(Scheme::HDRAC, Variant::DDDLSM, Task::Pose);
    c.arrival_rate = true;
    std::string why;
    try {
      ControllerN<N> ctl(m, c);
    } catch (const ConfigError& e) {
      why = e.what();
    }
    ck_assert_msg(why.find("controller.arrival_rate needs variant svd or dlsm") == 0, "%s", why.c_str());
  }
}

// controller.position_resolve: joint j held at its bound's limit (kPositionMargin inside the URDF's), at
// rest, the target the tool pose with joint j 0.4 rad beyond it and every other joint 0.1 rad off: with the
// option off the position bound scales the pull to 0; with it on the pull is re-solved without joint j, so
// the tool point moves toward the target, joint j does not move outward, and the command keeps every effort,
// speed and position bound. Where no position bound binds, on and off give the same command to the bit.
template <int N>
void position_resolve(const robot::ModelN<N>& m) {
  const JointLimitsN<N> lim = JointLimitsN<N>::of(m, true);
  const robot::VecOf<N> q0 = start_of(m);
  std::vector<Variant> variants = {Variant::SVD, Variant::DLSM};
  if (m.puma.valid) variants.push_back(Variant::DDDLSM);
  int binding = 0, resolved = 0, same = 0, moving = 0;
  double worst_progress = INFINITY, worst_out = -INFINITY, smallest_scale = INFINITY;
  for (Task task : {Task::Pose, Task::Position})
    for (Variant v : variants)
      for (Scheme s : {Scheme::HDRAC, Scheme::DARAC, Scheme::DRRAC}) {
        ControllerConfig c = cfg(s, v, task);
        c.limits = Limits::Scale;
        c.position_limits = true;
        const ControllerN<N> off(m, c);
        c.position_resolve = true;
        const ControllerN<N> on(m, c);
        const char* what = task == Task::Pose ? "pose" : "position";
        std::mt19937_64 gv(5);
        for (int jv = 0; jv < 2 * N; ++jv) {
          // each joint at its bound, at rest and then with the others moving (the brake then acts)
          const int j = jv % N;
          if (!std::isfinite(lim.upper[j])) continue;
          robot::VecOf<N> q = q0, qt = q0, qd = robot::VecOf<N>::Zero();
          q[j] = lim.upper[j];
          if (jv >= N) {
            qd = random_vec<N>(gv, 0.2);
            qd[j] = 0.0;
          }
          for (int i = 0; i < N; ++i) qt[i] = q[i] + (i == j ? 0.4 : 0.1 * ((i % 2) ? 1 : -1));
          robot::KinematicsN<N> kt;
          robot::forward_kinematics(m, qt, kt);
          InputN<N> in = input_at(m, q, qd);
          const bool wrist = on.wrist_task();  // the PUMA's position task moves the wrist centre
          in.target_position = wrist ? kt.wrist_center : kt.tool.p;
          in.target_orientation = robot::quaternion_from_rotation(kt.tool.R);
          in.use_orientation = task == Task::Pose;
          OutputN<N> a, b;
          off.step(in, a);
          ck_assert_int_eq(int(on.step(in, b)), int(Status::Ok));
          const LimitReport& ra = a.diag.limits;
          if (!(ra.kind[2] == LimitKind::Position && ra.joint[2] == j + 1 && ra.scale[2] < 1e-9)) continue;
          ++binding;
          const LimitReport& rb = b.diag.limits;
          // at its bound and driven outward by the pull: out of the brake's solve and the pull's, whatever
          // limit sets their factors
          ck_assert_msg((rb.removed[1] >> j & 1) && (rb.removed[2] >> j & 1),
                        "%s %s %s joint %d: removed from the brake %#x, from the pull %#x", to_string(s), to_string(v),
                        what, j + 1, rb.removed[1], rb.removed[2]);
          if (jv >= N) ++moving;
          // toward the target: eps^T J qdd > 0, eps = [e_p; 1/2 vee(R_t R^T - R R_t^T)] (the pose task; e_p
          // alone in the position task), i.e. V = |e_p|^2 / 2 + (1 - cos theta) starts to fall (qd = 0)
          robot::KinematicsN<N> k;
          robot::forward_kinematics(m, q, k);
          robot::JacobianOf<N> J;
          robot::tool_jacobian(m, k, J);
          if (wrist) {
            robot::PointJacobianOf<N> Jw;
            robot::wrist_jacobian(m, k, Jw);
            J.template topRows<3>() = Jw;
          }
          Vec6 eps = Vec6::Zero();
          eps.head<3>() = in.target_position - (wrist ? k.wrist_center : k.tool.p);
          if (task == Task::Pose) {
            const Mat3 S = kt.tool.R * k.tool.R.transpose() - k.tool.R * kt.tool.R.transpose();
            eps.tail<3>() = 0.5 * Vec3(S(2, 1), S(0, 2), S(1, 0));
          }
          const double toward = eps.dot(J * b.diag.qdd), toward_off = eps.dot(J * a.diag.qdd);
          if (jv < N) ck_assert_msg(std::fabs(toward_off) < 1e-6, "off: eps^T J qdd = %g", toward_off);
          // every bound at the next sample
          PositionBoundN<N> pb;
          const robot::VecOf<N> f = robot::inverse_dynamics(m, q, in.qd, robot::VecOf<N>::Zero(), on.gravity());
          position_bound(lim, c.period, q, in.qd, f, robot::mass_matrix(m, q), pb);
          const robot::VecOf<N> next = in.qd + c.period * b.diag.qdd;
          ck_assert_msg(next[j] <= 1e-12, "%s %s joint %d: next-sample speed %g outward", to_string(s), what, j + 1,
                        next[j]);
          for (int i = 0; i < N; ++i) {
            ck_assert_msg(next[i] <= pb.up[i] + 1e-12 && -next[i] <= pb.down[i] + 1e-12,
                          "joint %d: next-sample speed %g outside [-%g, %g]", i + 1, next[i], pb.down[i], pb.up[i]);
            ck_assert(std::fabs(next[i]) <= lim.velocity[i]);
            ck_assert_msg(std::fabs(b.diag.torque[i]) <= lim.effort[i], "joint %d: torque %g beyond %g", i + 1,
                          b.diag.torque[i], lim.effort[i]);
          }
          worst_out = std::max(worst_out, next[j]);
          if ((rb.resolved & (1 << 2)) != 0 && jv < N) {
            ++resolved;
            ck_assert_msg(rb.scale[2] > 0.01 && toward > 0.0, "%s %s %s joint %d: pull factor %g, eps^T J qdd %g",
                          to_string(s), to_string(v), what, j + 1, rb.scale[2], toward);
            worst_progress = std::min(worst_progress, toward);
            smallest_scale = std::min(smallest_scale, rb.scale[2]);
          }
        }
        // away from the limits nothing binds: the same command to the bit
        std::mt19937_64 g(11);
        for (int trial = 0; trial < 20; ++trial) {
          const robot::VecOf<N> q = q0 + random_vec<N>(g, 0.2);
          InputN<N> in = input_at(m, q, random_vec<N>(g, 0.3));
          in.use_orientation = task == Task::Pose;
          OutputN<N> a, b;
          off.step(in, a);
          on.step(in, b);
          bool bound = a.diag.limits.position_brake > 0;
          for (int k = 0; k < kLimitParts; ++k) bound = bound || a.diag.limits.kind[k] == LimitKind::Position;
          if (bound) continue;
          ++same;
          ck_assert(std::memcmp(a.tau.data(), b.tau.data(), sizeof(double) * N) == 0);
          ck_assert(std::memcmp(a.qdd.data(), b.qdd.data(), sizeof(double) * N) == 0);
          ck_assert_int_eq(b.diag.limits.resolved, 0);
          for (int k = 0; k < kLimitParts; ++k) ck_assert_int_eq(b.diag.limits.removed[k], 0);
        }
      }
  std::printf("position_resolve (%d joints): %d cases where the bound stops the pull (%d with the arm moving), "
              "%d at rest re-solved (pull factor >= %.3g, eps^T J qdd >= %.3g), the held joint's next speed <= %.3g "
              "rad/s; %d commands the same to the bit where nothing binds\n",
              N, binding, moving, resolved, smallest_scale, worst_progress, worst_out, same);
  ck_assert_msg(binding >= 6 && moving >= 6 && resolved == binding - moving, "%d binding, %d moving, %d re-solved",
                binding, moving, resolved);
  ck_assert_int_ge(same, 100);
}

template <class F>
void on_model(F f) {
  std::visit(f, any_model());
}

}  // namespace

START_TEST(t_no_allocation) { on_model([](const auto& m) { no_allocation(m); }); }
END_TEST
START_TEST(t_null_space) { on_model([](const auto& m) { null_space(m); }); }
END_TEST
START_TEST(t_converges) { on_model([](const auto& m) { converges(m); }); }
END_TEST
START_TEST(t_refuses) { on_model([](const auto& m) { refuses(m); }); }
END_TEST
START_TEST(t_keeps_limits) { on_model([](const auto& m) { keeps_limits(m); }); }
END_TEST
START_TEST(t_position_resolve) { on_model([](const auto& m) { position_resolve(m); }); }
END_TEST
START_TEST(t_arrival_rate) { on_model([](const auto& m) { arrival_rate(m); }); }
END_TEST
START_TEST(t_same_as_task_law) {
  on_model([](const auto& m) {
    if constexpr (std::decay_t<decltype(m)>::dof == 6) same_as_task_law(m);
  });
}
END_TEST

int main() {
  make_suite("arm_realtime", {t_no_allocation});
  make_suite("arm_laws", {t_null_space, t_converges, t_same_as_task_law, t_arrival_rate});
  make_suite("arm_errors", {t_refuses});
  make_suite("arm_limits", {t_keeps_limits, t_position_resolve});
  return hdrac_check_main();
}
