// controller.position_resolve's two rules, on the functions that implement them: scale_to_limits with the
// re-solve's PartSolverN (part_resolve.hpp) and resolve_without itself, on hand-built Jacobians and limits
// and on the PUMA. (1) A joint within kResolveMargin of its position bound that the pull drives outward
// leaves the brake's solve and the pull's, whatever limit sets their factors, and the re-solved parts are
// taken; (2) outward also needs the pull's task force J_j^T a_pull to push outward. The re-solved brake's
// rho_r is the scheme's for the reduced Jacobian's own sigma_k.
#include <hdrac/control/damping.hpp>
#include <hdrac/control/law.hpp>
#include <hdrac/control/limits.hpp>

#include "part_resolve.hpp"

#include <cmath>
#include <cstdio>
#include <cstdlib>

#include "check_main.h"  // (check.h) after the standard headers: it defines a macro named fail

#include "check_suite.hpp"

using namespace hdrac;
using namespace hdrac::control;

namespace {

const robot::Model& puma() {
  static const robot::Model m = robot::Model::load(std::getenv("HDRAC_URDF") ? std::getenv("HDRAC_URDF")
                                                                             : HDRAC_DEFAULT_URDF);
  return m;
}

constexpr double kDt = 0.003;
const Vec3 kGravity(0, 0, -9.81);

// HDRAC, svd form, rho3 damping (0 for singular values >= 0.1: the hand-built Jacobians' parts are their exact
// solves), the re-solve on.
ControllerConfig resolve_config() {
  ControllerConfig c;
  c.scheme = Scheme::HDRAC;
  c.variant = Variant::SVD;
  c.task = Task::Pose;
  c.damping = Damping::Rho3;
  c.period = kDt;
  c.limits = Limits::Scale;
  c.position_limits = true;
  c.position_resolve = true;
  c.arrival_rate = false;
  return c;
}

// I with J(0, 1) = -0.6: columns 1 and 2 not orthogonal (J_1^T J_2 = -0.6), singular values 1.34, 0.74, 1, 1,
// 1, 1. With a pull qdd = x, the task force on joint 1 is w_1 = x_1 - 0.6 x_2: its sign can differ from x_1's.
robot::Mat6 coupled_jacobian() {
  robot::Mat6 J = robot::Mat6::Identity();
  J(0, 1) = -0.6;
  return J;
}

// Joint 1 bounded to [-1, 1] (already the position bound), the others free, no efforts or speed limits
// unless a case sets them; M = I, f = 0.
JointLimits unit_limits() {
  JointLimits lim;
  lim.lower[0] = -1;
  lim.upper[0] = 1;
  lim.position = true;
  return lim;
}

// One tick of the limit-aware law on hand-built parts: the pull asks for x (a_pull = J x, its part the SVD
// solve of it), the brake is the law's -kd J qd solved likewise; scale_to_limits with the position bound at
// (q, qd) and the re-solve's PartSolverN.
struct HandTick {
  ControllerConfig c = resolve_config();
  robot::Mat6 J = coupled_jacobian();
  JointLimits lim = unit_limits();
  Vec6 q = Vec6::Zero(), qd = Vec6::Zero();
  LimitReport r;
  Vec6 qdd, tau, task_force, qdd_part[kLimitParts];
  PositionBound pb;

  void run(const Vec6& x) {
    LawParts parts;
    parts.task_dof = 6;
    parts.J = J;
    parts.a_task[kPull] = J * x;
    parts.a_task[kBrake] = -c.kd * (J * qd);
    const Eigen::JacobiSVD<robot::Mat6> svd(J, Eigen::ComputeFullU | Eigen::ComputeFullV);
    parts.qdd[kPull] = svd.solve(parts.a_task[kPull]);
    parts.qdd[kBrake] = svd.solve(parts.a_task[kBrake]);
    const robot::Mat6 M = robot::Mat6::Identity();
    const Vec6 f = Vec6::Zero();
    Vec6 tau_part[kLimitParts];
    for (int k = 0; k < kLimitParts; ++k) {
      qdd_part[k] = parts.qdd[k];
      tau_part[k] = M * parts.qdd[k];
    }
    position_bound(lim, kDt, q, qd, f, M, pb);
    robot::Kinematics k;
    const PartResolveContext<6> ctx{c, parts, qd, puma(), k, false};
    PartSolverN<6> storage;
    const PartSolverN<6>* solver = part_solver(ctx, storage);
    ck_assert_ptr_nonnull(solver);
    task_force = solver->task_force;
    scale_to_limits(lim, kDt, qd, f, qdd_part, tau_part, qdd, tau, r, static_cast<const Approach*>(nullptr), &pb,
                    solver);
  }
};

Vec6 vec(double a, double b, double c, double d, double e, double f) { return (Vec6() << a, b, c, d, e, f).finished(); }

// Joint 1 at 0.9 mrad of its upper bound (inside kResolveMargin) and at 1.1 mrad (outside), at rest and with
// the others moving, pulled outward by a pull too small for its position row to bind: inside, out of the brake's
// solve and the pull's; outside, the law's own parts. Mirrored at the lower bound.
START_TEST(t_margin) {
  ck_assert(kResolveMargin == 1e-3);
  for (int moving = 0; moving < 2; ++moving)
    for (double side : {1.0, -1.0})
      for (double d : {0.9e-3, 1.1e-3}) {
        HandTick t;
        t.q[0] = side * (1.0 - d);
        if (moving) t.qd = vec(0, 0.1, -0.2, 0.05, 0.3, -0.1);
        t.run(side * vec(1, 0, 0.2, 0, 0, 0));
        ck_assert(side * t.qdd_part[kPull][0] > 0 && side * t.task_force[0] > 0);
        const bool inside = d < kResolveMargin;
        std::printf("margin: side %+g, %.1f mrad, moving %d: removed brake %#x pull %#x, resolved %#x, pull factor "
                    "%g\n",
                    side, d * 1e3, moving, t.r.removed[kBrake], t.r.removed[kPull], t.r.resolved, t.r.scale[kPull]);
        ck_assert_int_eq(t.r.removed[kHold], 0);
        ck_assert_int_eq(t.r.removed[kBrake], inside ? 1 : 0);
        ck_assert_int_eq(t.r.removed[kPull], inside ? 1 : 0);
        ck_assert_int_eq(t.r.resolved, inside ? (1 << kBrake | 1 << kPull) : 0);
        // nothing binds: the pull whole either way, joint 1 keeping the share its position row admits (all)
        ck_assert(t.r.scale[kPull] == 1.0 && t.r.kind[kPull] == LimitKind::None);
        ck_assert_msg(std::fabs(t.qdd[0] - side) < 1e-12, "qdd1 %.17g", t.qdd[0]);
        const Vec6 want = t.qdd_part[kBrake] + t.qdd_part[kPull];
        ck_assert_msg((t.qdd - want).norm() < 1e-12, "qdd off the parts' sum by %g", (t.qdd - want).norm());
        ck_assert(within_position(t.pb, kDt, t.qd, t.qdd));
      }
}
END_TEST

// Rule 2 at 0.9 mrad of the upper bound: the pull driving joint 1 outward with its task force outward takes it
// out; the pull outward while J_1^T a_pull pushes inward keeps it in, and so does the pull inward while the task
// force pushes outward. The same at the lower bound with the signs turned.
START_TEST(t_task_force) {
  struct Case {
    Vec6 x;
    bool out;
  };
  const Case cases[] = {{vec(1, 0, 0, 0.3, 0, 0), true},       // p_1 = 1, w_1 = 1
                        {vec(0.1, 1, 0, 0.3, 0, 0), false},    // p_1 = 0.1, w_1 = -0.5
                        {vec(-0.1, -1, 0, 0.3, 0, 0), false},  // p_1 = -0.1, w_1 = 0.5
                        {vec(-1, 0, 0, 0.3, 0, 0), false}};    // p_1 = -1, w_1 = -1
  for (double side : {1.0, -1.0})
    for (const Case& k : cases) {
      HandTick t;
      t.q[0] = side * (1.0 - 0.9e-3);
      t.run(side * k.x);
      const double p = side * t.qdd_part[kPull][0], w = side * t.task_force[0];
      ck_assert_msg(std::fabs(w - side * (t.J.col(0).dot(t.J * (side * k.x)))) < 1e-12, "task force %g", w);
      std::printf("task force: side %+g, pull %+g, J_1^T a_pull %+g: removed brake %#x pull %#x\n", side, p, w,
                  t.r.removed[kBrake], t.r.removed[kPull]);
      ck_assert((p > 0 && w > 0) == k.out);
      ck_assert_int_eq(t.r.removed[kBrake], k.out ? 1 : 0);
      ck_assert_int_eq(t.r.removed[kPull], k.out ? 1 : 0);
      ck_assert_int_eq(t.r.resolved, k.out ? (1 << kBrake | 1 << kPull) : 0);
    }
}
END_TEST

// Rule 1 whatever limit sets the factors: joint 1's effort (0.5 N m, M = I) sets the pull's factor to 0.5, and
// inside the margin joint 1 still leaves both solves; outside it the torque row's factor stands, nothing removed.
START_TEST(t_any_limit) {
  for (double d : {0.9e-3, 1.1e-3}) {
    HandTick t;
    t.lim.effort[0] = 0.5;
    t.q[0] = 1.0 - d;
    t.run(vec(1, 0, 0.2, 0, 0, 0));
    const bool inside = d < kResolveMargin;
    std::printf("any limit: %.1f mrad: pull factor %g (kind %d, joint %d), removed brake %#x pull %#x\n", d * 1e3,
                t.r.scale[kPull], int(t.r.kind[kPull]), t.r.joint[kPull], t.r.removed[kBrake], t.r.removed[kPull]);
    ck_assert(t.r.kind[kPull] == LimitKind::Torque && t.r.joint[kPull] == 1);
    ck_assert_msg(std::fabs(t.r.scale[kPull] - 0.5) < 1e-8, "factor %.17g", t.r.scale[kPull]);
    ck_assert_int_eq(t.r.removed[kBrake], inside ? 1 : 0);
    ck_assert_int_eq(t.r.removed[kPull], inside ? 1 : 0);
    ck_assert(std::fabs(t.tau[0]) <= 0.5);
  }
}
END_TEST

// Inside the margin the re-solved pull is taken even where its factor is lower than the law's own: pulled hard
// outward (x_1 = 1000 rad/s^2), joint 1's position row admits 0.2 of the pull; re-solved, joint 1 keeps that 0.2
// and joint 2 (column -0.6 e1 + e2) takes up the rest of e1, -353 rad/s^2, its effort of 30 N m then admitting
// only 0.085. At 1.1 mrad the law's own pull (0.244, joint 1's position row) stands: its re-solve, lower, is not
// taken.
START_TEST(t_taken_lower) {
  for (double d : {0.9e-3, 1.1e-3}) {
    HandTick t;
    t.lim.effort[1] = 30;
    t.q[0] = 1.0 - d;
    t.run(vec(1000, 0, 0, 0, 0, 0));
    const double own = t.pb.up[0] / (kDt * t.qdd_part[kPull][0]);  // the position row's factor on the law's pull
    const bool inside = d < kResolveMargin;
    std::printf("taken lower: %.1f mrad: own factor %g, taken %g (kind %d, joint %d), removed pull %#x, resolved "
                "%#x\n",
                d * 1e3, own, t.r.scale[kPull], int(t.r.kind[kPull]), t.r.joint[kPull], t.r.removed[kPull],
                t.r.resolved);
    ck_assert(own > 0.19 && own < 0.25);
    if (inside) {
      ck_assert_int_eq(t.r.removed[kPull], 1);
      ck_assert(t.r.resolved >> kPull & 1);
      ck_assert(t.r.kind[kPull] == LimitKind::Torque && t.r.joint[kPull] == 2);
      const double y2 = -0.6 * (1.0 - own) * 1000.0 / 1.36;  // joint 2's share of the re-solved pull
      ck_assert_msg(std::fabs(t.r.scale[kPull] - 30.0 / std::fabs(y2)) < 1e-6 * t.r.scale[kPull],
                    "factor %.17g, want %.17g", t.r.scale[kPull], 30.0 / std::fabs(y2));
      ck_assert(t.r.scale[kPull] < 0.5 * own);
      ck_assert(std::fabs(t.tau[1]) <= 30.0);
    } else {
      ck_assert_int_eq(t.r.removed[kPull], 0);
      ck_assert(!(t.r.resolved >> kPull & 1));
      ck_assert(t.r.kind[kPull] == LimitKind::Position && t.r.joint[kPull] == 1);
      ck_assert_msg(std::fabs(t.r.scale[kPull] - own) < 1e-12, "factor %.17g, own %.17g", t.r.scale[kPull], own);
    }
    ck_assert(within_position(t.pb, kDt, t.qd, t.qdd));
  }
}
END_TEST

// The removed set per part: joint 1 at its limit (rule 1) leaves both; joint 3, 5 mrad from its bound (outside
// the margin), pulled outward so hard that its position row sets the re-solved pull's factor, then leaves the
// pull's solve only.
START_TEST(t_removed_per_part) {
  HandTick t;
  t.lim.lower[2] = -1;
  t.lim.upper[2] = 1;
  t.q[0] = 1.0 - 0.9e-3;
  t.q[2] = 1.0 - 5e-3;
  t.run(vec(1, 0, 3000, 0, 0, 0));
  std::printf("removed per part: brake %#x, pull %#x, pull factor %g (kind %d, joint %d)\n", t.r.removed[kBrake],
              t.r.removed[kPull], t.r.scale[kPull], int(t.r.kind[kPull]), t.r.joint[kPull]);
  ck_assert_int_eq(t.r.removed[kHold], 0);
  ck_assert_int_eq(t.r.removed[kBrake], 1);
  ck_assert_int_eq(t.r.removed[kPull], 1 | 1 << 2);
  ck_assert_int_eq(t.r.resolved, 1 << kBrake | 1 << kPull);
  // joint 3 keeps the share its row admitted (its next-sample speed on its bound); e3 is its column alone, so
  // the rest of that component is dropped and the pull's other joints pass whole
  ck_assert_msg(std::fabs(kDt * t.qdd[2] - t.pb.up[2]) < 1e-9, "joint 3 next speed %g, bound %g", kDt * t.qdd[2],
                t.pb.up[2]);
  ck_assert(t.r.scale[kPull] == 1.0);
  ck_assert(within_position(t.pb, kDt, t.qd, t.qdd));
}
END_TEST

// The re-solved brake's rho_r: resolve_without on a 3-row task of 6 joints whose joint 1 alone gives the task's
// first row (whole arm: sigma_3 = 1.0, above delta, rho_r 0); without joint 1, sigma_3 of the reduced Jacobian is
// 2.8 mm/rad, below delta. With a_brake = 0 and qd along that sigma's right singular vector v_3, the re-solved brake
// is -rho_r share_3 qd: rho_r read from it equals (29) of the reduced Jacobian's sigma_3 (Eigen's JacobiSVD here).
START_TEST(t_reduced_rho_r) {
  ControllerConfig c = resolve_config();
  c.task = Task::Position;
  c.damping = Damping::Rho2;
  Eigen::Matrix<double, 3, 6> J3;
  J3 << 1, 0.004, 0.002, 0.003, -0.002, 0.001,  //
      0, 1, 0, 0.5, 0.3, -0.7,                   //
      0, 0, 1, 0.5, -0.8, 0.2;
  LawParts parts;
  parts.task_dof = 3;
  parts.J.topRows<3>() = J3;
  parts.rho_r0 = 1.0 / kDt;  // the null directions' rate, as the N-joint law sets it
  Eigen::Matrix<double, 3, 6> Jf = J3;
  Jf.col(0).setZero();
  const Eigen::JacobiSVD<Eigen::Matrix<double, 3, 6>> whole(J3), reduced(Jf, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const double sigma_n = whole.singularValues()[2], sigma_k = reduced.singularValues()[2];
  const Vec6 v_k = reduced.matrixV().col(2);
  for (const Variant variant : {Variant::SVD, Variant::DLSM})
    for (const Scheme scheme : {Scheme::HDRAC, Scheme::DRRAC, Scheme::DARAC}) {
      c.variant = variant;
      c.scheme = scheme;
      const Vec6 qd = 0.2 * v_k;
      robot::Kinematics k;
      const PartResolveContext<6> ctx{c, parts, qd, puma(), k, false};
      PartSolverN<6>::Mask fixed = PartSolverN<6>::Mask::Constant(false);
      fixed[0] = true;
      Vec6 out;
      ck_assert(resolve_without<6>(&ctx, kBrake, fixed, Vec6::Zero(), out));
      const double rho = damping_factor(c.damping, c.damping_params, sigma_k);  // sigma_k is the smallest of k = 3
      const double share = damped_share(sigma_k, rho);
      const double rho_r = -out.dot(qd) / (share * qd.squaredNorm());
      const double want = scheme == Scheme::HDRAC ? velocity_damping_rate(sigma_k, kDt, c.delta)
                          : scheme == Scheme::DRRAC ? 1.0 / kDt
                                                    : 0.0;
      std::printf("reduced rho_r: scheme %d variant %d: sigma_n %.4f (rho_r %g), sigma_k %.6f: rho_r %.12g, want "
                  "%.12g\n",
                  int(scheme), int(variant), sigma_n, velocity_damping_rate(sigma_n, kDt, c.delta), sigma_k, rho_r,
                  want);
      ck_assert(sigma_n > c.delta && sigma_k < c.delta && sigma_k > 0.0);
      ck_assert_msg(std::fabs(rho_r - want) <= 1e-9 * std::max(1.0, want), "rho_r %.17g, want %.17g", rho_r, want);
      // all of the brake is along v_k: no other direction of the reduced Jacobian moves
      ck_assert_msg((out + rho_r * share * qd).norm() <= 1e-9 * std::max(1.0, out.norm()), "off v_k by %g",
                    (out + rho_r * share * qd).norm());
      ck_assert(out[0] == 0.0);
    }
}
END_TEST

// The PUMA's wrist-centre task (HDRAC, svd, controller.arrival_rate), joint 2 at 0.9 and 1.1 mrad of its upper
// bound at rest, the target 0.05 rad of joint 2 beyond it (pull and task force outward) or short of it (both
// inward): the law's parts from task_law, the URDF's limits, f and M from the model. Out of both solves only
// inside the margin and outward. Then the re-solved brake's rho_r there, qd along the reduced Jacobian's v_k:
// the arrival rate of the reduced arm, -sigma_k' / sigma_k, with sigma_k' the finite difference of the reduced
// Jacobian's sigma_k (JacobiSVD) along qd, not the whole arm's.
START_TEST(t_puma) {
  const robot::Model& m = puma();
  ControllerConfig c = resolve_config();
  c.task = Task::Position;
  c.damping = Damping::Rho2;
  c.arrival_rate = true;
  const JointLimits lim = JointLimits::of(m, true);
  constexpr int j = 1;
  // the wrist centre's Jacobian over joints 1-3 at q, joint 2's column zeroed when reduced
  const auto wrist_j = [&](const Vec6& q, bool reduced) {
    robot::Kinematics k;
    robot::forward_kinematics(m, q, k);
    robot::Mat36 Jw;
    robot::wrist_jacobian(m, k, Jw);
    Mat3 J = Jw.leftCols<3>();
    if (reduced) J.col(j).setZero();
    return J;
  };
  for (double d : {0.9e-3, 1.1e-3})
    for (double dir : {1.0, -1.0}) {
      const Vec6 q = vec(0.3, lim.upper[j] - d, 0.9, 0.2, 0.5, 0.1);
      Vec6 qt = q;
      qt[j] += dir * 0.05;
      robot::Kinematics k, kt;
      robot::forward_kinematics(m, q, k);
      robot::forward_kinematics(m, qt, kt);
      Input in;
      in.q = q;
      in.target_position = kt.wrist_center;
      in.hold_q456 = q.tail<3>();
      TaskKinematics t;
      t.tool_p = k.tool.p;
      t.tool_R = k.tool.R;
      t.wrist_center = k.wrist_center;
      t.R03 = k.frame[2].R;
      t.R05 = k.frame[4].R;
      t.J.topLeftCorner<3, 3>() = wrist_j(q, false);
      Vec4 q_d;
      ck_assert(check_input(in, q_d) == Status::Ok);
      LawParts parts;
      Vec6 qdd, tau, law_qdd;
      Diagnostics diag;
      ck_assert(task_law(m, c, in, q_d, t, law_qdd, diag, &parts) == Status::Ok);
      ck_assert_int_eq(parts.task_dof, 3);
      const Vec6 f = robot::inverse_dynamics(m, k, in.qd, Vec6(Vec6::Zero()), kGravity);
      const robot::Mat6 M = robot::mass_matrix(m, q);
      Vec6 tau_part[kLimitParts];
      for (int i = 0; i < kLimitParts; ++i) tau_part[i] = M * parts.qdd[i];
      PositionBound pb;
      position_bound(lim, kDt, q, in.qd, f, M, pb);
      const PartResolveContext<6> ctx{c, parts, in.qd, m, k, true};
      PartSolverN<6> storage;
      const PartSolverN<6>* solver = part_solver(ctx, storage);
      ck_assert_ptr_nonnull(solver);
      LimitReport r;
      scale_to_limits(lim, kDt, in.qd, f, parts.qdd, tau_part, qdd, tau, r, static_cast<const Approach*>(nullptr),
                      &pb, solver);
      const double p = parts.qdd[kPull][j], w = solver->task_force[j];
      const bool out = d < kResolveMargin && dir > 0;
      std::printf("puma: %.1f mrad, target %s: pull %+g, J_2^T a_pull %+g, removed brake %#x pull %#x, pull factor "
                  "%g (kind %d)\n",
                  d * 1e3, dir > 0 ? "beyond" : "short", p, w, r.removed[kBrake], r.removed[kPull], r.scale[kPull],
                  int(r.kind[kPull]));
      std::fflush(stdout);
      ck_assert(dir > 0 ? p > 0 && w > 0 : p < 0 && w < 0);
      ck_assert_int_eq(r.removed[kBrake], out ? 1 << j : 0);
      ck_assert_int_eq(r.removed[kPull], out ? 1 << j : 0);
      ck_assert_int_eq(r.resolved, out ? (1 << kBrake | 1 << kPull) : 0);
      ck_assert(within_position(pb, kDt, in.qd, qdd));
      for (int i = 0; i < 6; ++i) ck_assert(std::fabs(tau[i]) <= lim.effort[i]);
      if (!out) continue;

      const auto sigma = [&](const Vec6& qq, bool reduced) {
        return Eigen::JacobiSVD<Mat3>(wrist_j(qq, reduced)).singularValues()[reduced ? 1 : 2];
      };
      const Eigen::JacobiSVD<Mat3> red(wrist_j(q, true), Eigen::ComputeFullU | Eigen::ComputeFullV);
      const double sigma_k = red.singularValues()[1];  // k = 2 free joints
      Vec6 qd = Vec6::Zero();
      qd.head<3>() = 0.1 * red.matrixV().col(1);
      const double h = 1e-5;
      const auto rate_along = [&](const Vec6& v, bool reduced) {
        return (sigma(q + h * v, reduced) - sigma(q - h * v, reduced)) / (2 * h);
      };
      if (rate_along(qd, true) > 0) qd = -qd;
      const double sigma_dot = rate_along(qd, true);
      const double want = std::min(1.0 / kDt, -sigma_dot / sigma_k);
      const double whole_sigma = sigma(q, false);
      const double whole = std::min(1.0 / kDt, std::max(0.0, -rate_along(qd, false)) / whole_sigma);
      LawParts brake_only = parts;
      brake_only.a_task[kBrake].setZero();
      const PartResolveContext<6> moving{c, brake_only, qd, m, k, true};
      PartSolverN<6>::Mask fixed = PartSolverN<6>::Mask::Constant(false);
      fixed[j] = true;
      Vec6 brake;
      ck_assert(resolve_without<6>(&moving, kBrake, fixed, Vec6::Zero(), brake));
      const double rho_r = -brake.dot(qd) / qd.squaredNorm();
      std::printf("puma: reduced sigma_k %.6f, sigma_k' %.6g: rho_r %.9g, want %.9g (the whole arm's sigma_3 %.6f, "
                  "its rate %.9g)\n",
                  sigma_k, sigma_dot, rho_r, want, whole_sigma, whole);
      std::fflush(stdout);
      ck_assert(sigma_dot < 0 && want > 0 && want < 1.0 / kDt);
      ck_assert_msg(std::fabs(rho_r - want) <= 1e-5 * want, "rho_r %.12g, want %.12g", rho_r, want);
      ck_assert(std::fabs(whole - want) > 0.1 * want);
      // all of it along v_k (share 1 with the arrival rate), joint 2 held
      ck_assert_msg((brake + rho_r * qd).norm() <= 1e-9 * brake.norm(), "off v_k by %g", (brake + rho_r * qd).norm());
      ck_assert(brake[j] == 0.0);
    }
}
END_TEST

}  // namespace

int main() {
  make_suite("part_resolve", {t_margin, t_task_force, t_any_limit, t_taken_lower, t_removed_per_part, t_reduced_rho_r,
                              t_puma});
  return hdrac_check_main();
}
