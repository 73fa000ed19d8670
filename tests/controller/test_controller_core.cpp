// The controller core against the paper's own claims. Tolerances: identities between two exact formulas of
// the same solution 1e-9 (a few hundred flops on values of order 1-1e3 in double precision, with the
// paper's damping rho2 contributing below 1e-12 far from singularities); closed-loop figures of the ideal
// computed-torque simulation carry the tolerance stated at each assertion, set from the measured figure
// and the paper's own precision (it quotes figures to 1-3 digits).
#define EIGEN_RUNTIME_NO_MALLOC
#include <hdrac/control/controller.hpp>
#include <hdrac/control/damping.hpp>
#include <hdrac/control/dddlsm.hpp>
#include <hdrac/control/law.hpp>
#include <hdrac/config/initial_state.hpp>
#include <hdrac/control/orientation.hpp>
#include <hdrac/control/simulate.hpp>
#include <hdrac/control/singular.hpp>
#include <hdrac/control/trajectory.hpp>

#include <cfloat>
#include <cstring>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>

#include "check_main.h"  // (check.h) after the standard headers: it defines a macro named fail

#include "check_suite.hpp"

extern "C" {
#include "alloc_count.h"
}

using namespace hdrac;
using namespace hdrac::control;

namespace {

const robot::Model& model() {
  static const robot::Model m = robot::Model::load(std::getenv("HDRAC_URDF") ? std::getenv("HDRAC_URDF")
                                                                              : HDRAC_DEFAULT_URDF);
  return m;
}

ControllerConfig cfg(Scheme s, Variant v, Task t, Damping d = Damping::Rho2) {
  ControllerConfig c;
  c.scheme = s;
  c.variant = v;
  c.task = t;
  c.damping = d;
  return c;
}

unsigned rng = 2024u;
double urand(double lo, double hi) {
  rng = rng * 1103515245u + 12345u;
  return lo + (hi - lo) * ((rng >> 8) & 0xffffff) / double(0xffffff);
}
Vec6 random_q() {
  Vec6 q;
  for (int i = 0; i < 6; ++i) q[i] = urand(-M_PI, M_PI);
  return q;
}

const Scheme kSchemes[] = {Scheme::RAC, Scheme::DARAC, Scheme::DRRAC, Scheme::HDRAC};
const Variant kVariants[] = {Variant::DDDLSM, Variant::SVD, Variant::DLSM};
const Task kTasks[] = {Task::Position, Task::Pose};

// Task Jacobian, J qd-dot term and controlled point, as the core should see them.
struct TaskTerms {
  Eigen::MatrixXd J;
  Eigen::VectorXd jdqd, x;
};
TaskTerms task_terms(Task t, const Vec6& q, const Vec6& qd) {
  robot::Kinematics k;
  robot::forward_kinematics(model(), q, k);
  TaskTerms r;
  if (t == Task::Pose) {
    Mat6 J;
    Vec6 j;
    robot::tool_jacobian(model(), k, J);
    robot::tool_jdot_qdot(model(), k, qd, j);
    r.J = J;
    r.jdqd = j;
    r.x = k.tool.p;
  } else {
    robot::Mat36 Jw;
    Vec3 j;
    robot::wrist_jacobian(model(), k, Jw);
    robot::wrist_jdot_qdot(model(), k, qd, j);
    r.J = Jw.leftCols<3>();
    r.jdqd = j;
    r.x = k.wrist_center;
  }
  return r;
}

// The task error (position, and Luh's orientation error in the pose task) for the terms of task_terms.
Eigen::VectorXd task_error(const TaskTerms& tt, const Vec6& q, const Input& in) {
  const int n = int(tt.J.rows());
  Eigen::VectorXd e = Eigen::VectorXd::Zero(n);
  e.head(3) = in.target_position - tt.x;
  if (n == 6) {
    Vec3 eo;
    double th;
    robot::Kinematics k;
    robot::forward_kinematics(model(), q, k);
    orientation_error(OrientationError::Sin, k.tool.R, robot::rotation_from_quaternion(in.target_orientation), eo, th);
    e.tail(3) = eo;
  }
  return e;
}

// A configuration far from every singularity: |M|, |N| >= 0.12, |S5| >= 0.3 and the task Jacobians'
// smallest singular values >= 0.12 (rho2 there is below 1e-7, rho2^2 / sigma^2 below 1e-12).
Vec6 far_configuration() {
  for (;;) {
    Vec6 q = random_q();
    const robot::Singularity s = robot::singularity(model().puma, q);
    if (std::fabs(s.M) < 0.12 || std::fabs(s.N) < 0.12 || std::fabs(s.S5) < 0.3) continue;
    bool ok = true;
    for (Task t : kTasks) {
      const TaskTerms tt = task_terms(t, q, Vec6::Zero());
      Eigen::JacobiSVD<Eigen::MatrixXd> svd(tt.J);
      if (svd.singularValues().minCoeff() < 0.12) ok = false;
    }
    if (ok) return q;
  }
}

Input input_near(const Vec6& q, const Vec6& qd, Task t) {
  Input in;
  in.q = q;
  in.qd = qd;
  robot::Kinematics k;
  robot::forward_kinematics(model(), q, k);
  in.target_position = (t == Task::Pose ? k.tool.p : k.wrist_center) + Vec3(0.03, -0.02, 0.04);
  const Mat3 R = Eigen::AngleAxisd(0.2, Vec3(1, 2, 3).normalized()).toRotationMatrix() * k.tool.R;
  in.target_orientation = robot::quaternion_from_rotation(R);
  in.use_orientation = t == Task::Pose;
  in.hold_q456 = q.tail<3>() + Vec3(0.05, -0.03, 0.02);
  return in;
}

// The first n entries as a dynamic vector (n = 3 or 6 is known only at run time).
Eigen::VectorXd head(const Vec6& v, int n) {
  Eigen::VectorXd r(n);
  for (int i = 0; i < n; ++i) r[i] = v[i];
  return r;
}

Vec6 random_qd(double scale) {
  Vec6 qd;
  for (int i = 0; i < 6; ++i) qd[i] = urand(-scale, scale);
  return qd;
}

// Example start postures (section 5): right arm, elbow up, tool along +z.
Vec6 start(Task t, const Vec3& p) { return hdrac::start_joints(model(), t, p, Vec4(1, 0, 0, 0), -1, +1); }

std::vector<IdealSimSample> run_example(const ControllerConfig& c, Task t, const Vec3& from, const Vec3& target,
                                        double duration, bool use_orientation = false, bool kick = false) {
  const Controller ctl(model(), c);
  IdealSimSetup s;
  s.q0 = start(t, from);
  s.target.target_position = target;
  s.target.use_orientation = use_orientation;
  s.duration = duration;
  s.kick.enabled = kick;
  return simulate_ideal(ctl, s);
}

const IdealSimSample& at(const std::vector<IdealSimSample>& r, double t) {
  const size_t i = static_cast<size_t>(std::lround(t / 0.003));
  ck_assert_uint_lt(i, r.size());
  return r[i];
}

// Bitwise equality of every value of two outputs (field by field: the structs have padding).
template <typename T>
bool bits(const T& a, const T& b) {
  return std::memcmp(&a, &b, sizeof(T)) == 0;
}
template <typename D>
bool bits(const Eigen::MatrixBase<D>& a, const Eigen::MatrixBase<D>& b) {
  return std::memcmp(a.derived().data(), b.derived().data(), sizeof(double) * a.size()) == 0;
}
bool same_bits(const Output& x, const Output& y) {
  const Diagnostics &a = x.diag, &b = y.diag;
  return bits(x.qdd, y.qdd) && bits(x.tau, y.tau) && bits(a.ee_position, b.ee_position) &&
         bits(a.ee_orientation, b.ee_orientation) && bits(a.wrist_center, b.wrist_center) &&
         bits(a.controlled_point, b.controlled_point) && bits(a.target_position, b.target_position) &&
         bits(a.target_orientation, b.target_orientation) && bits(a.position_error, b.position_error) &&
         bits(a.orientation_error, b.orientation_error) && bits(a.singular_values, b.singular_values) &&
         bits(a.task_dof, b.task_dof) && bits(a.M, b.M) && bits(a.N, b.N) && bits(a.S5, b.S5) &&
         bits(a.sigma_min, b.sigma_min) && bits(a.rho, b.rho) && bits(a.rho_M, b.rho_M) && bits(a.rho_N, b.rho_N) &&
         bits(a.rho_S5, b.rho_S5) && bits(a.rho_r, b.rho_r) && bits(a.lyapunov, b.lyapunov) && bits(a.qdd, b.qdd) &&
         bits(a.torque, b.torque) && bits(a.limits.scale, b.limits.scale) && bits(a.limits.joint, b.limits.joint) &&
         bits(a.limits.kind, b.limits.kind) && a.limits.infeasible == b.limits.infeasible;
}

}  // namespace

// ---------------------------------------------------------------------------------------------- damping
START_TEST(t_damping_peak_25) {
  // Section 4.4: with (57)-(59) the one-dimensional DLS solution sigma/(sigma^2+rho^2) (a* = 1) peaks at
  // about 25; rho2's peak is at sigma = rho_max = 0.02, exactly 1/(2 rho_max). rho3 and rho4 were fitted to
  // 25 with 4-digit constants (0.02578, 0.02041), hence 0.1 % on their peaks.
  const DampingParams p;
  const Damping kinds[] = {Damping::Rho2, Damping::Rho3, Damping::Rho4};
  for (Damping d : kinds) {
    double best = 0, arg = 0;
    for (int i = 0; i <= 200000; ++i) {
      const double s = i * 1e-6;
      const double v = damped_inverse(s, damping_factor(d, p, s));
      if (v > best) {
        best = v;
        arg = s;
      }
    }
    ck_assert_msg(std::fabs(best - 25.0) < 0.05, "rho%d: peak %.6f at %.6f", int(d) + 1, best, arg);
    if (d == Damping::Rho2) {
      ck_assert_msg(std::fabs(best - 25.0) < 1e-9, "rho2 peak %.12f", best);
      // The peak is flat to the 4th order (the first three derivatives vanish), so the grid's argmax is
      // within a few 1e-4 of 0.02.
      ck_assert_msg(std::fabs(arg - 0.02) < 1e-3, "rho2 argmax %.6f", arg);
    }
  }
  ck_assert(std::fabs(damped_inverse(0.02, damping_factor(Damping::Rho1, p, 0.02)) - 25.0) < 1e-12);
}
END_TEST

START_TEST(t_damping_values) {
  const DampingParams p;
  // rho2 ~ 0 at the edge of the singular region: 0.02 e^-8.
  const double r2 = damping_factor(Damping::Rho2, p, 0.1);
  ck_assert_msg(r2 < 1e-5 && std::fabs(r2 - 0.02 * std::exp(-8.0)) < 1e-15, "rho2(0.1) = %g", r2);
  ck_assert(damping_factor(Damping::Rho3, p, 0.1) == 0.0 && damping_factor(Damping::Rho4, p, 0.1) == 0.0);
  ck_assert(std::fabs(damping_factor(Damping::Rho3, p, 0.0) - 0.02578) < 1e-15);
  ck_assert(std::fabs(damping_factor(Damping::Rho4, p, 0.0) - 0.02041) < 1e-15);
  ck_assert(std::fabs(damping_factor(Damping::Rho3, p, 0.05) - 0.01289) < 1e-15);
  ck_assert(std::fabs(damping_factor(Damping::Rho4, p, 0.05) - 0.02041 * std::sqrt(0.75)) < 1e-15);
  for (double s : {0.0, 0.3, 1.0}) ck_assert(damping_factor(Damping::Rho1, p, s) == 0.02);
  // (62)-(64) for M, N (negative values enter as |.|) and S5.
  for (double s : {-0.05, -0.01, 0.0, 0.013, 0.02, 0.04, 0.07}) {
    const double e62 = 0.02 * std::exp(-1250.0 * (std::fabs(s) - 0.02) * (std::fabs(s) - 0.02));
    const double e64 = 0.01 * std::exp(-5000.0 * (std::fabs(s) - 0.01) * (std::fabs(s) - 0.01));
    ck_assert_msg(std::fabs(damping_factor(Damping::Rho2, p, s) - e62) < 1e-15, "(62) at %g", s);
    ck_assert_msg(std::fabs(damping_factor_s5(Damping::Rho2, p, s) - e64) < 1e-15, "(64) at %g", s);
  }
  // (29) with dt = 3 ms, delta = 0.02.
  ck_assert(std::fabs(velocity_damping_rate(0.0, 0.003, 0.02) - 1.0 / 0.003) < 1e-9);
  ck_assert(std::fabs(velocity_damping_rate(0.01, 0.003, 0.02) - 0.5 / 0.003) < 1e-9);
  ck_assert(std::fabs(velocity_damping_rate(-0.015, 0.003, 0.02) - 0.25 / 0.003) < 1e-9);
  ck_assert(velocity_damping_rate(0.02, 0.003, 0.02) == 0.0 && velocity_damping_rate(0.5, 0.003, 0.02) == 0.0);
}
END_TEST

START_TEST(t_orientation_errors) {
  // A rotation of theta = 0.7 rad about u from R to R_d: each f(theta) u of Theorem 1, and (34).
  const Vec3 u = Vec3(1, -2, 0.5).normalized();
  const Mat3 R = Eigen::AngleAxisd(1.1, Vec3(0.3, 0.1, -1).normalized()).toRotationMatrix();
  const double th = 0.7;
  const Mat3 Rd = Eigen::AngleAxisd(th, u).toRotationMatrix() * R;
  const struct {
    OrientationError k;
    double f, V;
  } cases[] = {{OrientationError::Theta, th, th * th / 2},
               {OrientationError::TanHalf, std::tan(th / 2), -2 * std::log(std::cos(th / 2))},
               {OrientationError::Sin, std::sin(th), 1 - std::cos(th)},
               {OrientationError::SinHalf, std::sin(th / 2), 2 * (1 - std::cos(th / 2))}};
  for (const auto& c : cases) {
    Vec3 e;
    double theta;
    ck_assert(orientation_error(c.k, R, Rd, e, theta));
    ck_assert_msg((e - c.f * u).norm() < 1e-12, "kind %d: |e - f u| = %g", int(c.k), (e - c.f * u).norm());
    ck_assert(std::fabs(theta - th) < 1e-12);
    ck_assert(std::fabs(orientation_potential(c.k, th) - c.V) < 1e-12);
  }
  // theta u stays finite and exact at a tiny angle.
  Vec3 e;
  double theta;
  // (A rotation matrix resolves angles to about 1e-16 absolute.)
  ck_assert(orientation_error(OrientationError::Theta, R, Eigen::AngleAxisd(1e-7, u).toRotationMatrix() * R, e, theta));
  ck_assert_msg((e - 1e-7 * u).norm() < 1e-15, "%g", (e - 1e-7 * u).norm());
  // Rodrigues parameters are infinite at theta = pi.
  ck_assert(!orientation_error(OrientationError::TanHalf, R, Eigen::AngleAxisd(M_PI, u).toRotationMatrix() * R, e, theta));
}
END_TEST

// ------------------------------------------------------------------------------------------------- laws
START_TEST(t_dddlsm_zero_damping_is_inverse) {
  // Table I Steps II-IV with the two typo fixes and zero damping equal J^-1 abar (pose) and Jw^-1 a
  // (position) wherever J is invertible; relative 1e-9 (conditioning: configurations with |M|,|N|,|S5| > 0.02).
  int n = 0;
  while (n < 200) {
    const Vec6 q = random_q();
    const robot::Singularity s = robot::singularity(model().puma, q);
    if (std::fabs(s.M) < 0.02 || std::fabs(s.N) < 0.02 || std::fabs(s.S5) < 0.02) continue;
    ++n;
    robot::Kinematics k;
    robot::forward_kinematics(model(), q, k);
    Mat6 J;
    robot::tool_jacobian(model(), k, J);
    Vec6 a = random_qd(5.0);
    Vec6 abar;
    abar << k.frame[2].R.transpose() * a.head<3>(), k.frame[4].R.transpose() * a.tail<3>();
    Vec6 xi;
    dddlsm_solve_pose(model().puma, q, abar, {}, xi);
    const Vec6 ref = J.fullPivLu().solve(a);
    ck_assert_msg((xi - ref).norm() <= 1e-9 * ref.norm(), "pose: %g vs |ref| %g", (xi - ref).norm(), ref.norm());
    robot::Mat36 Jw;
    robot::wrist_jacobian(model(), k, Jw);
    Vec3 x3;
    dddlsm_solve_position(model().puma, q, k.frame[2].R.transpose() * a.head<3>(), {}, x3);
    const Vec3 ref3 = Jw.leftCols<3>().fullPivLu().solve(a.head<3>());
    ck_assert_msg((x3 - ref3).norm() <= 1e-9 * ref3.norm(), "position: %g", (x3 - ref3).norm());
  }
}
END_TEST

START_TEST(t_far_all_equal) {
  // Far from singularities HDRAC = DARAC = RAC, in every variant and task, to 1e-9; and RAC's command
  // realises a* exactly: J qdd* + Jdot qd = a_d + Kd (v_d - J qd) + Kp eps.
  for (int trial = 0; trial < 10; ++trial) {
    const Vec6 q = far_configuration();
    const Vec6 qd = random_qd(0.5);
    for (Task t : kTasks) {
      Input in = input_near(q, qd, t);
      in.desired_velocity = random_qd(0.1);
      in.desired_acceleration = random_qd(0.2);
      Output ref;
      ck_assert(Controller(model(), cfg(Scheme::RAC, Variant::SVD, t)).step(in, ref) == Status::Ok);
      for (Variant v : kVariants)
        for (Scheme s : {Scheme::RAC, Scheme::DARAC, Scheme::HDRAC}) {
          Output out;
          ck_assert(Controller(model(), cfg(s, v, t)).step(in, out) == Status::Ok);
          ck_assert_msg((out.qdd - ref.qdd).norm() < 1e-9, "task %d variant %d scheme %d: %g (|qdd| %g)", int(t),
                        int(v), int(s), (out.qdd - ref.qdd).norm(), ref.qdd.norm());
          ck_assert(out.diag.rho_r == 0.0);
        }
      const TaskTerms tt = task_terms(t, q, qd);
      const int n = int(tt.J.rows());
      const ControllerConfig c;
      const Eigen::VectorXd eps = task_error(tt, q, in);
      const Eigen::VectorXd qdn = head(qd, n), lhs = tt.J * head(ref.qdd, n) + tt.jdqd;
      const Eigen::VectorXd rhs =
          head(in.desired_acceleration, n) + c.kd * (head(in.desired_velocity, n) - tt.J * qdn) + c.kp * eps;
      ck_assert_msg((lhs - rhs).norm() < 1e-9, "a* mismatch %g", (lhs - rhs).norm());
      if (t == Task::Position) {
        const Vec3 hold = c.kp * (in.hold_q456 - q.tail<3>()) - c.kd * qd.tail<3>();
        ck_assert((ref.qdd.tail<3>() - hold).norm() < 1e-12);
      }
    }
  }
}
END_TEST

START_TEST(t_svd_forms_match_23) {
  // Near a singularity (rho, rho_r > 0): the dlsm form equals (23) written with matrices,
  // (J^T J + rho^2 I)^-1 (J^T a* - rho_r rho^2 qd), and DRRAC is (23) with rho_r = 1/dt. 1e-9 relative.
  const Vec6 q = start(Task::Pose, Vec3(-0.0203, 0.1501, 0.87));  // near the arm-up pose: M, N, S5 small
  const Vec6 qd = random_qd(0.4);
  for (Task t : kTasks)
    for (Scheme s : {Scheme::DARAC, Scheme::HDRAC, Scheme::DRRAC}) {
      Input in = input_near(q, qd, t);
      const ControllerConfig c = cfg(s, Variant::DLSM, t);
      Output out;
      ck_assert(Controller(model(), c).step(in, out) == Status::Ok);
      const TaskTerms tt = task_terms(t, q, qd);
      const int n = int(tt.J.rows());
      // a* from RAC's identity: J qdd_rac = a* for the same input (far-test above), computed here directly.
      Output rac;
      Controller(model(), cfg(Scheme::RAC, Variant::SVD, t)).step(in, rac);
      const Eigen::VectorXd a = tt.J * head(rac.qdd, n);
      const double rho = out.diag.rho, rr = out.diag.rho_r;
      ck_assert(rho > 1e-4);
      if (s == Scheme::HDRAC) ck_assert(rr > 0 && std::fabs(rr - velocity_damping_rate(out.diag.sigma_min, 0.003, 0.02)) < 1e-9);
      if (s == Scheme::DRRAC) ck_assert(std::fabs(rr - 1 / 0.003) < 1e-9);
      if (s == Scheme::DARAC) ck_assert(rr == 0.0);
      const Eigen::MatrixXd A = tt.J.transpose() * tt.J + rho * rho * Eigen::MatrixXd::Identity(n, n);
      const Eigen::VectorXd ref = A.ldlt().solve(tt.J.transpose() * a - rr * rho * rho * head(qd, n));
      ck_assert_msg((head(out.qdd, n) - ref).norm() <= 1e-9 * (1 + ref.norm()), "task %d scheme %d: %g (|ref| %g)",
                    int(t), int(s), (head(out.qdd, n) - ref).norm(), ref.norm());
      // (44) = (23): the dddlsm rewriting holds for the svd form too (checked through the identity).
      const Eigen::VectorXd alt = A.ldlt().solve(tt.J.transpose() * (a + rr * tt.J * head(qd, n))) - rr * head(qd, n);
      ck_assert((alt - ref).norm() <= 1e-9 * (1 + ref.norm()));
    }
}
END_TEST

START_TEST(t_computed_torque) {
  // (4): tau = M(q) qdd* + f(q, qd), f by Newton-Euler with qdd = 0. 1e-9 relative to |tau|.
  const Vec3 g(0, 0, -9.81);
  for (int i = 0; i < 5; ++i) {
    const Vec6 q = random_q(), qd = random_qd(1.0);
    for (Task t : kTasks) {
      const Input in = input_near(q, qd, t);
      Output out;
      Controller(model(), cfg(Scheme::HDRAC, Variant::SVD, t), g).step(in, out);
      const Vec6 ref = robot::mass_matrix(model(), q) * out.qdd + robot::inverse_dynamics(model(), q, qd, Vec6::Zero(), g);
      ck_assert_msg((out.tau - ref).norm() <= 1e-9 * (1 + ref.norm()), "%g", (out.tau - ref).norm());
      ck_assert(out.diag.torque == out.tau && out.diag.qdd == out.qdd);
    }
  }
}
END_TEST

START_TEST(t_bounded_at_singular) {
  // At the arm-up pose (q5 = 0 exactly; M = b3 b4 = 0.0088, N = -b4: three near-degenerate directions) with
  // a target 0.3 m away: every damped law returns a finite command. In the svd/dlsm forms with rho2 each
  // direction's gain is sigma/(sigma^2 + rho2(sigma)^2) <= 25 (section 4.4) and the velocity term is at most
  // rho_r |qd|, so |qdd*| <= 25 |a*| + |qd|/dt exactly; dddlsm's triangular solve (47)-(52) chains the
  // damped gains, bounded here by 25^2 |a*| + |qd|/dt. RAC reports Singular with a finite braking command.
  Vec6 q;
  q << 0, -M_PI / 2, M_PI / 2, 0, 0, 0;
  const Vec6 qd = random_qd(0.3);
  for (Task t : kTasks) {
    Input in = input_near(q, qd, t);
    in.target_position += Vec3(0.2, -0.2, -0.1);
    Output rac;
    ck_assert(Controller(model(), cfg(Scheme::RAC, Variant::SVD, t)).step(in, rac) ==
              (t == Task::Pose ? Status::Singular : Status::Ok));
    if (t == Task::Pose) {
      ck_assert(rac.qdd.allFinite() && rac.tau.allFinite());
      ck_assert((rac.qdd + 16.0 * qd).norm() < 1e-12);
    }
    // |a*| from the undamped problem's right-hand side: Kp eps - Kd J qd - Jdot qd (+ orientation).
    const TaskTerms tt = task_terms(t, q, qd);
    const int n = int(tt.J.rows());
    const Eigen::VectorXd eps = task_error(tt, q, in);
    const double a_norm = (64.0 * eps - 16.0 * tt.J * head(qd, n) - tt.jdqd).norm();
    for (Scheme s : {Scheme::DARAC, Scheme::HDRAC, Scheme::DRRAC})
      for (Variant v : kVariants) {
        Output out;
        ck_assert(Controller(model(), cfg(s, v, t)).step(in, out) == Status::Ok);
        const double bound = (v == Variant::DDDLSM ? 625.0 : 25.0) * a_norm + head(qd, n).norm() / 0.003;
        ck_assert_msg(head(out.qdd, n).allFinite() && head(out.qdd, n).norm() <= bound,
                      "task %d scheme %d variant %d: |qdd| %g > %g", int(t), int(s), int(v), head(out.qdd, n).norm(), bound);
      }
  }
}
END_TEST

// ------------------------------------------------------------------------------------------- degenerate
START_TEST(t_eq28_one_sample) {
  // (28): with rho_r = 1/dt (HDRAC at sigma_min = 0, and DRRAC) one ideal sample qd <- qd + dt qdd* removes
  // the velocity along the degenerated direction: |v_n^T qd+| <= 1e-9 |qd| (rho^2/(sigma^2+rho^2) = 1 - 1e-30
  // there). DARAC leaves that component unchanged (its gamma_n = 0). dddlsm: the damped coordinate
  // (q4 at S5 = 0, q1 at N = 0) is zeroed, qd+_i = dt xi_i with xi_i = 0.
  Vec6 q_up;
  q_up << 0, -M_PI / 2, M_PI / 2, 0, 0, 0;                   // S5 = 0 exactly
  const Vec6 q_n = start(Task::Position, Vec3(0, 0.1501, 0.8));  // N = 0 (wrist on the circle)
  ck_assert(std::fabs(robot::singularity(model().puma, q_n).N) < 1e-12);
  const struct {
    Task t;
    const Vec6& q;
    int dd_coord;
  } cases[] = {{Task::Pose, q_up, 3}, {Task::Position, q_n, 0}};
  for (const auto& cs : cases) {
    const Vec6 qd = random_qd(0.5);
    const Input in = input_near(cs.q, qd, cs.t);
    const TaskTerms tt = task_terms(cs.t, cs.q, qd);
    const int n = int(tt.J.rows());
    Eigen::JacobiSVD<Eigen::MatrixXd> svd(tt.J, Eigen::ComputeFullV);
    ck_assert(svd.singularValues()[n - 1] < 1e-12);
    const Eigen::VectorXd vn = svd.matrixV().col(n - 1);
    const double before = vn.dot(head(qd, n));
    ck_assert(std::fabs(before) > 1e-3);
    for (Variant v : kVariants)
      for (Scheme s : {Scheme::HDRAC, Scheme::DRRAC, Scheme::DARAC}) {
        Output out;
        ck_assert(Controller(model(), cfg(s, v, cs.t)).step(in, out) == Status::Ok);
        const Vec6 next = qd + 0.003 * out.qdd;
        if (s != Scheme::DARAC) ck_assert(std::fabs(out.diag.rho_r - 1 / 0.003) < 1e-6);
        if (v == Variant::DDDLSM) {
          if (s != Scheme::DARAC) ck_assert_msg(std::fabs(next[cs.dd_coord]) < 1e-12, "dd coord %g", next[cs.dd_coord]);
          continue;
        }
        const double after = vn.dot(head(next, n));
        if (s == Scheme::DARAC)
          ck_assert_msg(std::fabs(after - before) < 1e-9, "darac changed v_n^T qd: %g -> %g", before, after);
        else
          ck_assert_msg(std::fabs(after) < 1e-9 * qd.norm(), "task %d variant %d scheme %d: %g -> %g", int(cs.t),
                        int(v), int(s), before, after);
      }
  }
}
END_TEST

START_TEST(t_lyapunov) {
  // (32) along an ideal closed loop (pose task, target = the start pose) from the wrist singularity with the
  // self-motion qd4 = -qd6 = 0.5 rad/s, in the svd and dlsm forms (which (32) is written for), at q5 = 0 and
  // q5 = 0.005 (inside the deceleration region delta = 0.02): under HDRAC V never increases (1e-12 V0 of
  // rounding) and falls below 1e-4 V0 within 2 s; under DARAC (38) the degenerate velocity persists
  // (qd4 >= 0.4 rad/s, qd4 + qd6 ~ 0 after 2 s) and V stays above half its start.
  for (double q5 : {0.0, 0.005})
    for (Variant v : {Variant::SVD, Variant::DLSM})
      for (Scheme s : {Scheme::HDRAC, Scheme::DARAC}) {
        const Controller ctl(model(), cfg(s, v, Task::Pose));
        IdealSimSetup su;
        su.q0 << 0, -M_PI / 2, M_PI / 2, 0, q5, 0;
        robot::Kinematics k;
        robot::forward_kinematics(model(), su.q0, k);
        su.target.target_position = k.tool.p;
        su.target.target_orientation = robot::quaternion_from_rotation(k.tool.R);
        su.target.use_orientation = true;
        su.qd0 << 0, 0, 0, 0.5, 0, -0.5;
        su.duration = 2.0;
        const auto r = simulate_ideal(ctl, su);
        const double V0 = r.front().diag.lyapunov, V1 = r.back().diag.lyapunov;
        ck_assert(V0 > 1e-5);
        if (s == Scheme::HDRAC) {
          for (size_t i = 1; i < r.size(); ++i)
            ck_assert_msg(r[i].diag.lyapunov <= r[i - 1].diag.lyapunov + 1e-12 * V0, "q5 %g variant %d: V rises at %g s",
                          q5, int(v), r[i].t);
          ck_assert_msg(V1 < 1e-4 * V0, "q5 %g variant %d: V %g -> %g", q5, int(v), V0, V1);
          ck_assert(std::fabs(r.back().qd[3]) < 1e-3 && std::fabs(r.back().qd[5]) < 1e-3);
        } else {
          ck_assert_msg(r.back().qd[3] >= 0.4 && std::fabs(r.back().qd[3] + r.back().qd[5]) < 1e-3,
                        "q5 %g variant %d: qd4 %g qd6 %g", q5, int(v), r.back().qd[3], r.back().qd[5]);
          ck_assert(V1 > 0.5 * V0);
        }
      }
}
END_TEST

START_TEST(t_lyapunov_wrist_centre) {
  // The same at the wrist-centre degeneracy (position task, wrist on the N = 0 circle, target = the start,
  // qd123 = 0.5 v_3 along Jw's null direction), in all three forms. HDRAC: V never increases (1e-12 V0),
  // V(2 s) < 1e-6 V0, |qd| < 1e-6 (measured 5e-14 V0, 6e-9 rad/s). DARAC: the motion persists,
  // |qd(2 s)| > 0.01 rad/s (measured 0.035) and V(2 s) > 1e-2 V0 (measured 4e-2).
  const Vec6 q0 = start(Task::Position, Vec3(0, 0.1501, 0.8));
  robot::Kinematics k;
  robot::forward_kinematics(model(), q0, k);
  robot::Mat36 Jw;
  robot::wrist_jacobian(model(), k, Jw);
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(Eigen::MatrixXd(Jw.leftCols<3>()), Eigen::ComputeFullV);
  ck_assert(svd.singularValues()[2] < 1e-12);
  for (Variant v : kVariants)
    for (Scheme s : {Scheme::HDRAC, Scheme::DARAC}) {
      IdealSimSetup su;
      su.q0 = q0;
      for (int i = 0; i < 3; ++i) su.qd0[i] = 0.5 * svd.matrixV()(i, 2);
      su.target.target_position = k.wrist_center;
      su.duration = 2.0;
      const auto r = simulate_ideal(Controller(model(), cfg(s, v, Task::Position)), su);
      const double V0 = r.front().diag.lyapunov, V1 = r.back().diag.lyapunov;
      if (s == Scheme::HDRAC) {
        for (size_t i = 1; i < r.size(); ++i)
          ck_assert_msg(r[i].diag.lyapunov <= r[i - 1].diag.lyapunov + 1e-12 * V0, "variant %d: V rises at %g s",
                        int(v), r[i].t);
        ck_assert_msg(V1 < 1e-6 * V0 && r.back().qd.norm() < 1e-6, "variant %d: V %g -> %g, |qd| %g", int(v), V0, V1,
                      r.back().qd.norm());
      } else {
        ck_assert_msg(r.back().qd.norm() > 0.01 && V1 > 1e-2 * V0, "variant %d: |qd| %g V %g -> %g", int(v),
                      r.back().qd.norm(), V0, V1);
      }
    }
}
END_TEST

// --------------------------------------------------------------------------------------------- examples
START_TEST(t_example2) {
  // Target (-0.05, 0.05, 0.8) inside the N = 0 circle (radius d2 - d3 = 0.1501). The nearest boundary point
  // is 0.1501 (-1, 1)/sqrt2 = (-0.10614, 0.10614, 0.8), 0.1501 - 0.0707 = 79.39 mm from the target.
  // HDRAC: rests there at 4 s (within 0.5 mm, |qd| < 1e-3; measured 0.02 mm, 4e-4), never crossing the
  // circle after 0.5 s. DARAC: keeps crossing it (N changes sign >= 4 times in [1, 4] s; measured ~10) with
  // joint speeds above 1 rad/s in the last second (measured ~4-5 rad/s).
  const Vec3 from(-0.1, 0.2, 0.8), target(-0.05, 0.05, 0.8);
  const Vec3 nearest(-0.1501 / std::sqrt(2.0), 0.1501 / std::sqrt(2.0), 0.8);
  const auto hd = run_example(cfg(Scheme::HDRAC, Variant::DDDLSM, Task::Position), Task::Position, from, target, 4.0);
  const auto da = run_example(cfg(Scheme::DARAC, Variant::DDDLSM, Task::Position), Task::Position, from, target, 4.0);
  const IdealSimSample& end = hd.back();
  ck_assert_msg((end.diag.controlled_point - nearest).norm() < 5e-4, "HDRAC rests at (%g %g %g)",
                end.diag.controlled_point.x(), end.diag.controlled_point.y(), end.diag.controlled_point.z());
  ck_assert_msg(std::fabs(end.diag.position_error - 0.0794) < 5e-4, "HDRAC error %g", end.diag.position_error);
  ck_assert_msg(end.qd.norm() < 1e-3, "HDRAC |qd| %g", end.qd.norm());
  auto crossings = [](const std::vector<IdealSimSample>& r, double t0) {
    int c = 0;
    for (size_t i = 1; i < r.size(); ++i)
      if (r[i].t >= t0 && (r[i].diag.N > 0) != (r[i - 1].diag.N > 0)) ++c;
    return c;
  };
  ck_assert_int_eq(crossings(hd, 0.5), 0);
  const int dc = crossings(da, 1.0);
  ck_assert_msg(dc >= 4, "DARAC crossings %d", dc);
  double vmax = 0;
  for (const auto& x : da)
    if (x.t >= 3.0) vmax = std::max(vmax, x.qd.head<3>().norm());
  ck_assert_msg(vmax > 1.0, "DARAC max |qd| in the last second %g", vmax);
  for (const auto& x : da) ck_assert(x.status == Status::Ok && x.diag.torque.allFinite());
}
END_TEST

START_TEST(t_example3) {
  // Pose task, tool up, from the tool point (-0.1, 0.2, 0.94) to the arm-up pose (q5 = 0), kick of 0.5 rad/s
  // on qd4 at 2 s. Before the kick the setup is symmetric: qd4 = 0 (to 1e-9). After it DARAC keeps the
  // self-motion qd4 = -qd6 (at 4 s |qd4| > 0.1 rad/s, |qd4 + qd6| < 1 % of it; measured 0.155), HDRAC stops
  // both (|qd4|, |qd6| < 5e-3 at 4 s; measured 1e-3).
  const Vec3 from(-0.1, 0.2, 0.94), target(-0.0203, 0.1501, 1.0049);
  const auto hd = run_example(cfg(Scheme::HDRAC, Variant::DDDLSM, Task::Pose), Task::Pose, from, target, 4.0, true, true);
  const auto da = run_example(cfg(Scheme::DARAC, Variant::DDDLSM, Task::Pose), Task::Pose, from, target, 4.0, true, true);
  ck_assert(std::fabs(at(da, 1.995).qd[3]) < 1e-9 && std::fabs(at(hd, 1.995).qd[3]) < 1e-9);
  const Vec6 d = da.back().qd, h = hd.back().qd;
  ck_assert_msg(std::fabs(d[3]) > 0.1 && std::fabs(d[3] + d[5]) < 0.01 * std::fabs(d[3]), "DARAC qd4 %g qd6 %g", d[3], d[5]);
  ck_assert_msg(std::fabs(h[3]) < 5e-3 && std::fabs(h[5]) < 5e-3, "HDRAC qd4 %g qd6 %g", h[3], h[5]);
  ck_assert(std::fabs(da.back().diag.S5) < 0.01);
  ck_assert(hd.back().diag.position_error < 1e-3 && da.back().diag.position_error < 1e-3);
}
END_TEST

START_TEST(t_example4) {
  // From (-0.1, 0.2, 0.8) to the singular point (0, 0.1501, 0.8). At 1.2 s DRRAC is clearly behind: about
  // 2 mm left (1.5-3 mm; measured 2.19), more than twice HDRAC's (measured 0.60 mm) and DARAC's (0.12 mm),
  // both below 1 mm.
  const Vec3 from(-0.1, 0.2, 0.8), target(0, 0.1501, 0.8);
  double e[3];
  const Scheme s[3] = {Scheme::DARAC, Scheme::DRRAC, Scheme::HDRAC};
  for (int i = 0; i < 3; ++i)
    e[i] = at(run_example(cfg(s[i], Variant::DDDLSM, Task::Position), Task::Position, from, target, 1.2), 1.2)
               .diag.position_error;
  ck_assert_msg(e[1] > 1.5e-3 && e[1] < 3e-3, "DRRAC %g", e[1]);
  ck_assert_msg(e[0] < 1e-3 && e[2] < 1e-3, "DARAC %g HDRAC %g", e[0], e[2]);
  ck_assert_msg(e[1] > 2 * std::max(e[0], e[2]), "DRRAC %g vs %g %g", e[1], e[0], e[2]);
}
END_TEST

START_TEST(t_example5) {
  // From (0, 0.1501, 0.8) moved 1e-4 m radially off the N = 0 circle, to (0, 0.2, 0.8), HDRAC with each
  // damping factor: the time the wrist centre needs to move 1 mm. rho2 leaves first (measured 0.126 s), then
  // rho4 and rho1 (0.153, 0.156 s), then rho3 (0.171 s); margins of at least 3 ticks between rho2 and the
  // rest and between rho1/rho4 and rho3. All reach the target (< 1 mm by 1 s, < 1e-5 m by 3 s).
  const Vec3 from = hdrac::radial_offset(Vec3(0, 0.1501, 0.8), 1e-4);
  ck_assert((from - Vec3(0, 0.1502, 0.8)).norm() < 1e-15);
  double leave[4];
  const Damping d[4] = {Damping::Rho1, Damping::Rho2, Damping::Rho3, Damping::Rho4};
  for (int i = 0; i < 4; ++i) {
    const auto r = run_example(cfg(Scheme::HDRAC, Variant::DDDLSM, Task::Position, d[i]), Task::Position, from,
                               Vec3(0, 0.2, 0.8), 3.0);
    leave[i] = -1;
    for (const auto& x : r)
      if ((x.diag.controlled_point - r.front().diag.controlled_point).norm() > 1e-3) {
        leave[i] = x.t;
        break;
      }
    ck_assert(leave[i] > 0);
    ck_assert_msg(at(r, 1.0).diag.position_error < 1e-3 && r.back().diag.position_error < 1e-5, "rho%d", i + 1);
  }
  const double tick = 0.003;
  ck_assert_msg(leave[1] + 3 * tick <= std::min(leave[0], leave[3]), "rho2 %g rho1 %g rho4 %g", leave[1], leave[0], leave[3]);
  ck_assert_msg(std::max(leave[0], leave[3]) + 3 * tick <= leave[2], "rho1 %g rho4 %g rho3 %g", leave[0], leave[3], leave[2]);
}
END_TEST

// --------------------------------------------------------------------------------------------- realtime
START_TEST(t_no_allocation) {
  // Every scheme, variant and task (ideal, limit-aware, with the position bound), near and far from
  // singularities and a joint limit, with a step target and tracking a
  // trajectory (line, circle): evaluate() and step() allocate nothing (a counting
  // malloc/calloc/realloc/aligned_alloc over the whole process, and Eigen's runtime check in this unit).
  std::vector<Controller> ctls;
  for (Scheme s : kSchemes)
    for (Variant v : kVariants)
      for (Task t : kTasks) {
        ctls.emplace_back(model(), cfg(s, v, t));
        ControllerConfig c = cfg(s, v, t);
        c.limits = Limits::Scale;
        ctls.emplace_back(model(), c);
        c.position_limits = true;
        ctls.emplace_back(model(), c);
        c.position_resolve = true;
        ctls.emplace_back(model(), c);
      }
  Vec6 q_up;
  q_up << 0, -M_PI / 2, M_PI / 2, 0, 0, 0;
  std::vector<Input> inputs = {input_near(far_configuration(), random_qd(0.5), Task::Pose),
                               input_near(q_up, random_qd(0.5), Task::Pose),
                               input_near(random_q(), random_qd(1.0), Task::Position)};
  {
    // example 2 under the limits at 0.17 s: approaching the N = 0 circle beyond the braking-distance bound
    ControllerConfig c = cfg(Scheme::HDRAC, Variant::DDDLSM, Task::Position);
    c.limits = Limits::Scale;
    const auto r = run_example(c, Task::Position, Vec3(-0.1, 0.2, 0.8), Vec3(-0.05, 0.05, 0.8), 0.2);
    ck_assert(at(r, 0.171).diag.limits.approach_brake > 0);
    Input in;
    in.q = at(r, 0.171).q;
    in.qd = at(r, 0.171).qd;
    in.target_position = Vec3(-0.05, 0.05, 0.8);
    in.hold_q456 = r.front().q.tail<3>();
    inputs.push_back(in);
  }
  {
    // joint 2 at 0.5 mrad of its upper limit, turning toward it: the position bound's brake part
    Input in = inputs[2];
    in.q[1] = model().joints[1].upper - kPositionMargin - 5e-4;
    in.qd[1] = 2.0;
    inputs.push_back(in);
    // at its limit, at rest, the target beyond it: the bound stops the pull (re-solved with the option)
    in.q[1] = model().joints[1].upper - kPositionMargin;
    in.qd.setZero();
    in.target_position = Vec3(0.0, 0.0, 2.0);
    inputs.push_back(in);
  }
  Input bad = inputs[0];
  bad.qd[2] = NAN;
  inputs.push_back(bad);
  // each input also tracking a trajectory: the set-point's evaluation and its feed-forward in the law
  TrajectoryConfig trs[2];
  trs[0].kind = TrajectoryKind::Line;
  trs[0].from = Vec3(-0.1, 0.2, 0.8);
  trs[0].to = Vec3(0.15, -0.15, 0.6);
  trs[0].duration = 2.0;
  trs[1].kind = TrajectoryKind::Circle;
  trs[1].from = Vec3(0.186315, 0.108684, 0.3);
  trs[1].center = Vec3(0.48, 0.28, 0.3);
  trs[1].radius = 0.34;
  Output out;
  Setpoint sp;
  long steps = 0;
  Eigen::internal::set_is_malloc_allowed(false);
  const long before = hdrac_alloc_count();
  hdrac_alloc_counting(1);
  for (const Controller& c : ctls)
    for (const Input& in : inputs) {
      c.step(in, out);
      ++steps;
      Input moving = in;
      evaluate(trs[steps % 2], 0.013 * double(steps % 400), sp);
      moving.target_position = sp.p;
      moving.desired_velocity.head<3>() = sp.v;
      moving.desired_acceleration.head<3>() = sp.a;
      c.step(moving, out);
      ++steps;
    }
  hdrac_alloc_counting(0);
  Eigen::internal::set_is_malloc_allowed(true);
  const long during = hdrac_alloc_count() - before;
  ck_assert_int_eq(steps, 4 * 3 * 2 * 4 * 7 * 2);
  ck_assert_msg(during == 0, "%ld allocations in %ld steps", during, steps);
  // The counter does count: a vector push allocates.
  hdrac_alloc_counting(1);
  std::vector<int>* v = new std::vector<int>(10);
  hdrac_alloc_counting(0);
  delete v;
  ck_assert_int_ge(hdrac_alloc_count() - before, 1);
}
END_TEST

START_TEST(t_determinism) {
  // Same inputs, bit-identical outputs: twice on one controller, once on a second one built from the same
  // configuration, and two whole ideal runs of example 2.
  for (Scheme s : kSchemes)
    for (Variant v : kVariants)
      for (Task t : kTasks)
        for (Limits l : {Limits::Ignore, Limits::Scale}) {
        ControllerConfig c0 = cfg(s, v, t);
        c0.limits = l;
        const Controller a(model(), c0), b(model(), c0);
        Input in = input_near(random_q(), random_qd(1.0), t);
        in.target_position += Vec3(0.3, -0.2, 0.1);  // far: the limit-aware law scales
        Output o1, o2, o3;
        const Status s1 = a.step(in, o1), s2 = a.step(in, o2), s3 = b.step(in, o3);
        ck_assert(s1 == s2 && s2 == s3);
        ck_assert(same_bits(o1, o2) && same_bits(o1, o3));
      }
  const ControllerConfig c = cfg(Scheme::HDRAC, Variant::DDDLSM, Task::Position);
  const auto r1 = run_example(c, Task::Position, Vec3(-0.1, 0.2, 0.8), Vec3(-0.05, 0.05, 0.8), 1.0);
  const auto r2 = run_example(c, Task::Position, Vec3(-0.1, 0.2, 0.8), Vec3(-0.05, 0.05, 0.8), 1.0);
  ck_assert_uint_eq(r1.size(), r2.size());
  for (size_t i = 0; i < r1.size(); ++i)
    ck_assert(std::memcmp(r1[i].q.data(), r2[i].q.data(), sizeof(double) * 6) == 0 &&
              std::memcmp(r1[i].diag.torque.data(), r2[i].diag.torque.data(), sizeof(double) * 6) == 0);
}
END_TEST

// ----------------------------------------------------------------------------------------------- errors
START_TEST(t_bad_input) {
  // Any non-finite input, or a zero target quaternion: BadInput and an all-zero (finite) output.
  const Controller c(model(), cfg(Scheme::HDRAC, Variant::DDDLSM, Task::Pose));
  const Input good = input_near(far_configuration(), random_qd(0.5), Task::Pose);
  Output out;
  ck_assert(c.step(good, out) == Status::Ok);
  for (int field = 0; field < 7; ++field)
    for (double bad : {double(NAN), double(INFINITY), -double(INFINITY)}) {
      Input in = good;
      switch (field) {
        case 0: in.q[4] = bad; break;
        case 1: in.qd[0] = bad; break;
        case 2: in.target_position[1] = bad; break;
        case 3: in.target_orientation[2] = bad; break;
        case 4: in.desired_velocity[5] = bad; break;
        case 5: in.desired_acceleration[3] = bad; break;
        case 6: in.hold_q456[0] = bad; break;
      }
      ck_assert_msg(c.step(in, out) == Status::BadInput, "field %d", field);
      ck_assert(out.qdd.isZero(0) && out.tau.isZero(0));
    }
  Input in = good;
  in.target_orientation.setZero();
  ck_assert(c.step(in, out) == Status::BadInput);
  // Rodrigues error at theta = pi: a finite braking command.
  ControllerConfig tc = cfg(Scheme::HDRAC, Variant::SVD, Task::Pose);
  tc.orientation_error = OrientationError::TanHalf;
  in = good;
  robot::Kinematics k;
  robot::forward_kinematics(model(), in.q, k);
  in.target_orientation = robot::quaternion_from_rotation(Eigen::AngleAxisd(M_PI, Vec3::UnitX()).toRotationMatrix() * k.tool.R);
  ck_assert(Controller(model(), tc).step(in, out) == Status::OrientationUndefined);
  ck_assert((out.qdd + 16.0 * in.qd).norm() < 1e-12 && out.tau.allFinite());
}
END_TEST

START_TEST(t_bad_config) {
  auto rejects = [](const ControllerConfig& c, const char* word, const robot::Model& m) {
    try {
      Controller x(m, c);
    } catch (const control::ConfigError& e) {
      ck_assert_msg(std::strstr(e.what(), word) != nullptr, "message '%s' lacks '%s'", e.what(), word);
      ck_assert(std::strchr(e.what(), '\n') == nullptr);
      return;
    }
    ck_abort_msg("accepted a bad configuration (%s)", word);
  };
  ControllerConfig c;
  c.period = 0;
  rejects(c, "period", model());
  c = {};
  c.kp = -1;
  rejects(c, "kp", model());
  c = {};
  c.delta = NAN;
  rejects(c, "delta", model());
  c = {};
  c.damping_params.rho3.epsilon = 0;
  rejects(c, "rho3", model());
  // A chain without the PUMA shape (joint 5 moved off the wrist): dddlsm is refused, svd accepted.
  std::ifstream f(std::getenv("HDRAC_URDF") ? std::getenv("HDRAC_URDF") : HDRAC_DEFAULT_URDF);
  std::stringstream ss;
  ss << f.rdbuf();
  std::string xml = ss.str();
  const size_t j5 = xml.find("<joint name=\"joint5\"");
  ck_assert(j5 != std::string::npos);
  const std::string xyz = "xyz=\"0 0 0\"";
  const size_t at5 = xml.find(xyz, j5);
  ck_assert(at5 != std::string::npos && at5 < xml.find("</joint>", j5));
  xml.replace(at5, xyz.size(), "xyz=\"0 0 0.05\"");
  const robot::Model other = robot::Model::from_urdf_string(xml, "offset-wrist.urdf");
  ck_assert(!other.puma.valid);
  c = {};
  c.variant = Variant::DDDLSM;
  rejects(c, "dddlsm", other);
  c.variant = Variant::SVD;
  c.task = Task::Pose;
  const Controller ok(other, c);
  Output out;
  ck_assert(ok.step(input_near(random_q(), random_qd(0.2), Task::Pose), out) == Status::Ok);
  ck_assert(out.diag.M == 0 && out.diag.N == 0 && out.diag.S5 == 0);
}
END_TEST

START_TEST(t_initial_pose) {
  // The ZYZ wrist reading: frames 4..6 = R(joint 4 origin) Rz(q4) Ry(q5) Rz(q6) relative to frame 3, for
  // random wrist angles (checked by forward kinematics, 1e-12), and the examples' start postures.
  for (int i = 0; i < 50; ++i) {
    Vec6 q = random_q();
    robot::Kinematics k;
    robot::forward_kinematics(model(), q, k);
    const Mat3 W = Eigen::AngleAxisd(q[3], Vec3::UnitZ()).toRotationMatrix() *
                   Eigen::AngleAxisd(q[4], Vec3::UnitY()).toRotationMatrix() *
                   Eigen::AngleAxisd(q[5], Vec3::UnitZ()).toRotationMatrix();
    const Mat3 R36 = k.frame[2].R.transpose() * k.frame[5].R;
    ck_assert((R36 - model().joints[3].origin.R * W).norm() < 1e-12);
  }
  Vec6 q;
  q << 0, -M_PI / 2, M_PI / 2, 0, 0, 0;
  robot::Kinematics k;
  robot::forward_kinematics(model(), q, k);
  ck_assert((k.tool.p - Vec3(-0.0203, 0.1501, 1.0049)).norm() < 1e-12 && (k.tool.R - Mat3::Identity()).norm() < 1e-12);
  // Example 3's tool start has its wrist centre at examples 1, 2, 4's start: the same joints.
  const Vec6 a = start(Task::Position, Vec3(-0.1, 0.2, 0.8)), b = start(Task::Pose, Vec3(-0.1, 0.2, 0.94));
  ck_assert((a - b).norm() < 1e-12);
  const robot::Singularity s = robot::singularity(model().puma, a);
  ck_assert(s.N < 0 && s.M > 0);
  forward_kinematics(model(), a, k);
  ck_assert((k.tool.R - Mat3::Identity()).norm() < 1e-12);
  bool threw = false;
  try {
    hdrac::start_joints(model(), Task::Position, Vec3(0, 0.1, 0.8), Vec4(1, 0, 0, 0), -1, 1);
  } catch (const hdrac::ConfigError& e) {
    threw = std::string(e.what()).find("out of reach") != std::string::npos;
  }
  ck_assert(threw);
}
END_TEST


// ------------------------------------------------------------------------------------------------ limits
// scale_to_limits on hand-made parts: factors, the bound that set each, and the limits kept.
START_TEST(t_scale_parts) {
  JointLimits lim;
  lim.effort << 100, 200, 50, 20, 20, 20;
  lim.velocity << 8, 10, 10, 5, 5, 5;
  const double dt = 0.003;
  Vec6 qdd_p[kLimitParts], tau_p[kLimitParts], qdd, tau;
  LimitReport r;
  auto parts = [&](const Vec6& hold, const Vec6& brake, const Vec6& pull, const Vec6& th, const Vec6& tb,
                   const Vec6& tp) {
    qdd_p[0] = hold, qdd_p[1] = brake, qdd_p[2] = pull;
    tau_p[0] = th, tau_p[1] = tb, tau_p[2] = tp;
  };
  const Vec6 z = Vec6::Zero(), f = (Vec6() << 10, -40, 5, 0, 1, 0).finished();
  Vec6 qd = Vec6::Zero();
  // Everything within the limits: factors 1, the plain sum.
  parts(Vec6::Constant(1), Vec6::Constant(-2), Vec6::Constant(3), Vec6::Constant(1), Vec6::Constant(2),
        Vec6::Constant(4));
  scale_to_limits(lim, dt, qd, f, qdd_p, tau_p, qdd, tau, r);
  for (int k = 0; k < kLimitParts; ++k) ck_assert(r.scale[k] == 1.0 && r.joint[k] == 0 && r.kind[k] == LimitKind::None);
  ck_assert((qdd - Vec6::Constant(2)).norm() < 1e-15 && (tau - f - Vec6::Constant(7)).norm() < 1e-12);
  ck_assert(!r.infeasible && !r.speed_exceeded);
  // The pull asks 4x joint 2's headroom (200 + 40 = 240 N m down... here up: 200 - (-40) = 240): s3 = 240/960.
  Vec6 tp = z;
  tp[1] = 960;
  parts(z, z, Vec6::Constant(1), z, z, tp);
  scale_to_limits(lim, dt, qd, f, qdd_p, tau_p, qdd, tau, r);
  ck_assert(r.scale[0] == 1 && r.scale[1] == 1);
  ck_assert_msg(std::fabs(r.scale[2] - 0.25) < 1e-9, "s3 %g", r.scale[2]);
  ck_assert(r.joint[2] == 2 && r.kind[2] == LimitKind::Torque);
  ck_assert(tau[1] <= 200 && tau[1] > 200 * (1 - 1e-8));
  ck_assert((qdd - Vec6::Constant(r.scale[2])).norm() < 1e-15);
  // The brake alone exceeds joint 1 (needs -300 N m on top of f = 10: limit -100): s2 = 110/300, and the
  // pull, pushing joint 1 the same way, gets nothing.
  Vec6 tb = z, tpp = z;
  tb[0] = -300;
  tpp[0] = -5;
  parts(z, Vec6::Constant(-1), Vec6::Constant(1), z, tb, tpp);
  scale_to_limits(lim, dt, qd, f, qdd_p, tau_p, qdd, tau, r);
  ck_assert_msg(std::fabs(r.scale[1] - 110.0 / 300.0) < 1e-9, "s2 %g", r.scale[1]);
  ck_assert(r.joint[1] == 1 && r.kind[1] == LimitKind::Torque);
  ck_assert_msg(r.scale[2] < 1e-12 && r.joint[2] == 1, "s3 %g joint %d", r.scale[2], r.joint[2]);
  ck_assert(tau[0] >= -100);
  // ... but a pull that eases joint 1 passes whole.
  tpp[0] = +5;
  parts(z, Vec6::Constant(-1), Vec6::Constant(1), z, tb, tpp);
  scale_to_limits(lim, dt, qd, f, qdd_p, tau_p, qdd, tau, r);
  ck_assert(r.scale[2] == 1.0);
  // Speed: joint 4 at 4.9 of 5 rad/s; a pull of +100 rad/s^2 would reach 5.2 at the next sample: s3 = 1/3.
  qd = z;
  qd[3] = 4.9;
  Vec6 pq = z;
  pq[3] = 100;
  parts(z, z, pq, z, z, z);
  scale_to_limits(lim, dt, qd, f, qdd_p, tau_p, qdd, tau, r);
  ck_assert_msg(std::fabs(r.scale[2] - 1.0 / 3.0) < 1e-9, "s3 %g", r.scale[2]);
  ck_assert(r.joint[2] == 4 && r.kind[2] == LimitKind::Speed);
  ck_assert(qd[3] + dt * qdd[3] <= 5.0);
  // A joint already beyond its speed limit: what speeds it up further is dropped, what slows it passes.
  qd[3] = 5.5;
  pq[3] = 10;
  Vec6 bq = z;
  bq[3] = -50;
  parts(z, bq, pq, z, z, z);
  scale_to_limits(lim, dt, qd, f, qdd_p, tau_p, qdd, tau, r);
  ck_assert(r.speed_exceeded && !r.infeasible);
  ck_assert(r.scale[1] == 1.0 && r.scale[2] == 0.0 && r.kind[2] == LimitKind::Speed);
  // f alone beyond joint 5's effort (25 > 20): infeasible; no pull, the torque saturated at the effort.
  qd = z;
  Vec6 fbad = f;
  fbad[4] = 25;
  parts(z, Vec6::Constant(-1), Vec6::Constant(1), z, Vec6::Constant(1), Vec6::Constant(1));
  scale_to_limits(lim, dt, qd, fbad, qdd_p, tau_p, qdd, tau, r);
  ck_assert(r.infeasible && r.scale[2] == 0.0);
  for (int i = 0; i < 6; ++i) ck_assert(std::fabs(tau[i]) <= lim.effort[i]);
}
END_TEST

// The PUMA with its URDF limits: for every scheme, form and task, at random and near-singular states with
// far targets, the limit-aware command never exceeds an effort, keeps the next-sample speeds within the
// velocity limits, and is the computed torque of its own qdd* (tau = M qdd* + f, nothing clipped).
START_TEST(t_scale_keeps_limits) {
  const JointLimits lim = JointLimits::of(model());
  const Vec6 effort = model().effort_limits();
  Vec6 q_up;
  q_up << 0, -M_PI / 2, M_PI / 2, 0, 0, 0;
  int scaled = 0, cases = 0;
  for (int trial = 0; trial < 40; ++trial) {
    const Vec6 q = trial % 4 == 0 ? q_up + random_qd(1e-3) : random_q();
    Vec6 qd = random_qd(trial % 2 ? 4.0 : 0.5);
    for (int i = 0; i < 6; ++i) qd[i] = std::max(-0.99 * lim.velocity[i], std::min(0.99 * lim.velocity[i], qd[i]));
    for (Task t : kTasks) {
      Input in = input_near(q, qd, t);
      in.target_position += Vec3(urand(-0.6, 0.6), urand(-0.6, 0.6), urand(-0.6, 0.6));
      for (Scheme s : kSchemes)
        for (Variant v : kVariants) {
          ControllerConfig c = cfg(s, v, t);
          c.limits = Limits::Scale;
          Output out;
          const Status st = Controller(model(), c).step(in, out);
          ++cases;
          ck_assert(out.tau.allFinite() && out.qdd.allFinite());
          if (out.diag.limits.infeasible) continue;
          for (int i = 0; i < 6; ++i) {
            ck_assert_msg(std::fabs(out.tau[i]) <= effort[i], "tau%d %.17g > %.17g", i + 1, out.tau[i], effort[i]);
            ck_assert_msg(std::fabs(qd[i] + 0.003 * out.qdd[i]) <= lim.velocity[i] * (1 + 1e-9), "speed %d", i + 1);
          }
          const Vec6 ct = robot::inverse_dynamics(model(), q, qd, out.qdd, Vec3(0, 0, -9.81));
          ck_assert_msg((ct - out.tau).norm() <= 1e-9 * (1 + ct.norm()), "tau != M qdd + f (%g)", (ct - out.tau).norm());
          for (int k = 0; k < kLimitParts; ++k) ck_assert(out.diag.limits.scale[k] >= 0 && out.diag.limits.scale[k] <= 1);
          if (out.diag.limits.scale[2] < 1) ++scaled;
          (void)st;
        }
    }
  }
  // the far targets ask beyond the PUMA's efforts in most cases: the test does exercise the scaling
  ck_assert_msg(scaled > cases / 4, "%d of %d cases scaled", scaled, cases);
}
END_TEST

// A continuous joint without <limit> has no bound for the limit-aware law (the plant reads it the same way,
// test_plant_sim.unbounded_limit): the PUMA with joint 1 so. Its bounds are +inf, the other joints' as in the
// URDF, and on far targets joint 1 takes torques beyond the PUMA's joint-1 effort while every other joint
// stays within its own.
START_TEST(t_scale_unbounded_joint) {
  std::ifstream f(std::getenv("HDRAC_URDF") ? std::getenv("HDRAC_URDF") : HDRAC_DEFAULT_URDF);
  std::stringstream ss;
  ss << f.rdbuf();
  std::string xml = ss.str();
  const std::string from = "<joint name=\"joint1\" type=\"revolute\">";
  const size_t at = xml.find(from), lim = xml.find("<limit", at), lim_end = xml.find("/>", lim);
  ck_assert(at != std::string::npos && lim != std::string::npos && lim_end < xml.find("</joint>", at));
  xml.erase(lim, lim_end + 2 - lim);
  xml.replace(at, from.size(), "<joint name=\"joint1\" type=\"continuous\">");
  const robot::Model m = robot::Model::from_urdf_string(xml, "puma560-continuous.urdf");
  const JointLimits free1 = JointLimits::of(m), puma = JointLimits::of(model());
  ck_assert(std::isinf(free1.effort[0]) && std::isinf(free1.velocity[0]));
  for (int i = 1; i < 6; ++i) ck_assert(free1.effort[i] == puma.effort[i] && free1.velocity[i] == puma.velocity[i]);
  const Vec6 effort = model().effort_limits();
  int beyond = 0;
  for (int trial = 0; trial < 40; ++trial) {
    const Vec6 q = random_q(), qd = random_qd(0.5);
    Input in = input_near(q, qd, Task::Position);
    in.target_position += Vec3(urand(-0.6, 0.6), urand(-0.6, 0.6), urand(-0.6, 0.6));
    ControllerConfig c = cfg(Scheme::HDRAC, Variant::SVD, Task::Position);
    c.limits = Limits::Scale;
    Output out;
    Controller(m, c).step(in, out);
    ck_assert(out.tau.allFinite());
    if (out.diag.limits.infeasible) continue;
    for (int i = 1; i < 6; ++i) ck_assert_msg(std::fabs(out.tau[i]) <= effort[i], "tau%d %g > %g", i + 1, out.tau[i], effort[i]);
    if (std::fabs(out.tau[0]) > effort[0]) ++beyond;
  }
  ck_assert_msg(beyond > 0, "joint 1 never went beyond the PUMA's joint-1 effort: the test does not exercise it");
}
END_TEST

// With limits no command reaches, scale is the paper's law: factors 1, the same qdd* and tau to rounding.
START_TEST(t_scale_loose_is_paper_law) {
  robot::Model loose = model();
  for (auto& j : loose.joints) j.effort = j.velocity = 1e12;
  for (int trial = 0; trial < 10; ++trial) {
    const Vec6 q = random_q(), qd = random_qd(1.0);
    for (Task t : kTasks) {
      const Input in = input_near(q, qd, t);
      for (Scheme s : kSchemes)
        for (Variant v : kVariants) {
          ControllerConfig c = cfg(s, v, t);
          Output paper, scaled;
          const Status s1 = Controller(loose, c).step(in, paper);
          c.limits = Limits::Scale;
          const Status s2 = Controller(loose, c).step(in, scaled);
          ck_assert(s1 == s2);
          for (int k = 0; k < kLimitParts; ++k) ck_assert(scaled.diag.limits.scale[k] == 1.0);
          ck_assert_msg((paper.qdd - scaled.qdd).norm() <= 1e-10 * (1 + paper.qdd.norm()), "qdd differs by %g",
                        (paper.qdd - scaled.qdd).norm());
          ck_assert((paper.tau - scaled.tau).norm() <= 1e-10 * (1 + paper.tau.norm()));
          // with limits ignore nothing is reported as scaled
          for (int k = 0; k < kLimitParts; ++k)
            ck_assert(paper.diag.limits.scale[k] == 1.0 && paper.diag.limits.kind[k] == LimitKind::None);
        }
    }
  }
}
END_TEST

// A hand-made degenerated direction: r = joint 1, M r = (2, -4, 0, 0, 0.5, 0), sigma 0.02, rate 0.15, with
// efforts (100, 200, 50, 20, 20, 20) and f = (10, -40, 5, 0, 1, 0). Per joint the deceleration along r is
// joint 1: (100 - 10) / 2 = 45; joint 2 (M r < 0): (200 + (-40)) / 4 = 40; joint 5: (20 - 1) / 0.5 = 38: a = 38.
struct ApproachCase {
  JointLimits lim;
  Vec6 f = (Vec6() << 10, -40, 5, 0, 1, 0).finished();
  Approach ap;
  double y_max = std::sqrt(2 * 0.5 * 38 * 0.02 / 0.15);  // kApproachShare = 0.5
  ApproachCase() {
    lim.effort << 100, 200, 50, 20, 20, 20;
    ap.active = true;
    ap.r = Vec6::Unit(0);
    ap.tau_r << 2, -4, 0, 0, 0.5, 0;
    ap.sigma = 0.02;
    ap.rate = 0.15;
  }
};

// The braking-distance bound in closed form: a = min_i headroom_i(f) / |(M r)_i| over the joints M r moves,
// y_max = sqrt(2 kApproachShare a sigma / rate).
START_TEST(t_approach_bound) {
  const ApproachCase c;
  const JointLimits& lim = c.lim;
  const Vec6& f = c.f;
  const Approach& ap = c.ap;
  const double y = c.y_max;
  ck_assert(kApproachShare == 0.5);
  ck_assert_msg(std::fabs(approach_bound(lim, f, ap) - y) < 1e-12, "y_max %.15g", approach_bound(lim, f, ap));
  // no braking headroom on joint 5: no approach at all; at the singularity likewise
  Vec6 f5 = f;
  f5[4] = 20;
  ck_assert(approach_bound(lim, f5, ap) == 0.0);
  Approach at0 = ap;
  at0.sigma = 0;
  ck_assert(approach_bound(lim, f, at0) == 0.0);
  // four times the distance, twice the speed
  Approach far = ap;
  far.sigma = 0.08;
  ck_assert(std::fabs(approach_bound(lim, f, far) - 2 * y) < 1e-12);
  // no effort bounds the deceleration: no bound
  ck_assert(std::isinf(approach_bound(JointLimits(), f, ap)));
}
END_TEST

// scale_to_limits with the bound, on hand-made parts (r = joint 1, M r as above, y_max = 2.2509 rad/s).
START_TEST(t_approach_levels) {
  ApproachCase ac;
  ac.lim.velocity = Vec6::Constant(100);
  const JointLimits& lim = ac.lim;
  const Vec6& f = ac.f;
  const Approach& ap = ac.ap;
  const double dt = 0.003, y_max = ac.y_max;
  const Vec6 z = Vec6::Zero();
  Vec6 qdd_p[kLimitParts], tau_p[kLimitParts], qdd, tau;
  LimitReport r;
  // A: 3 rad/s toward the singularity, above y_max. The excess would need (3 - y_max)/dt = 250 rad/s^2 along
  // r; joint 5's effort allows 38 (= a: with nothing before it the brake gets all the headroom the bound
  // planned with). The pull approaches too: its component along r is cut whole, the rest (joint 2) passes.
  Vec6 qd = -3 * Vec6::Unit(0);
  qdd_p[0] = qdd_p[1] = z;
  tau_p[0] = tau_p[1] = z;
  qdd_p[2] = (Vec6() << -10, 1, 0, 0, 0, 0).finished();
  tau_p[2] = -10 * ap.tau_r + 3 * Vec6::Unit(1);
  scale_to_limits(lim, dt, qd, f, qdd_p, tau_p, qdd, tau, r, &ap);
  ck_assert_msg(std::fabs(r.approach_bound - y_max) < 1e-12, "bound %g", r.approach_bound);
  ck_assert_msg(std::fabs(r.approach_brake - 38) < 1e-9, "approach brake %.12g", r.approach_brake);
  ck_assert(r.approach_cut == 0.0 && r.scale[2] == 1.0 && r.kind[2] == LimitKind::Approach);
  ck_assert((qdd - (Vec6() << 38, 1, 0, 0, 0, 0).finished()).norm() < 1e-9);
  ck_assert((tau - (f + 38 * ap.tau_r + 3 * Vec6::Unit(1))).norm() < 1e-9);
  ck_assert(std::fabs(tau[4]) <= 20);
  ck_assert(std::fabs(r.approach_speed - (3 - dt * 38)) < 1e-12);
  // B: 2.2 rad/s, below y_max: no brake; the pull (20 rad/s^2 along r, M r of it) keeps only the share that
  // reaches y_max at the next sample: (y_max - 2.2) / (dt 20).
  qd = -2.2 * Vec6::Unit(0);
  qdd_p[2] = -20 * ap.r;
  tau_p[2] = -20 * ap.tau_r;
  scale_to_limits(lim, dt, qd, f, qdd_p, tau_p, qdd, tau, r, &ap);
  const double c = (y_max - 2.2) / (dt * 20);
  ck_assert(r.approach_brake == 0.0 && r.scale[2] == 1.0 && r.kind[2] == LimitKind::Approach);
  ck_assert_msg(std::fabs(r.approach_cut - c) < 1e-12, "cut %.15g, expected %.15g", r.approach_cut, c);
  ck_assert(std::fabs(r.approach_speed - y_max) < 1e-12);
  ck_assert((tau - (f - 20 * c * ap.tau_r)).norm() < 1e-9);
  // C: a pull that moves away from the singularity passes whole (the brake still removes the excess first)
  qd = -3 * Vec6::Unit(0);
  qdd_p[2] = 20 * ap.r;
  tau_p[2] = 20 * ap.tau_r;
  scale_to_limits(lim, dt, qd, f, qdd_p, tau_p, qdd, tau, r, &ap);
  ck_assert(r.approach_cut == 1.0 && r.approach_brake > 0);
  // moving away at the start: nothing to do; an inactive bound is the plain law of t_scale_parts
  qd = 3 * Vec6::Unit(0);
  qdd_p[2] = -20 * ap.r;
  tau_p[2] = -20 * ap.tau_r;
  scale_to_limits(lim, dt, qd, f, qdd_p, tau_p, qdd, tau, r, &ap);
  ck_assert(r.approach_cut == 1.0 && r.approach_brake == 0.0 && r.scale[2] == 1.0);
  Vec6 qdd2, tau2;
  LimitReport r2;
  Approach off = ap;
  off.active = false;
  scale_to_limits(lim, dt, qd, f, qdd_p, tau_p, qdd, tau, r);
  scale_to_limits(lim, dt, qd, f, qdd_p, tau_p, qdd2, tau2, r2, &off);
  ck_assert(bits(qdd, qdd2) && bits(tau, tau2) && std::isinf(r2.approach_bound));
}
END_TEST

// The rate of the bound is d sigma_n / dt along r: against a central difference of the smallest singular
// value of the task Jacobian, both tasks, near N = 0 and at random configurations (sigma gap >= 1e-3).
START_TEST(t_approach_rate) {
  auto sigma_n = [](Task t, const Vec6& q) {
    const TaskTerms tt = task_terms(t, q, Vec6::Zero());
    Eigen::JacobiSVD<Eigen::MatrixXd> svd(tt.J);
    return svd.singularValues()[tt.J.rows() - 1];
  };
  int checked = 0;
  for (int trial = 0; trial < 40; ++trial) {
    Vec6 q = random_q();
    const double b = 0.1501 / std::sqrt(2.0);  // the N = 0 circle at 135 degrees
    if (trial % 2 == 0) q = start(Task::Position, hdrac::radial_offset(Vec3(-b, b, 0.8), 5e-4 + 2e-3 * trial)) +
                            0.01 * random_qd(1.0);
    for (Task t : kTasks) {
      const TaskTerms tt = task_terms(t, q, Vec6::Zero());
      const int n = int(tt.J.rows());
      Eigen::JacobiSVD<Eigen::MatrixXd> svd(tt.J, Eigen::ComputeFullU | Eigen::ComputeFullV);
      const auto& sv = svd.singularValues();
      if (sv[n - 2] - sv[n - 1] < 1e-3 || sv[n - 1] < 1e-4) continue;
      Vec6 u = Vec6::Zero(), v = Vec6::Zero();
      u.head(n) = svd.matrixU().col(n - 1);
      v.head(n) = svd.matrixV().col(n - 1);
      robot::Kinematics k;
      robot::forward_kinematics(model(), q, k);
      const Approach ap = approach_direction(model(), k, n, sv[n - 1], u, v);
      ck_assert(ap.active && ap.rate > 0 && std::fabs(ap.r.norm() - 1) < 1e-12 && ap.sigma == sv[n - 1]);
      const double h = 1e-6;
      const double fd = (sigma_n(t, q + h * ap.r) - sigma_n(t, q - h * ap.r)) / (2 * h);
      ck_assert_msg(std::fabs(fd - ap.rate) < 1e-6 + 1e-5 * ap.rate, "task %d: rate %.9g, difference quotient %.9g",
                    n, ap.rate, fd);
      ++checked;
    }
  }
  ck_assert_int_ge(checked, 40);
}
END_TEST

// Where the law's own command keeps every limit, scale sends it unchanged, even where one of its parts alone
// would break a limit that a later part relieves. Example 5's start, at 63 ms: the brake alone asks beyond
// joint 1's effort, brake + pull do not.
START_TEST(t_scale_feasible_is_law) {
  const Vec3 from = hdrac::radial_offset(Vec3(0, 0.1501, 0.8), 1e-4), target(0, 0.2, 0.8);
  const Vec6 effort = model().effort_limits();
  for (Scheme sc : {Scheme::DARAC, Scheme::HDRAC}) {
    ControllerConfig c = cfg(sc, Variant::DDDLSM, Task::Position);
    const auto run = run_example(c, Task::Position, from, target, 0.1);
    const IdealSimSample& x = at(run, 0.063);
    Input in;
    in.q = x.q;
    in.qd = x.qd;
    in.target_position = target;
    in.hold_q456 = run.front().q.tail<3>();
    Output law, scaled;
    ck_assert(Controller(model(), c).step(in, law) == Status::Ok);
    for (int i = 0; i < 6; ++i) ck_assert(std::fabs(law.tau[i]) < effort[i]);
    // the brake part alone: f + M qdd_brake beyond joint 1's effort
    robot::Kinematics k;
    robot::forward_kinematics(model(), in.q, k);
    robot::Mat36 Jw;
    robot::wrist_jacobian(model(), k, Jw);
    TaskKinematics tk;
    tk.wrist_center = k.wrist_center;
    tk.R03 = k.frame[2].R;
    tk.R05 = k.frame[4].R;
    tk.J.topLeftCorner<3, 3>() = Jw.leftCols<3>();
    Vec3 jd;
    robot::wrist_jdot_qdot(model(), k, in.qd, jd);
    tk.jdqd.head<3>() = jd;
    Vec6 qdd;
    Diagnostics dg;
    LawParts parts;
    task_law(model(), c, in, Vec4(1, 0, 0, 0), tk, qdd, dg, &parts);
    const Vec6 brake_only = robot::inverse_dynamics(model(), in.q, in.qd, parts.qdd[kHold] + parts.qdd[kBrake],
                                                    Vec3(0, 0, -9.81));
    ck_assert_msg(std::fabs(brake_only[0]) > effort[0], "scheme %d: brake alone %g N m", int(sc), brake_only[0]);
    c.limits = Limits::Scale;
    ck_assert(Controller(model(), c).step(in, scaled) == Status::Ok);
    for (int k2 = 0; k2 < kLimitParts; ++k2) ck_assert(scaled.diag.limits.scale[k2] == 1.0);
    ck_assert(scaled.diag.limits.approach_brake == 0.0 && scaled.diag.limits.approach_cut == 1.0);
    ck_assert((scaled.qdd - law.qdd).norm() <= 1e-12 * law.qdd.norm());
    ck_assert((scaled.tau - law.tau).norm() <= 1e-12 * law.tau.norm());
    // and it is the computed torque of its own qdd*, bit for bit
    ck_assert(bits(scaled.tau, robot::inverse_dynamics(model(), in.q, in.qd, scaled.qdd, Vec3(0, 0, -9.81))));
  }
}
END_TEST

// N = 0 circle figures of a run, as tools/hdrac metrics counts them: sign changes of N, and entries into the
// band |N| < 5 mm (or a sign change), left only beyond 10 mm.
struct BoundaryFigures {
  int sign_changes = 0, touches = 0;
};
BoundaryFigures boundary_figures(const std::vector<IdealSimSample>& r) {
  BoundaryFigures b;
  bool inside = false;
  for (size_t i = 0; i < r.size(); ++i) {
    const double N = r[i].diag.N;
    const bool crossed = i > 0 && (N > 0) != (r[i - 1].diag.N > 0);
    b.sign_changes += crossed;
    if (!inside && (std::fabs(N) < 0.005 || crossed)) {
      ++b.touches;
      inside = true;
    }
    if (inside && std::fabs(N) > 0.010) inside = false;
  }
  return b;
}

// Every command of a limit-aware run within the efforts, every next-sample speed within the velocity limits.
void assert_within_limits(const std::vector<IdealSimSample>& r) {
  const Vec6 effort = model().effort_limits(), velocity = model().velocity_limits();
  for (const auto& x : r)
    for (int i = 0; i < 6; ++i) {
      ck_assert_msg(std::fabs(x.diag.torque[i]) <= effort[i], "t %g tau%d %.17g > %.17g", x.t, i + 1,
                    x.diag.torque[i], effort[i]);
      ck_assert_msg(std::fabs(x.qd[i] + 0.003 * x.diag.qdd[i]) <= velocity[i], "t %g speed %d", x.t, i + 1);
    }
}

// The ideal loop (qdd = qdd* exactly, held over 3 ms) of example 2 within the PUMA's limits. HDRAC still
// rests on the boundary point nearest the target, and as with ideal actuators it touches the circle once and
// slides along it without crossing: the braking-distance bound holds joint 1 at 5.9 rad/s (of 8) at 0.16 s
// and brakes it along the bound, so the rho_r brake has little left to remove. Measured: 1 touch, no sign
// change of N, |qd| < 1e-2 rad/s from 2.5 s, 79.39 mm at 8 s (without the bound: 19 touches, 20 sign changes,
// 4.0 s). DARAC, which has no rho_r brake and so no bound, still oscillates.
START_TEST(t_scale_example2) {
  const Vec3 from(-0.1, 0.2, 0.8), target(-0.05, 0.05, 0.8);
  const Vec3 nearest(-0.1501 / std::sqrt(2.0), 0.1501 / std::sqrt(2.0), 0.8);
  ControllerConfig h = cfg(Scheme::HDRAC, Variant::DDDLSM, Task::Position), d = h;
  d.scheme = Scheme::DARAC;
  h.limits = d.limits = Limits::Scale;
  const auto hd = run_example(h, Task::Position, from, target, 8.0);
  const auto da = run_example(d, Task::Position, from, target, 8.0);
  const IdealSimSample& end = hd.back();
  ck_assert_msg((end.diag.controlled_point - nearest).norm() < 5e-4, "HDRAC rests %g m from the boundary point",
                (end.diag.controlled_point - nearest).norm());
  ck_assert_msg(end.qd.norm() < 1e-3, "HDRAC |qd| %g", end.qd.norm());
  assert_within_limits(hd);
  bool scaled = false, braked = false;
  for (const auto& x : hd) {
    scaled = scaled || x.diag.limits.scale[2] < 1.0;
    braked = braked || x.diag.limits.approach_brake > 0.0;
  }
  ck_assert(scaled && braked);
  const BoundaryFigures b = boundary_figures(hd);
  ck_assert_msg(b.touches == 1 && b.sign_changes == 0, "HDRAC: %d touches, %d sign changes of N", b.touches,
                b.sign_changes);
  for (const auto& x : hd)
    if (x.t >= 3.0) ck_assert_msg(x.qd.norm() < 1e-2, "HDRAC still moving at %g s: %g rad/s", x.t, x.qd.norm());
  double vmax = 0;
  for (const auto& x : da) {
    if (x.t >= 7.0) vmax = std::max(vmax, x.qd.head<3>().norm());
    ck_assert(std::isinf(x.diag.limits.approach_bound) && x.diag.limits.approach_brake == 0.0);
  }
  ck_assert_msg(vmax > 1.0, "DARAC max |qd| in the last second %g", vmax);
  ck_assert_int_ge(boundary_figures(da).sign_changes, 10);
}
END_TEST

// Example 1 within the limits: HDRAC flips from the right-arm to the left-arm branch once, as with ideal
// actuators, and slides along the circle to the target (measured: 1 sign change, below 1 mm from 1.34 s, as
// with ideal actuators 1.37 s; without the bound 7 sign changes and 2.9 s). DARAC bounces (8 sign changes).
START_TEST(t_scale_example1) {
  const Vec3 from(-0.1, 0.2, 0.8), target(0.15, -0.15, 0.6);
  ControllerConfig h = cfg(Scheme::HDRAC, Variant::DDDLSM, Task::Position), d = h;
  d.scheme = Scheme::DARAC;
  h.limits = d.limits = Limits::Scale;
  const auto hd = run_example(h, Task::Position, from, target, 3.0);
  const auto da = run_example(d, Task::Position, from, target, 3.0);
  assert_within_limits(hd);
  const BoundaryFigures b = boundary_figures(hd);
  ck_assert_msg(b.sign_changes == 1 && b.touches == 1, "HDRAC: %d touches, %d sign changes", b.touches,
                b.sign_changes);
  for (const auto& x : hd)
    if (x.t >= 1.5) ck_assert_msg(x.diag.position_error < 1e-3, "HDRAC %g mm at %g s", 1e3 * x.diag.position_error, x.t);
  ck_assert_int_ge(boundary_figures(da).sign_changes, 4);
}
END_TEST

// The closed-form singular values of the dddlsm form (singular.hpp) against Eigen's JacobiSVD of the same
// Jacobian: configurations 1e-1 ... 1e-5 rad from M = 0, N = 0, S5 = 0 (each, and all three) and anywhere.
// sigma_min to 1e-12 relative where sigma_min >= 1e-4 sigma_max (nearer, the rounding of J's own entries,
// about eps sigma_max, is what JacobiSVD sees: everywhere within 1e-12 sigma_min + 4 eps sigma_max); the larger
// singular values (3x3) to 1e-12 of sigma_max; where the gap to the next singular value is >= 1e-2 sigma_max,
// v_n to 1e-9 and u_n to 1e-9 + 4 eps sigma_max / sigma_min, up to the pair's common sign.
// |det| = |M N| (3x3), |M N S5| (6x6), the closed forms the core passes. The 6x6 triplet is the direct form's
// where it holds and the eigen-solve's where it does not (at most 10 of the 2000 configurations).

START_TEST(t_singular_closed_form) {
  const robot::PumaGeometry& g = model().puma;
  const auto N_of = [&](double q2, double q3) {
    return std::sin(q2 + q3) * g.d4 - std::cos(q2 + q3) * g.b4 + std::cos(q2) * g.b3;
  };
  double worst_min = 0, worst_other = 0, worst_vec = 0, worst_u = 0, worst_det = 0;
  int near = 0, vectors = 0, fallbacks[5] = {0, 0, 0, 0, 0};
  for (int trial = 0; trial < 2000; ++trial) {
    Vec6 q = random_q();
    const int kind = trial % 5;  // 0 anywhere, 1 near M = 0, 2 near N = 0, 3 near S5 = 0, 4 near all three
    const double off = std::pow(10.0, -1.0 - (trial / 5) % 5) * (urand(-1, 1) < 0 ? -1 : 1);
    if (kind == 1 || kind == 4) q[2] = std::atan2(g.d4, -g.b4) + off;
    if (kind == 2 || kind == 4) {  // a root of N in q2 by bisection from a sign change on a scan
      double a = -M_PI, fa = N_of(a, q[2]);
      for (int i = 1; i <= 64; ++i) {
        const double b = -M_PI + 2 * M_PI * i / 64, fb = N_of(b, q[2]);
        if ((fa <= 0) != (fb <= 0)) {
          double x0 = a, x1 = b;
          for (int k = 0; k < 60; ++k) {
            const double m = 0.5 * (x0 + x1);
            if ((N_of(x0, q[2]) <= 0) == (N_of(m, q[2]) <= 0)) x0 = m;
            else x1 = m;
          }
          q[1] = 0.5 * (x0 + x1) + off;
          break;
        }
        a = b;
        fa = fb;
      }
    }
    if (kind == 3 || kind == 4) q[4] = off;
    const robot::Singularity sg = robot::singularity(g, q);
    for (Task t : kTasks) {
      const TaskTerms tt = task_terms(t, q, Vec6::Zero());
      const int n = int(tt.J.rows());
      Eigen::JacobiSVD<Eigen::MatrixXd> svd(tt.J, Eigen::ComputeFullU | Eigen::ComputeFullV);
      const Eigen::VectorXd& ref = svd.singularValues();
      const double abs_det = n == 3 ? std::fabs(sg.M * sg.N) : std::fabs(sg.M * sg.N * sg.S5);
      worst_det = std::max(worst_det, std::fabs(std::fabs(tt.J.determinant()) - abs_det) / std::pow(ref[0], n));
      double s_min;
      Eigen::VectorXd u(n), v(n);
      if (n == 3) {
        Vec3 s, u3, v3;
        singular_values_3x3(tt.J, abs_det, s, &u3, &v3);
        for (int i = 0; i < 2; ++i) worst_other = std::max(worst_other, std::fabs(s[i] - ref[i]) / ref[0]);
        s_min = s[2];
        u = u3;
        v = v3;
      } else {
        Vec6 u6, v6, ue, ve;
        const bool direct = smallest_singular_6x6(tt.J, abs_det, s_min, u6, v6);
        double s_e;
        smallest_singular_6x6_eigen(tt.J, abs_det, s_e, ue, ve);
        if (direct) {
          double s_d;
          Vec6 ud, vd;
          ck_assert(smallest_singular_6x6_direct(tt.J, abs_det, s_d, ud, vd));
          ck_assert(s_d == s_min && ud == u6 && vd == v6);
        } else {
          ck_assert(s_e == s_min && ue == u6 && ve == v6);
          ++fallbacks[kind];
        }
        u = u6;
        v = v6;
      }
      const double r_min = ref[n - 1];
      ck_assert_msg(std::fabs(s_min - r_min) <= 1e-12 * r_min + 4 * DBL_EPSILON * ref[0],
                    "n %d kind %d: sigma_min %.17g, JacobiSVD %.17g", n, kind, s_min, r_min);
      if (r_min >= 1e-4 * ref[0]) {
        worst_min = std::max(worst_min, std::fabs(s_min - r_min) / r_min);
        near += kind > 0;
      }
      if (ref[n - 2] - r_min >= 1e-2 * ref[0]) {
        const double sign = u.dot(svd.matrixU().col(n - 1)) < 0 ? -1.0 : 1.0;
        const double ev = (v - sign * svd.matrixV().col(n - 1)).norm(), eu = (u - sign * svd.matrixU().col(n - 1)).norm();
        // u_n = J v_n / sigma_n: J v_n carries the rounding of J, eps sigma_max, as JacobiSVD's U does
        worst_vec = std::max(worst_vec, ev);
        worst_u = std::max(worst_u, eu / (1e-9 + 4 * DBL_EPSILON * ref[0] / r_min));
        ++vectors;
      }
      ck_assert(std::fabs(u.norm() - 1) < 1e-12 && std::fabs(v.norm() - 1) < 1e-12 && u.dot(tt.J * v) >= 0);
    }
  }
  std::printf("closed-form singular values vs JacobiSVD: sigma_min %.2g relative (%d near-singular cases), "
              "the others %.2g of sigma_max, v_n %.2g, u_n %.2g of its bound (%d), |det J| vs Table I %.2g of "
              "sigma_max^n\n", worst_min, near, worst_other, worst_vec, worst_u, vectors, worst_det);
  std::printf("6x6: the eigen-solve in %d of 2000 (anywhere %d, near M = 0 %d, N = 0 %d, S5 = 0 %d, all three %d)\n",
              fallbacks[0] + fallbacks[1] + fallbacks[2] + fallbacks[3] + fallbacks[4], fallbacks[0], fallbacks[1],
              fallbacks[2], fallbacks[3], fallbacks[4]);
  ck_assert_int_le(fallbacks[0] + fallbacks[1] + fallbacks[2] + fallbacks[3] + fallbacks[4], 10);
  ck_assert_msg(worst_min <= 1e-12, "sigma_min %.3g relative", worst_min);
  ck_assert_msg(worst_other <= 1e-12, "sigma_1,2 %.3g of sigma_max", worst_other);
  ck_assert_msg(worst_vec <= 1e-9 && worst_u <= 1.0, "v_n %.3g, u_n %.3g of its bound", worst_vec, worst_u);
  ck_assert_int_ge(near, 1000);
}
END_TEST

// The direct 6x6 form refuses, and the eigen-solve answers, where its own checks fail: a determinant that is
// not J's; a smallest singular value repeated (the inertia below 1.1 mu counts two); a J with a NaN.
START_TEST(t_singular_direct_fallback) {
  const Vec6 q(0.3, -0.7, 0.4, 1.1, 0.8, -0.5);
  const TaskTerms tt = task_terms(Task::Pose, q, Vec6::Zero());
  const Mat6 J = tt.J;
  const robot::Singularity sg = robot::singularity(model().puma, q);
  const double abs_det = std::fabs(sg.M * sg.N * sg.S5);
  double s, s_e;
  Vec6 u, v, ue, ve;
  ck_assert(smallest_singular_6x6_direct(J, abs_det, s, u, v));
  ck_assert(smallest_singular_6x6(J, abs_det, s, u, v));
  Eigen::JacobiSVD<Mat6> svd(J);
  ck_assert(std::fabs(s - svd.singularValues()[5]) <= 1e-12 * svd.singularValues()[5]);
  // abs_det 1 % off: |det| / (sigma_1 ... sigma_5) no longer |J v_n|
  s = -1;
  ck_assert(!smallest_singular_6x6_direct(J, 1.01 * abs_det, s, u, v));
  ck_assert(s == -1);
  ck_assert(!smallest_singular_6x6(J, 1.01 * abs_det, s, u, v));
  smallest_singular_6x6_eigen(J, 1.01 * abs_det, s_e, ue, ve);
  ck_assert(s == s_e && u == ue && v == ve);
  // a repeated smallest singular value: an orthogonal U diag(2, 1.5, 1, 0.7, 0.3, 0.3) V^T
  const Eigen::HouseholderQR<Mat6> qa(J), qb(J.transpose() + Mat6::Identity());
  const Mat6 U = qa.householderQ(), V = qb.householderQ();
  Vec6 d;
  d << 2, 1.5, 1, 0.7, 0.3, 0.3;
  const Mat6 Jr = U * d.asDiagonal() * V.transpose();
  ck_assert(!smallest_singular_6x6_direct(Jr, 2 * 1.5 * 0.7 * 0.09, s, u, v));
  ck_assert(!smallest_singular_6x6(Jr, 2 * 1.5 * 0.7 * 0.09, s, u, v));
  ck_assert(std::fabs(s - 0.3) < 1e-14 && std::fabs((Jr * v).norm() - 0.3) < 1e-14);
  // a NaN in J
  Mat6 Jn = J;
  Jn(2, 3) = NAN;
  ck_assert(!smallest_singular_6x6_direct(Jn, abs_det, s, u, v));
}
END_TEST

// controller.position_limits on hand-made parts: joint 1 in [-1, 1], M = 2 I, f = 0, every effort 100 N m:
// a = kPositionShare * 100 / 2 = 25 rad/s^2.
START_TEST(t_position_bound) {
  JointLimits lim;
  lim.effort = Vec6::Constant(100);
  lim.lower[0] = -1;
  lim.upper[0] = 1;
  lim.position = true;
  const double dt = 0.003;
  const robot::Mat6 M = 2 * robot::Mat6::Identity();
  const Vec6 z = Vec6::Zero();
  Vec6 q = z, qd = z;
  q[0] = 0.9;
  PositionBound pb;
  position_bound(lim, dt, q, qd, z, M, pb);
  ck_assert(kPositionShare == 0.5 && pb.a[0] == 25.0);
  // up solves up^2 + a dt up - 2 a d' = 0 with d' = 0.1: the speed a stops from over d' after one sample
  const double up = pb.up[0], a = 25;
  ck_assert_msg(std::fabs(up * up + a * dt * up - 2 * a * 0.1) < 1e-12 && up > 2.19 && up < 2.21, "up %.15g", up);
  ck_assert(std::fabs(pb.down[0] * pb.down[0] + a * dt * pb.down[0] - 2 * a * 1.9) < 1e-12);
  for (int i = 1; i < 6; ++i) ck_assert(std::isinf(pb.up[i]) && std::isinf(pb.down[i]));
  // no effort headroom on joint 1 (|f| = effort): a = 0, no move toward either limit; no efforts at all: a stop
  // within one sample, up = 2 d' / dt
  Vec6 f3 = z;
  f3[0] = -100;
  PositionBound p0;
  position_bound(lim, dt, q, qd, f3, M, p0);
  ck_assert(p0.a[0] == 0.0 && p0.up[0] == 0.0 && p0.down[0] == 0.0);
  JointLimits free_lim = lim;
  free_lim.effort = Vec6::Constant(INFINITY);
  position_bound(free_lim, dt, q, qd, z, M, p0);
  ck_assert(std::isinf(p0.a[0]) && std::fabs(p0.up[0] - 2 * 0.1 / dt) < 1e-9);

  Vec6 qdd_p[kLimitParts], tau_p[kLimitParts], qdd, tau;
  LimitReport r;
  auto pull = [&](double qdd1) {
    for (int k = 0; k < kLimitParts; ++k) qdd_p[k] = tau_p[k] = z;
    qdd_p[2][0] = qdd1;
    tau_p[2] = M * qdd_p[2];
  };
  // at speed toward the limit, beyond the bound: a brake part (at most 100 / 2 = 50 rad/s^2 by the effort),
  // and the pull outward dropped
  qd[0] = 2.5;
  position_bound(lim, dt, q, qd, z, M, pb);
  pull(30);
  scale_to_limits(lim, dt, qd, z, qdd_p, tau_p, qdd, tau, r, static_cast<const Approach*>(nullptr), &pb);
  ck_assert_msg(r.scale[2] == 0.0 && r.kind[2] == LimitKind::Position && r.joint[2] == 1, "s3 %g kind %d",
                r.scale[2], int(r.kind[2]));
  ck_assert_msg(qdd[0] < -49.9 && qdd[0] >= -50 && std::fabs(tau[0]) <= 100, "qdd1 %g tau1 %g", qdd[0], tau[0]);
  ck_assert(r.position_brake > 49.9);
  // the same pull inward is not held back by the bound, only by the effort the brake has used up
  pull(-30);
  scale_to_limits(lim, dt, qd, z, qdd_p, tau_p, qdd, tau, r, static_cast<const Approach*>(nullptr), &pb);
  ck_assert_msg(r.kind[2] == LimitKind::Torque && qdd[0] <= -49.9 && tau[0] >= -100, "kind %d qdd1 %g",
                int(r.kind[2]), qdd[0]);
  // slower, within the bound: the inward pull passes whole; nearer the bound, the outward one is cut to reach
  // up exactly
  qd[0] = 1.0;
  position_bound(lim, dt, q, qd, z, M, pb);
  pull(-30);
  scale_to_limits(lim, dt, qd, z, qdd_p, tau_p, qdd, tau, r, static_cast<const Approach*>(nullptr), &pb);
  ck_assert(r.scale[2] == 1.0 && qdd[0] == -30 && r.position_brake == 0);
  qd[0] = 2.1;
  position_bound(lim, dt, q, qd, z, M, pb);
  pull(40);
  scale_to_limits(lim, dt, qd, z, qdd_p, tau_p, qdd, tau, r, static_cast<const Approach*>(nullptr), &pb);
  ck_assert_msg(r.kind[2] == LimitKind::Position && std::fabs(qd[0] + dt * qdd[0] - pb.up[0]) < 1e-12,
                "kind %d next %g up %g", int(r.kind[2]), qd[0] + dt * qdd[0], pb.up[0]);
  // at the limit, at rest: only moves back
  q[0] = 1;
  qd[0] = 0;
  position_bound(lim, dt, q, qd, z, M, pb);
  ck_assert(pb.up[0] == 0.0);
  pull(30);
  scale_to_limits(lim, dt, qd, z, qdd_p, tau_p, qdd, tau, r, static_cast<const Approach*>(nullptr), &pb);
  ck_assert(r.scale[2] == 0.0 && qdd[0] == 0.0 && r.kind[2] == LimitKind::Position);
  pull(-30);
  scale_to_limits(lim, dt, qd, z, qdd_p, tau_p, qdd, tau, r, static_cast<const Approach*>(nullptr), &pb);
  ck_assert(r.scale[2] == 1.0 && qdd[0] == -30);
  // beyond it (a plant without stops) likewise
  q[0] = 1.2;
  position_bound(lim, dt, q, qd, z, M, pb);
  pull(30);
  scale_to_limits(lim, dt, qd, z, qdd_p, tau_p, qdd, tau, r, static_cast<const Approach*>(nullptr), &pb);
  ck_assert(r.scale[2] == 0.0 && qdd[0] == 0.0);
}
END_TEST

// The same joint as a double integrator under a zero-order hold (the plant's sampling), at 3 rad/s toward
// each limit, pulled on beyond it: slowed so that it stops within its range, and comes to rest at the limit.
START_TEST(t_position_stops_in_range) {
  JointLimits lim;
  lim.effort = Vec6::Constant(100);
  lim.lower[0] = -1;
  lim.upper[0] = 1;
  lim.position = true;
  const double dt = 0.003;
  const robot::Mat6 M = 2 * robot::Mat6::Identity();
  const Vec6 z = Vec6::Zero();
  for (double side : {1.0, -1.0}) {
    Vec6 q = z, qd = z, qdd_p[kLimitParts], tau_p[kLimitParts], qdd, tau;
    qd[0] = 3 * side;
    double far = 0, worst_tau = 0;
    for (int k = 0; k < 2000; ++k) {
      PositionBound pb;
      position_bound(lim, dt, q, qd, z, M, pb);
      for (int j = 0; j < kLimitParts; ++j) qdd_p[j] = tau_p[j] = z;
      qdd_p[2][0] = 40 * side;
      tau_p[2] = M * qdd_p[2];
      LimitReport r;
      scale_to_limits(lim, dt, qd, z, qdd_p, tau_p, qdd, tau, r, static_cast<const Approach*>(nullptr), &pb);
      worst_tau = std::max(worst_tau, std::fabs(tau[0]));
      q += dt * qd + 0.5 * dt * dt * qdd;
      qd += dt * qdd;
      far = std::max(far, side * q[0]);
      ck_assert_msg(side * q[0] <= 1.0 + 1e-12, "side %g, step %d: q1 = %.17g beyond its limit", side, k, q[0]);
    }
    std::printf("position bound, side %+g: farthest %.9f rad of limit 1, end %.3g rad/s, peak |tau| %g N m\n", side,
                far, qd[0], worst_tau);
    ck_assert(worst_tau <= 100);
    ck_assert_msg(far > 0.999 && std::fabs(qd[0]) < 1e-3, "far %.9f speed %g", far, qd[0]);
  }
}
END_TEST

// Off (the default), nothing changes: limits: ignore with position_limits set is the paper's law to the bit,
// and limits: scale with the bound is the same command to the bit wherever the bound does not bind.
START_TEST(t_position_off_is_old) {
  ck_assert(!ControllerConfig().position_limits && !JointLimits::of(model()).position);
  ck_assert(std::isinf(JointLimits::of(model()).upper[0]) && JointLimits::of(model(), true).upper[0] == model().joints[0].upper - kPositionMargin);
  int binding = 0, same = 0;
  for (Scheme sc : {Scheme::DARAC, Scheme::HDRAC}) {
    ControllerConfig ig = cfg(sc, Variant::DDDLSM, Task::Position), ig_p = ig, sc0 = ig, sc_p = ig;
    ig_p.position_limits = true;
    sc0.limits = sc_p.limits = Limits::Scale;
    sc_p.position_limits = true;
    const Controller a(model(), ig), b(model(), ig_p), c(model(), sc0), d(model(), sc_p);
    for (int n = 0; n < 200; ++n) {
      Input in;
      for (int i = 0; i < 6; ++i) {
        const double lo = model().joints[i].lower, hi = model().joints[i].upper;
        in.q[i] = urand(lo, hi);
        in.qd[i] = urand(-1, 1);
      }
      in.target_position = Vec3(urand(-0.6, 0.6), urand(-0.6, 0.6), urand(0.1, 0.9));
      in.hold_q456 = in.q.tail<3>();
      Output oa, ob, oc, od;
      a.step(in, oa);
      b.step(in, ob);
      ck_assert(std::memcmp(oa.tau.data(), ob.tau.data(), sizeof(double) * 6) == 0);
      c.step(in, oc);
      d.step(in, od);
      bool bound = od.diag.limits.position_brake > 0;
      for (int k = 0; k < kLimitParts; ++k) bound = bound || od.diag.limits.kind[k] == LimitKind::Position;
      if (bound) {
        ++binding;
      } else {
        ++same;
        ck_assert(std::memcmp(oc.tau.data(), od.tau.data(), sizeof(double) * 6) == 0);
      }
    }
  }
  std::printf("position bound off vs on: %d states the same to the bit, %d where the bound binds\n", same, binding);
  ck_assert(same > 200 && binding > 0);
}
END_TEST

START_TEST(t_held_command) {
  // A command held for k periods (a controller that answers every k-th state) at example 2's boundary point,
  // 1 kHz: HDRAC's rho_r there is about 1/dt, which removes the degenerate velocity in one period; held k >= 3
  // periods it reverses it (k - 1) times over, and the rest diverges (measured: |qd| 39 rad/s after 0.1 s at
  // k = 3). With the held time as the sample interval (what the daemon passes, controller.sample_interval:
  // measured) the arm stays at rest at the nearest boundary point (within 0.05 mm; measured 0.2-5 um), for
  // k = 3, 4 and for holds alternating 3, 4 told the previous hold (max |qd| 0.010-0.047 rad/s, from
  // 0.004-0.012 at the start).
  const Vec3 from(-0.1, 0.2, 0.8), target(-0.05, 0.05, 0.8);
  const Vec3 nearest(-0.1501 / std::sqrt(2.0), 0.1501 / std::sqrt(2.0), 0.8);
  for (Scheme sc : {Scheme::HDRAC, Scheme::DRRAC})
    for (Variant v : {Variant::DDDLSM, Variant::SVD}) {
      ControllerConfig c = cfg(sc, v, Task::Position);
      c.period = 0.001;
      const Controller ctl(model(), c);
      IdealSimSetup su;
      su.q0 = start(Task::Position, from);
      su.target.target_position = target;
      su.duration = 4.0;
      const auto rest = simulate_ideal(ctl, su);
      ck_assert(rest.back().qd.norm() < 0.02);
      for (int pattern : {3, 4, 34})
        for (bool told : {false, true}) {
          Input in = su.target;
          in.hold_q456 = su.q0.tail<3>();
          Vec6 q = rest.back().q, qd = rest.back().qd;
          int previous = 1;
          double top = 0;
          Output y;
          for (int i = 0; i < 1000 && std::isfinite(top) && top < 1e3; ++i) {
            const int k = pattern == 34 ? 3 + (i & 1) : pattern;
            in.q = q;
            in.qd = qd;
            in.sample_interval = told ? previous * c.period : 0.0;
            ctl.step(in, y);
            const double dt = k * c.period;
            q += dt * qd + 0.5 * dt * dt * y.qdd;
            qd += dt * y.qdd;
            previous = k;
            top = std::max(top, qd.norm());
          }
          if (told) {
            ck_assert_msg(top < 0.1 && qd.norm() < 5e-3, "scheme %d variant %d holds %d: max |qd| %g, end %g", int(sc),
                          int(v), pattern, top, qd.norm());
            robot::Kinematics k;
            robot::forward_kinematics(model(), q, k);
            const double off = (k.wrist_center - nearest).norm();
            std::printf("scheme %d variant %d holds %d: max |qd| %.3g rad/s, %.3g mm from the nearest point\n", int(sc),
                        int(v), pattern, top, off * 1e3);
            ck_assert_msg(off < 5e-5, "scheme %d variant %d holds %d: %g m from the nearest point", int(sc), int(v),
                          pattern, off);
          } else {
            ck_assert_msg(!(top < 10.0), "scheme %d variant %d holds %d at the fixed period: max |qd| %g", int(sc),
                          int(v), pattern, top);
          }
        }
    }
}
END_TEST

START_TEST(t_sample_interval_is_period) {
  // sample_interval = k dt is the law of a controller whose period is k dt, to the bit; 0, a negative or a
  // non-finite interval, or the period itself, is the configured period's law.
  for (Scheme sc : {Scheme::HDRAC, Scheme::DRRAC})
    for (Task t : {Task::Position, Task::Pose}) {
      ControllerConfig c = cfg(sc, Variant::SVD, t);
      c.period = 0.001;
      ControllerConfig c3 = c;
      c3.period = 0.003;
      const Controller a(model(), c), b(model(), c3);
      for (int n = 0; n < 50; ++n) {
        Input in = input_near(random_q(), random_qd(1.0), t);
        Output o0, o1, o2, o3, ob;
        a.step(in, o0);
        in.sample_interval = c.period;
        a.step(in, o1);
        in.sample_interval = -1.0;
        a.step(in, o2);
        in.sample_interval = NAN;
        a.step(in, o3);
        ck_assert(same_bits(o0, o1) && same_bits(o0, o2) && same_bits(o0, o3));
        in.sample_interval = 0.0;
        b.step(in, ob);
        in.sample_interval = 0.003;
        a.step(in, o1);
        ck_assert(same_bits(o1, ob));
      }
    }
}
END_TEST

int main() {
  make_suite("damping", {t_damping_peak_25, t_damping_values, t_orientation_errors});
  make_suite("laws", {t_dddlsm_zero_damping_is_inverse, t_far_all_equal, t_svd_forms_match_23, t_computed_torque,
                      t_bounded_at_singular});
  make_suite("degenerate", {t_eq28_one_sample, t_lyapunov, t_lyapunov_wrist_centre});
  make_suite("examples", {t_example2, t_example3, t_example4, t_example5, t_held_command, t_sample_interval_is_period});
  make_suite("realtime", {t_no_allocation, t_determinism});
  make_suite("errors", {t_bad_input, t_bad_config, t_initial_pose});
  make_suite("limits", {t_scale_parts, t_scale_keeps_limits, t_scale_loose_is_paper_law, t_approach_bound,
                        t_approach_levels, t_approach_rate, t_scale_feasible_is_law, t_scale_example2,
                        t_scale_example1, t_scale_unbounded_joint, t_position_bound, t_position_stops_in_range,
                        t_position_off_is_old});
  make_suite("singular", {t_singular_closed_form, t_singular_direct_fallback});
  return hdrac_check_main();
}
