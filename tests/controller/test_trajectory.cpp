// The desired motion: the closed-form trajectories (control/trajectory.hpp) against their definitions and
// their own finite differences, and the controller node tracking them (controller_node.hpp): the time origin
// and start point captured from the first state and logged, x_d(t) in the status, a node rebuilt from the
// logged configuration computing the same bits, a step target replacing the motion, and no allocation in
// a tick with a trajectory. Tolerances: identities of closed forms 1e-12 (values of order 1); central
// differences with h = 1e-5 s: truncation h^2/6 |x'''| below 1e-8 here, rounding 1e-16/h = 1e-11.
#define EIGEN_RUNTIME_NO_MALLOC
#include <hdrac/config/config_io.hpp>
#include <hdrac/config/initial_state.hpp>
#include <hdrac/control/trajectory.hpp>
#include <hdrac/runtime/joint_codec.hpp>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <functional>
#include <memory>
#include <unistd.h>
#include <string>
#include <vector>

#include "controller_node.hpp"

#include "check_main.h"
#include "check_suite.hpp"

extern "C" {
#include "alloc_count.h"
}

using namespace hdrac;
using control::Setpoint;
using Eigen::Vector3d;

namespace {

bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

Setpoint at(const TrajectoryConfig& tr, double t) {
  Setpoint s;
  control::evaluate(tr, t, s);
  return s;
}

// max over a grid of |x'(t) - (x(t+h) - x(t-h)) / 2h| and the same of x''
void check_differences(const TrajectoryConfig& tr, double t0, double t1, double tol_v, double tol_a) {
  const double h = 1e-5;
  double worst_v = 0, worst_a = 0;
  for (double t = t0; t <= t1; t += 0.0137) {
    const Setpoint m = at(tr, t - h), c = at(tr, t), p = at(tr, t + h);
    worst_v = std::max(worst_v, ((p.p - m.p) / (2 * h) - c.v).norm());
    worst_a = std::max(worst_a, ((p.v - m.v) / (2 * h) - c.a).norm());
  }
  ck_assert_msg(worst_v < tol_v, "velocity vs central difference of the position: %.3g", worst_v);
  ck_assert_msg(worst_a < tol_a, "acceleration vs central difference of the velocity: %.3g", worst_a);
}

using Eigen::Vector4d;

Eigen::Matrix3d rotation(const Vector4d& q) { return Eigen::Quaterniond(q[0], q[1], q[2], q[3]).toRotationMatrix(); }

// w x y z of exp(angle [axis]x) R_q, the rotation by angle about axis (base frame) after q
Vector4d turned(const Vector3d& axis, double angle, const Vector4d& q) {
  const Eigen::Quaterniond r = Eigen::Quaterniond(Eigen::AngleAxisd(angle, axis.normalized())) * Eigen::Quaterniond(q[0], q[1], q[2], q[3]);
  return Vector4d(r.w(), r.x(), r.y(), r.z());
}

// the angle between two orientations, rad
double angle_between(const Vector4d& a, const Vector4d& b) {
  return 4.0 * std::asin(std::min(1.0, 0.5 * std::min((a - b).norm(), (a + b).norm())));
}

// omega from the central difference of R: vee((R(t+h) - R(t-h)) / 2h R(t)^T), base frame
Vector3d rate_of(const Vector4d& before, const Vector4d& now, const Vector4d& after, double h) {
  const Eigen::Matrix3d W = (rotation(after) - rotation(before)) / (2 * h) * rotation(now).transpose();
  return Vector3d(W(2, 1) - W(1, 2), W(0, 2) - W(2, 0), W(1, 0) - W(0, 1)) / 2;
}

// Over a grid of t in [t0, t1]: the largest |omega_d - rate of R_d| and |omega_d' - rate of omega_d| by
// central differences with h = 1e-6 s, and the largest jump of R_d between t - 1e-9 and t + 1e-9.
struct RotationCheck {
  double rate = 0, accel = 0, jump = 0, peak_w = 0, peak_dw = 0;
};
template <class Eval>
RotationCheck check_rotation(const Eval& eval, double t0, double t1) {
  const double h = 1e-6;
  RotationCheck r;
  for (double t = t0; t <= t1; t += 0.00137) {
    const Setpoint m = eval(t - h), c = eval(t), p = eval(t + h), l = eval(t - 1e-9), u = eval(t + 1e-9);
    r.rate = std::max(r.rate, (rate_of(m.q, c.q, p.q, h) - c.w).norm());
    r.accel = std::max(r.accel, ((p.w - m.w) / (2 * h) - c.dw).norm());
    r.jump = std::max(r.jump, angle_between(l.q, u.q));
    r.peak_w = std::max(r.peak_w, c.w.norm());
    r.peak_dw = std::max(r.peak_dw, c.dw.norm());
  }
  return r;
}

TrajectoryConfig example_line() {
  TrajectoryConfig tr;
  tr.kind = TrajectoryKind::Line;
  tr.has_from = true;
  tr.from = Vector3d(-0.1, 0.2, 0.8);
  tr.to = Vector3d(0.15, -0.15, 0.6);
  tr.duration = 2.0;
  return tr;
}

TrajectoryConfig example_circle() {
  TrajectoryConfig tr;
  tr.kind = TrajectoryKind::Circle;
  tr.has_from = true;
  tr.from = Vector3d(0.186315, 0.108684, 0.31);  // 1 cm above the plane: only its direction counts
  tr.center = Vector3d(0.48, 0.28, 0.30);
  tr.radius = 0.34;
  tr.normal = Vector3d(0, 0, 2);  // not unit: its direction counts
  tr.period = 4.0;
  tr.turns = 1.0;
  tr.ramp = 0.5;
  return tr;
}

}  // namespace

START_TEST(t_line) {
  TrajectoryConfig tr = example_line();
  const Vector3d d = tr.to - tr.from;
  Setpoint s = at(tr, 0.0);
  ck_assert(s.p == tr.from && s.v.isZero(0) && s.a.isZero(0));
  s = at(tr, 2.0);
  ck_assert(s.p == tr.to && s.v.isZero(0) && s.a.isZero(0));
  s = at(tr, 7.0);
  ck_assert(s.p == tr.to && s.v.isZero(0));
  // the minimum-jerk law's middle: half way, peak speed 15/8 |d| / T, no acceleration
  s = at(tr, 1.0);
  ck_assert_double_eq_tol((s.p - (tr.from + 0.5 * d)).norm(), 0.0, 1e-15);
  ck_assert_double_eq_tol((s.v - 1.875 / 2.0 * d).norm(), 0.0, 1e-15);
  ck_assert_double_eq_tol(s.a.norm(), 0.0, 1e-15);
  // a quarter of the way in time: s(1/4) = 10/64 - 15/256 + 6/1024 = 0.103515625
  s = at(tr, 0.5);
  ck_assert_double_eq_tol((s.p - (tr.from + 0.103515625 * d)).norm(), 0.0, 1e-15);
  // (the law's jerk jumps from 0 to 60 |d| / T^3 = 3.6 m/s^3 at its ends: a central difference of x' that
  // straddles one is off by up to h 3.6 / 4 = 9e-6)
  check_differences(tr, 0.0, 2.5, 1e-8, 1.5e-5);
  // a start delay: at rest on `from` until then, the same motion shifted after
  tr.start = 0.75;
  s = at(tr, 0.5);
  ck_assert(s.p == tr.from && s.v.isZero(0));
  ck_assert_double_eq_tol((at(tr, 1.75).p - (tr.from + 0.5 * d)).norm(), 0.0, 1e-15);
  ck_assert(control::end_time(tr) == 2.75);
}
END_TEST

START_TEST(t_circle) {
  const TrajectoryConfig tr = example_circle();
  const Vector3d n(0, 0, 1), u = Vector3d(tr.from.x() - 0.48, tr.from.y() - 0.28, 0).normalized(), w = n.cross(u);
  const double w0 = 2 * M_PI / tr.period, end = 2 * tr.ramp + tr.turns * tr.period;
  ck_assert_double_eq_tol(control::end_time(tr), end, 1e-15);
  // on the circle, in its plane, at every time
  double worst_r = 0, worst_plane = 0;
  for (double t = -1.0; t < end + 1.0; t += 0.001) {
    const Setpoint s = at(tr, t);
    worst_r = std::max(worst_r, std::abs((s.p - tr.center).norm() - tr.radius));
    worst_plane = std::max(worst_plane, std::abs((s.p - tr.center).dot(n)));
  }
  ck_assert_msg(worst_r < 1e-15 * 100 && worst_plane < 1e-15, "off the circle %.3g, off the plane %.3g", worst_r,
                worst_plane);
  // phase 0 at from's radial direction, at rest
  Setpoint s = at(tr, 0.0);
  ck_assert_double_eq_tol((s.p - (tr.center + tr.radius * u)).norm(), 0.0, 1e-15);
  ck_assert(s.v.isZero(0) && s.a.isZero(0));
  // counter-clockwise about the normal
  s = at(tr, 0.2);
  ck_assert(u.cross(s.v).dot(n) > 0);
  // full rate in the middle: speed r w0, centripetal acceleration r w0^2, no tangential part
  s = at(tr, 2.0);
  ck_assert_double_eq_tol(s.v.norm(), tr.radius * w0, 1e-12);
  ck_assert_double_eq_tol(s.a.norm(), tr.radius * w0 * w0, 1e-12);
  ck_assert_double_eq_tol(s.a.dot(s.v), 0.0, 1e-12);
  // at rest at the end, the phase 2 pi turns + w0 ramp on
  const double phi = 2 * M_PI * tr.turns + w0 * tr.ramp;
  for (double t : {end, end + 0.7}) {
    s = at(tr, t);
    ck_assert_double_eq_tol((s.p - (tr.center + tr.radius * (std::cos(phi) * u + std::sin(phi) * w))).norm(), 0.0,
                            1e-12);
    ck_assert(s.v.isZero(0) && s.a.isZero(0));
  }
  // the rate ramp ends at full rate: speed r w0 at t = ramp, half the angle of a full-rate ramp
  s = at(tr, tr.ramp);
  ck_assert_double_eq_tol(s.v.norm(), tr.radius * w0, 1e-12);
  ck_assert_double_eq_tol((s.p - (tr.center + tr.radius * (std::cos(w0 * tr.ramp / 2) * u +
                                                            std::sin(w0 * tr.ramp / 2) * w))).norm(), 0.0, 1e-12);
  // x' and x'' are the derivatives of x and x', across the ramps' joins too
  check_differences(tr, -0.3, end + 0.3, 1e-8, 1e-6);
  // without ramps: full rate from the start
  TrajectoryConfig sharp = tr;
  sharp.ramp = 0;
  ck_assert_double_eq_tol(at(sharp, 0.001).v.norm(), tr.radius * w0, 1e-12);
}
END_TEST

START_TEST(t_waypoints) {
  // Example 1's move by Ruckig within 3 m/s, 9 m/s^2, 4500 m/s^3, then on to a second point and back.
  TrajectoryConfig tr;
  tr.kind = TrajectoryKind::Waypoints;
  tr.from = Vector3d(-0.1, 0.2, 0.8);
  tr.num_points = 3;
  tr.points[0] = Vector3d(0.15, -0.15, 0.6);
  tr.points[1] = Vector3d(0.3, 0.1, 0.5);
  tr.points[2] = tr.from;
  control::Motion m;
  ck_assert(m.prepare(tr).empty());
  const double end = m.end_time();
  Setpoint s;
  m.evaluate(0.0, s);
  ck_assert(s.p == tr.from && s.v.isZero(0));
  // each point reached at rest, in turn, along the straight line to it, within the limits on every axis
  const Vector3d starts[3] = {tr.from, tr.points[0], tr.points[1]};
  for (int k = 0; k < 3; ++k) {
    m.evaluate(m.reached(k), s);
    ck_assert_msg((s.p - tr.points[k]).norm() < 1e-12 && s.v.norm() < 1e-12 && s.a.norm() < 1e-9,
                  "point %d at %.4f s: off by %.3g m, at %.3g m/s", k + 1, m.reached(k), (s.p - tr.points[k]).norm(),
                  s.v.norm());
    ck_assert(k == 0 || m.reached(k) > m.reached(k - 1));
  }
  ck_assert(m.reached(2) == end);
  double worst_line = 0, peak_v = 0, peak_a = 0;
  for (double t = 0; t <= end + 0.5; t += 0.0005) {
    m.evaluate(t, s);
    peak_v = std::max(peak_v, s.v.cwiseAbs().maxCoeff());
    peak_a = std::max(peak_a, s.a.cwiseAbs().maxCoeff());
    const int k = t < m.reached(0) ? 0 : t < m.reached(1) ? 1 : 2;
    const Vector3d d = (tr.points[k] - starts[k]).normalized(), r = s.p - starts[k];
    worst_line = std::max(worst_line, (r - r.dot(d) * d).norm());
  }
  ck_assert_msg(worst_line < 1e-9, "off the straight line by %.3g m", worst_line);
  ck_assert_msg(peak_v <= 3.0 * (1 + 1e-9) && peak_a <= 9.0 * (1 + 1e-9), "peak |v_i| %.6f, |a_i| %.6f", peak_v, peak_a);
  ck_assert_msg(peak_v > 0.5 && peak_a > 8.0, "the move uses its acceleration limit (%.6f, %.6f)", peak_v, peak_a);
  // the first move: 0.3964 s, the 133rd tick of 3 ms ends it (132 ticks still moving)
  std::printf("waypoints: example 1's move %.4f s (%.1f ticks of 3 ms), the three %.4f s; peak |v_i| %.4f m/s, "
              "|a_i| %.4f m/s^2\n", m.reached(0), m.reached(0) / 0.003, end, peak_v, peak_a);
  ck_assert_msg(m.reached(0) > 132 * 0.003 && m.reached(0) <= 133 * 0.003, "example 1's move ends at %.4f s", m.reached(0));
  m.evaluate(end + 1.0, s);
  ck_assert(s.p == tr.from && s.v.isZero(0) && s.a.isZero(0));
  const double h = 1e-6;
  double worst_v = 0;
  for (double t = 0.001; t < end; t += 0.00731) {
    Setpoint a, b;
    m.evaluate(t - h, a);
    m.evaluate(t + h, b);
    m.evaluate(t, s);
    worst_v = std::max(worst_v, ((b.p - a.p) / (2 * h) - s.v).norm());
  }
  ck_assert_msg(worst_v < 1e-6, "velocity vs central difference of the position: %.3g", worst_v);
}
END_TEST

namespace {

// samples of a quintic c0 + c1 t + ... + c5 t^5 per axis (with its first and second derivatives)
struct Quintic {
  Eigen::Matrix<double, 3, 6> c;
  Vector3d p(double t) const { return c * (Eigen::Matrix<double, 6, 1>() << 1, t, t * t, t * t * t, t * t * t * t, t * t * t * t * t).finished(); }
  Vector3d v(double t) const { return c * (Eigen::Matrix<double, 6, 1>() << 0, 1, 2 * t, 3 * t * t, 4 * t * t * t, 5 * t * t * t * t).finished(); }
  Vector3d a(double t) const { return c * (Eigen::Matrix<double, 6, 1>() << 0, 0, 2, 6 * t, 12 * t * t, 20 * t * t * t).finished(); }
};

TrajectoryConfig sampled(const Quintic& q, const std::vector<double>& ts) {
  auto st = std::make_shared<SampleTable>();
  for (double t : ts) {
    const size_t k = size_t(st->rows++);
    st->t[k] = t;
    st->p[k] = q.p(t);
    st->v[k] = q.v(t);
    st->a[k] = q.a(t);
  }
  TrajectoryConfig tr;
  tr.kind = TrajectoryKind::Samples;
  tr.samples = st;
  return tr;
}

}  // namespace

START_TEST(t_waypoints_dwell) {
  // dwell: the set-point rests that long on each point, then the next segment runs as it would without
  TrajectoryConfig tr;
  tr.kind = TrajectoryKind::Waypoints;
  tr.has_from = true;
  tr.from = Vector3d(-0.1, 0.2, 0.8);
  tr.num_points = 2;
  tr.points[0] = Vector3d(0.15, -0.15, 0.6);
  tr.points[1] = Vector3d(0.3, 0.1, 0.5);
  control::Motion plain, dwelt;
  ck_assert(plain.prepare(tr).empty());
  tr.dwell = 0.5;
  ck_assert(dwelt.prepare(tr).empty());
  const double r0 = plain.reached(0);
  ck_assert(dwelt.reached(0) == r0);
  Setpoint a, b;
  for (double t : {r0 + 1e-9, r0 + 0.25, r0 + 0.5 - 1e-9}) {
    dwelt.evaluate(t, a);
    ck_assert(a.p == tr.points[0] && a.v.isZero(0) && a.a.isZero(0));
    ck_assert_int_eq(dwelt.segment(t), 0);
  }
  double worst = 0;
  for (double t = r0; t < plain.end_time(); t += 0.0031) {
    plain.evaluate(t, a);
    dwelt.evaluate(t + 0.5, b);
    worst = std::max({worst, (a.p - b.p).norm(), (a.v - b.v).norm()});
  }
  ck_assert_msg(worst < 1e-12, "the second segment shifted by the dwell differs by %.3g", worst);
  ck_assert(std::abs(dwelt.end_time() - (plain.end_time() + 1.0)) < 1e-12);
  ck_assert(std::abs(dwelt.reached(1) - (plain.reached(1) + 0.5)) < 1e-12);
}
END_TEST

namespace {

// Three points: a 90 degree turn about z while moving 0.25 m, one that keeps it while moving on, and a
// 120 degree turn about a tilted axis with a 1 cm move (there the rotation's limits set the time).
TrajectoryConfig oriented_waypoints() {
  TrajectoryConfig tr;
  tr.kind = TrajectoryKind::Waypoints;
  tr.has_from = true;
  tr.from = Vector3d(0.4, 0.0, 0.5);
  tr.has_from_orientation = true;
  tr.from_orientation = Vector4d(0, 1, 0, 0);  // tool z down
  tr.num_points = 3;
  tr.points[0] = Vector3d(0.4, 0.25, 0.5);
  tr.points[1] = Vector3d(0.3, 0.25, 0.4);
  tr.points[2] = Vector3d(0.31, 0.25, 0.4);
  tr.point_oriented[0] = true;
  tr.point_orientation[0] = turned(Vector3d::UnitZ(), M_PI / 2, tr.from_orientation);
  tr.point_oriented[2] = true;
  tr.point_orientation[2] = turned(Vector3d(1, 1, 0), 2 * M_PI / 3, tr.point_orientation[0]);
  return tr;
}

}  // namespace

START_TEST(t_waypoints_orientation) {
  // R_d along each segment's geodesic, in phase with the move (both start and end together), continuous at
  // the joins, omega_d and omega_d' the derivatives of R_d and omega_d, within the rotational limits.
  const TrajectoryConfig tr = oriented_waypoints();
  ck_assert(tr.oriented());
  control::Motion m;
  ck_assert(m.prepare(tr).empty());
  const auto eval = [&](double t) {
    Setpoint s;
    m.evaluate(t, s);
    return s;
  };
  const Vector4d want[3] = {tr.point_orientation[0], tr.point_orientation[0], tr.point_orientation[2]};
  const Vector3d starts[3] = {tr.from, tr.points[0], tr.points[1]};
  const double angles[3] = {M_PI / 2, 0.0, 2 * M_PI / 3};
  ck_assert(angle_between(eval(0.0).q, tr.from_orientation) == 0.0);
  double worst_phase = 0, begin = 0;
  for (int k = 0; k < 3; ++k) {
    const Setpoint s = eval(m.reached(k));
    ck_assert_msg(angle_between(s.q, want[k]) < 1e-12 && s.w.norm() < 1e-12 && s.dw.norm() < 1e-9,
                  "point %d: %.3g rad off its orientation, at %.3g rad/s", k + 1, angle_between(s.q, want[k]), s.w.norm());
    // the fraction of the turn done is the fraction of the move done
    for (double t = begin; t < m.reached(k); t += 0.0011) {
      const Setpoint c = eval(t);
      const double moved = (c.p - starts[k]).norm() / (tr.points[k] - starts[k]).norm();
      const double turned = angles[k] > 0 ? angle_between(c.q, k ? want[k - 1] : tr.from_orientation) / angles[k] : moved;
      worst_phase = std::max(worst_phase, std::abs(moved - turned));
      if (angles[k] == 0) ck_assert(c.w.isZero(0) && angle_between(c.q, want[k]) == 0.0);  // kept
    }
    begin = m.reached(k);
  }
  ck_assert_msg(worst_phase < 1e-9, "the turn leaves the move's phase by %.3g", worst_phase);
  for (int k = 0; k < 2; ++k) {  // at the joins, at rest: R_d continues, omega_d is 0 on both sides
    const Setpoint l = eval(m.reached(k) - 1e-9), u = eval(m.reached(k) + 1e-9);
    ck_assert_msg(angle_between(l.q, u.q) < 1e-12 && l.w.norm() < 1e-7 && u.w.norm() < 1e-7, "join %d: %.3g rad, %.3g, %.3g rad/s",
                  k + 1, angle_between(l.q, u.q), l.w.norm(), u.w.norm());
  }
  const RotationCheck r = check_rotation(eval, 0.0005, m.end_time() + 0.1);
  std::printf("waypoints: oriented, %.4f s; R_d jumps %.3g rad at most, omega_d off the rate of R_d by %.3g rad/s, "
              "omega_d' off the rate of omega_d by %.3g rad/s^2; peak |omega_d| %.4f rad/s, |omega_d'| %.4f rad/s^2\n",
              m.end_time(), r.jump, r.rate, r.accel, r.peak_w, r.peak_dw);
  ck_assert_msg(r.jump < 1e-8, "R_d jumps by %.3g rad", r.jump);  // |omega| 2e-9 s: 5e-9
  ck_assert_msg(r.rate < 1e-6 && r.accel < 1e-5, "omega_d %.3g, omega_d' %.3g off the differences", r.rate, r.accel);
  ck_assert_msg(r.peak_w <= 2.5 * (1 + 1e-9) && r.peak_dw <= 17.0 * (1 + 1e-9), "peaks %.6f, %.6f", r.peak_w, r.peak_dw);
  ck_assert_msg(r.peak_w > 2.0 && r.peak_dw > 16.0, "the last turn uses the rotational limits (%.4f, %.4f)", r.peak_w, r.peak_dw);
  // tighter limits are kept, and slow the motion
  TrajectoryConfig slow = tr;
  slow.max_angular_velocity = 0.5;
  slow.max_angular_acceleration = 2.0;
  control::Motion ms;
  ck_assert(ms.prepare(slow).empty());
  const RotationCheck rs = check_rotation([&](double t) { Setpoint s; ms.evaluate(t, s); return s; }, 0.0, ms.end_time());
  ck_assert_msg(rs.peak_w <= 0.5 * (1 + 1e-9) && rs.peak_dw <= 2.0 * (1 + 1e-9) && rs.peak_w > 0.45, "slow: %.6f, %.6f",
                rs.peak_w, rs.peak_dw);
  ck_assert(ms.end_time() > m.end_time() + 1.0);
  // the translation of a trajectory with orientations moves as without them where the turn is not slower
  TrajectoryConfig plain = tr;
  for (bool& o : plain.point_oriented) o = false;
  ck_assert(!plain.oriented());
  control::Motion mp;
  ck_assert(mp.prepare(plain).empty());
  ck_assert(std::abs(mp.reached(1) - mp.reached(0) - (m.reached(1) - m.reached(0))) < 1e-9);
  ck_assert(eval(0.0).p == tr.from && eval(m.end_time() + 1).p == tr.points[2]);
  Setpoint held;
  mp.evaluate(0.3, held);
  ck_assert(held.q == Vector4d(1, 0, 0, 0) && held.w.isZero(0));  // without orientations q is left alone
}
END_TEST

START_TEST(t_samples) {
  // Between two rows the interpolation is the quintic that matches x, x', x'' at both: a quintic sampled at
  // uneven times is reproduced exactly (to rounding, values of order 1: 1e-12), and so are its derivatives.
  Quintic q;
  q.c << 0.1, -0.3, 0.7, 0.25, -0.4, 0.12,  //
      -0.2, 0.5, -0.1, 0.6, 0.05, -0.08,   //
      0.8, 0.0, 0.3, -0.45, 0.2, -0.02;
  const TrajectoryConfig tr = sampled(q, {0.0, 0.13, 0.5, 0.51, 1.2, 2.0});
  double worst_p = 0, worst_v = 0, worst_a = 0;
  for (double t = 0.0005; t < 2.0; t += 0.00173) {
    const Setpoint s = at(tr, t);
    worst_p = std::max(worst_p, (s.p - q.p(t)).norm());
    worst_v = std::max(worst_v, (s.v - q.v(t)).norm());
    worst_a = std::max(worst_a, (s.a - q.a(t)).norm());
  }
  std::printf("samples: a sampled quintic reproduced to %.3g m, %.3g m/s, %.3g m/s^2\n", worst_p, worst_v, worst_a);
  ck_assert_msg(worst_p < 1e-12 && worst_v < 1e-11 && worst_a < 1e-10, "off the quintic: %.3g m, %.3g m/s, %.3g m/s^2",
                worst_p, worst_v, worst_a);
  // a function that is not a quintic: the pieces differ, but meet at each row in x, x', x'' (the row's own)
  auto st = std::make_shared<SampleTable>();
  for (int k = 0; k < 9; ++k) {
    const double t = 0.25 * k;
    st->t[size_t(k)] = t;
    st->p[size_t(k)] = Vector3d(std::sin(3 * t), std::cos(2 * t), t * t);
    st->v[size_t(k)] = Vector3d(3 * std::cos(3 * t), -2 * std::sin(2 * t), 2 * t);
    st->a[size_t(k)] = Vector3d(-9 * std::sin(3 * t), -4 * std::cos(2 * t), 2);
  }
  st->rows = 9;
  TrajectoryConfig wavy;
  wavy.kind = TrajectoryKind::Samples;
  wavy.samples = st;
  wavy.start = 0.5;
  double jump_p = 0, jump_v = 0, jump_a = 0, at_row = 0;
  for (int k = 1; k < 8; ++k) {
    const double t = wavy.start + st->t[size_t(k)], e = 1e-9;
    const Setpoint l = at(wavy, t - e), r = at(wavy, t + e), c = at(wavy, t);
    jump_p = std::max(jump_p, (r.p - l.p).norm());
    jump_v = std::max(jump_v, (r.v - l.v).norm());
    jump_a = std::max(jump_a, (r.a - l.a).norm());
    at_row = std::max({at_row, (c.p - st->p[size_t(k)]).norm(), (c.v - st->v[size_t(k)]).norm(),
                       (c.a - st->a[size_t(k)]).norm()});
  }
  ck_assert_msg(at_row < 1e-12, "off the rows by %.3g", at_row);
  // over 2e-9 s: x moves by |x'| 2e-9 (|x'| <= 4), x' by |x''| 2e-9 (<= 10), x'' by |x'''| 2e-9 (<= 1e3)
  ck_assert_msg(jump_p < 1e-8 && jump_v < 1e-7 && jump_a < 1e-5, "jumps at the rows: %.3g, %.3g, %.3g", jump_p, jump_v, jump_a);
  check_differences(wavy, 0.6, 2.4, 1e-6, 1e-4);
  // held: before start + t_0 at the first row's x, after the last row at its x, at rest
  Setpoint s = at(wavy, 0.2);
  ck_assert(s.p == st->p[0] && s.v.isZero(0) && s.a.isZero(0));
  s = at(wavy, 10.0);
  ck_assert(s.p == st->p[8] && s.v.isZero(0) && s.a.isZero(0));
  ck_assert(control::end_time(wavy) == 2.5);
  // one row: held there
  st->rows = 1;
  s = at(wavy, 3.0);
  ck_assert(s.p == st->p[0] && s.v.isZero(0));
}
END_TEST

START_TEST(t_samples_orientation) {
  // Oriented rows: R_d on the geodesic (slerp) between two rows, its angle the quintic of the rows' omega and
  // omega' along the geodesic's axis. A turn about a fixed axis by a quintic angle is reproduced exactly;
  // one whose axis wanders meets every row and has omega_d, omega_d' the derivatives of R_d, omega_d.
  const Vector3d u = Vector3d(1, -2, 0.5).normalized();
  const Vector4d q0 = turned(Vector3d(0.2, 1, 0), 0.7, Vector4d(1, 0, 0, 0));
  const auto angle = [](double t) { return 0.3 * t + 0.8 * t * t - 0.25 * t * t * t + 0.02 * t * t * t * t * t; };
  const auto rate = [](double t) { return 0.3 + 1.6 * t - 0.75 * t * t + 0.1 * t * t * t * t; };
  const auto accel = [](double t) { return 1.6 - 1.5 * t + 0.4 * t * t * t; };
  const auto oriented = [&](const std::vector<double>& ts, const std::function<Vector3d(double)>& axis_at) {
    auto st = std::make_shared<SampleTable>();
    st->oriented = true;
    for (double t : ts) {
      const size_t k = size_t(st->rows++);
      st->t[k] = t;
      st->p[k] = st->v[k] = st->a[k] = Vector3d::Zero();
      const Vector3d a = axis_at(t);
      st->q[k] = turned(a, angle(t), q0);
      st->w[k] = rate(t) * a;
      st->dw[k] = accel(t) * a;
    }
    TrajectoryConfig tr;
    tr.kind = TrajectoryKind::Samples;
    tr.samples = st;
    return tr;
  };
  const TrajectoryConfig fixed = oriented({0.0, 0.2, 0.55, 0.6, 1.3, 2.0}, [&](double) { return u; });
  ck_assert(fixed.oriented());
  double worst_q = 0, worst_w = 0, worst_dw = 0;
  for (double t = 0.0005; t < 2.0; t += 0.00173) {
    const Setpoint c = at(fixed, t);
    worst_q = std::max(worst_q, angle_between(c.q, turned(u, angle(t), q0)));
    worst_w = std::max(worst_w, (c.w - rate(t) * u).norm());
    worst_dw = std::max(worst_dw, (c.dw - accel(t) * u).norm());
  }
  std::printf("samples: a turn by a quintic angle reproduced to %.3g rad, %.3g rad/s, %.3g rad/s^2\n", worst_q, worst_w, worst_dw);
  ck_assert_msg(worst_q < 1e-12 && worst_w < 1e-11 && worst_dw < 1e-10, "off the turn: %.3g, %.3g, %.3g", worst_q, worst_w, worst_dw);
  // an axis that wanders (each piece on its own geodesic): continuous, and omega_d the rate of R_d
  const TrajectoryConfig wander = oriented({0.0, 0.25, 0.5, 0.75, 1.0, 1.25, 1.5},
                                           [](double t) { return Vector3d(std::cos(t), std::sin(t), 0.5).normalized(); });
  const RotationCheck r = check_rotation([&](double t) { return at(wander, t); }, 0.001, 1.6);
  ck_assert_msg(r.jump < 1e-8 && r.rate < 1e-6 && r.accel < 1e-5, "wandering axis: jump %.3g, rate %.3g, accel %.3g", r.jump,
                r.rate, r.accel);
  for (int k = 0; k < 7; ++k)
    ck_assert(angle_between(at(wander, wander.samples->t[size_t(k)]).q, wander.samples->q[size_t(k)]) < 1e-12);
  // held before the first row and after the last, at rest
  const Setpoint after = at(wander, 5.0);
  ck_assert(after.q == wander.samples->q[6] && after.w.isZero(0) && after.dw.isZero(0));
  // rows more than half a turn apart (7 rad/s about a fixed axis, rows 0.5 s apart: 3.5 rad; from -8 rad/s at
  // 2 rad/s^2: 3.75, 3.25, 2.75 rad) are turned the way their omega say, and reproduced; rows 3 rad apart at
  // rest on both go the short way
  const auto spin = [&](double rate, double h, double accel) {
    auto sp = std::make_shared<SampleTable>();
    sp->oriented = true;
    for (int k = 0; k < 4; ++k) {
      const size_t i = size_t(sp->rows++);
      const double t = h * k;
      sp->t[i] = t;
      sp->p[i] = sp->v[i] = sp->a[i] = Vector3d::Zero();
      Vector4d q = turned(u, rate * t + 0.5 * accel * t * t, q0);
      if (i > 0 && q.dot(sp->q[i - 1]) < 0) q = -q;
      sp->q[i] = q;
      sp->w[i] = (rate + accel * t) * u;
      sp->dw[i] = accel * u;
    }
    TrajectoryConfig tr;
    tr.kind = TrajectoryKind::Samples;
    tr.samples = sp;
    return tr;
  };
  const TrajectoryConfig fast = spin(7.0, 0.5, 0.0), slowing = spin(-8.0, 0.5, 2.0);
  double fast_q = 0, fast_w = 0;
  for (double t = 0.001; t < 1.5; t += 0.00173) {
    const Setpoint c = at(fast, t), d = at(slowing, t);
    fast_q = std::max({fast_q, angle_between(c.q, turned(u, 7.0 * t, q0)), angle_between(d.q, turned(u, -8.0 * t + t * t, q0))});
    fast_w = std::max({fast_w, (c.w - 7.0 * u).norm(), (d.w - (-8.0 + 2.0 * t) * u).norm()});
  }
  std::printf("samples: rows up to 3.75 rad apart, turned the rows' way: off by %.3g rad, %.3g rad/s\n", fast_q, fast_w);
  ck_assert_msg(fast_q < 1e-12 && fast_w < 1e-11, "more than half a turn between rows: off by %.3g rad, %.3g rad/s", fast_q, fast_w);
  const TrajectoryConfig still = oriented({0.0, 1.0}, [&](double) { return u; });
  auto rest = std::make_shared<SampleTable>(*still.samples);
  rest->q[1] = turned(u, 3.0, rest->q[0]);
  rest->w[0] = rest->w[1] = rest->dw[0] = rest->dw[1] = Vector3d::Zero();
  TrajectoryConfig short_way = still;
  short_way.samples = rest;
  const Setpoint mid = at(short_way, 0.5);
  ck_assert_msg(angle_between(mid.q, turned(u, 1.5, rest->q[0])) < 1e-12 && mid.w.dot(u) > 0,
                "rows 3 rad apart at rest: not the short way (%.3g rad off)", angle_between(mid.q, turned(u, 1.5, rest->q[0])));
  // the same orientation on two rows whose omega turn a full turn between them, not about the geodesic's
  // (any) axis: beyond 7/8 of a turn the short way, where J(r_1)^-1 stays bounded
  auto full = std::make_shared<SampleTable>(*rest);
  full->q[1] = full->q[0];
  full->w[0] = full->w[1] = -2.0 * M_PI * Vector3d(1, 0.3, 0).normalized();
  TrajectoryConfig round = still;
  round.samples = full;
  for (double t : {0.25, 0.5, 0.75}) {
    const Setpoint c = at(round, t);
    ck_assert_msg(c.q.allFinite() && c.w.allFinite() && c.dw.allFinite() && c.w.norm() < 20.0,
                  "a full turn between rows: omega_d %.3g rad/s", c.w.norm());
  }
  // a table without the columns leaves q alone
  ck_assert(at(sampled(Quintic{}, {0.0, 1.0}), 0.5).q == Vector4d(1, 0, 0, 0));
}
END_TEST

START_TEST(t_samples_tilted_axis) {
  // A top: the tool spins at psi(t) about an axis tilted 40 degrees from the vertical, and that axis turns
  // about the vertical at phi(t), R(t) = Rz(phi) exp(psi [a0]x) R0. omega = phi' z + psi' a(t), a(t) = Rz(phi) a0,
  // is never along the geodesic between two rows (the chord's axis): the across-axis part is phi' z x a(t)
  // over a row's h. Sampled every 0.1 s with the exact R, omega, omega', the rows must be met in all three
  // and the pieces between them follow the top to the Hermite quintic's h^6 order.
  const double tilt = 40.0 * M_PI / 180.0;
  const Vector3d z = Vector3d::UnitZ(), a0(std::sin(tilt), 0.0, std::cos(tilt));
  const Vector4d q0 = turned(Vector3d(0.3, -1, 0.2), 2.1, Vector4d(1, 0, 0, 0));
  const auto phi = [](double t) { return Vector3d(0.9 * t + 0.1 * t * t, 0.9 + 0.2 * t, 0.2); };  // value, rate, accel
  const auto psi = [](double t) { return Vector3d(2.0 * t - 0.15 * t * t, 2.0 - 0.3 * t, -0.3); };
  struct Pose {
    Vector4d q;
    Vector3d w, dw;
  };
  const auto top = [&](double t) {
    const Vector3d f = phi(t), p = psi(t);
    const Vector3d a = Eigen::AngleAxisd(f[0], z) * a0;
    Pose r;
    r.q = turned(z, f[0], turned(a0, p[0], q0));
    r.w = f[1] * z + p[1] * a;
    r.dw = f[2] * z + p[2] * a + p[1] * f[1] * z.cross(a);
    return r;
  };
  const auto sampled_top = [&](double h) {
    auto st = std::make_shared<SampleTable>();
    st->oriented = true;
    for (int k = 0; k * h <= 2.0 + 1e-9; ++k) {
      const double t = h * k;
      const Pose r = top(t);
      const size_t i = size_t(st->rows++);
      st->t[i] = t;
      st->p[i] = st->v[i] = st->a[i] = Vector3d::Zero();
      st->q[i] = i > 0 && r.q.dot(st->q[i - 1]) < 0 ? Vector4d(-r.q) : r.q;
      st->w[i] = r.w;
      st->dw[i] = r.dw;
    }
    TrajectoryConfig tr;
    tr.kind = TrajectoryKind::Samples;
    tr.samples = st;
    return tr;
  };
  const auto off_top = [&](const TrajectoryConfig& tr) {  // largest distance from the top: rad, rad/s, rad/s^2
    Vector3d worst = Vector3d::Zero();
    for (double t = 0.0005; t < 2.0; t += 0.00173) {
      const Setpoint c = at(tr, t);
      const Pose r = top(t);
      worst = worst.cwiseMax(Vector3d(angle_between(c.q, r.q), (c.w - r.w).norm(), (c.dw - r.dw).norm()));
    }
    return worst;
  };
  const TrajectoryConfig tr = sampled_top(0.1);
  const SampleTable* st = tr.samples.get();
  ck_assert_int_eq(st->rows, 21);
  // at the rows, from either side
  double row_q = 0, row_w = 0, row_dw = 0, across = 0;
  for (int k = 1; k < 20; ++k) {
    const double t = st->t[size_t(k)];
    for (double e : {-1e-12, 1e-12}) {
      const Setpoint c = at(tr, t + e);
      row_q = std::max(row_q, angle_between(c.q, st->q[size_t(k)]));
      row_w = std::max(row_w, (c.w - st->w[size_t(k)]).norm());
      row_dw = std::max(row_dw, (c.dw - st->dw[size_t(k)]).norm());
    }
    const Pose r = top(t), n = top(t + 0.1);
    const Eigen::Quaterniond dq = Eigen::Quaterniond(n.q[0], n.q[1], n.q[2], n.q[3]) *
                                  Eigen::Quaterniond(r.q[0], r.q[1], r.q[2], r.q[3]).conjugate();
    const Vector3d chord = dq.vec().normalized();  // the geodesic's axis from this row to the next
    across = std::max(across, (r.w - r.w.dot(chord) * chord).norm());
  }
  // between the rows, against the top; with rows twice as dense, R_d's error falls as h^6 (64x)
  const Vector3d off = off_top(tr), off_dense = off_top(sampled_top(0.05));
  const double worst_q = off[0], worst_w = off[1], worst_dw = off[2];
  const RotationCheck rc = check_rotation([&](double t) { return at(tr, t); }, 0.001, 1.99);
  std::printf("samples: a top about a tilted axis (|omega| across the chord up to %.3g rad/s): at the rows off by "
              "%.3g rad, %.3g rad/s, %.3g rad/s^2; between them %.3g rad, %.3g rad/s, %.3g rad/s^2; omega_d off the "
              "rate of R_d by %.3g, omega_d' off the rate of omega_d by %.3g, R_d jumps %.3g\n",
              across, row_q, row_w, row_dw, worst_q, worst_w, worst_dw, rc.rate, rc.accel, rc.jump);
  std::printf("samples: the top every 0.05 s: %.3g rad, %.3g rad/s, %.3g rad/s^2 (R_d's error %.1fx smaller)\n", off_dense[0],
              off_dense[1], off_dense[2], off[0] / off_dense[0]);
  ck_assert_msg(across > 0.05, "the test's omega lies along the chords (%.3g rad/s across)", across);
  ck_assert_msg(row_q < 1e-11 && row_w < 1e-10 && row_dw < 1e-9, "off the rows: %.3g rad, %.3g rad/s, %.3g rad/s^2", row_q,
                row_w, row_dw);
  ck_assert_msg(worst_q < 5e-9 && worst_w < 1e-7 && worst_dw < 1e-5, "off the top: %.3g rad, %.3g rad/s, %.3g rad/s^2",
                worst_q, worst_w, worst_dw);
  ck_assert_msg(off[0] > 30 * off_dense[0], "R_d's error does not fall as h^6: %.3g at h = 0.1 s, %.3g at 0.05 s", off[0],
                off_dense[0]);
  ck_assert_msg(rc.jump < 1e-8 && rc.rate < 1e-6 && rc.accel < 1e-5, "R_d jump %.3g, rate %.3g, accel %.3g", rc.jump, rc.rate,
                rc.accel);
}
END_TEST

START_TEST(t_samples_file) {
  // The committed file: path-through-hole's minimum-jerk line every 0.1 s, which the interpolation reproduces
  // between the rows (the file's numbers are the closed form's to 17 digits: 1e-14 m).
  const std::string dir = std::string(HDRAC_SOURCE_DIR_FOR_TESTS) + "/scenarios/";
  const Scenario sc = load_scenario(dir + "path-through-hole-samples.yaml");
  const Scenario line = load_scenario(dir + "path-through-hole.yaml");
  ck_assert(sc.trajectory.kind == TrajectoryKind::Samples && sc.trajectory.samples->rows == 21);
  TrajectoryConfig lt = line.trajectory;
  lt.has_from = true;
  lt.from = Vector3d(-0.1, 0.2, 0.8);
  double worst = 0, worst_v = 0;
  for (double t = 0; t < 2.5; t += 0.003) {
    worst = std::max(worst, (at(sc.trajectory, t).p - at(lt, t).p).norm());
    worst_v = std::max(worst_v, (at(sc.trajectory, t).v - at(lt, t).v).norm());
  }
  std::printf("samples: path-through-hole-samples.csv off the line by at most %.3g m, %.3g m/s\n", worst, worst_v);
  ck_assert_msg(worst < 1e-14 && worst_v < 1e-13, "the samples leave the line by %.3g m, %.3g m/s", worst, worst_v);
  ck_assert(control::end_time(sc.trajectory) == 2.0);
  // logged inline: the configuration's JSON carries the rows and reads back as itself without the file
  const std::string j = to_json(sc);
  ck_assert(j.find("\"samples\"") != std::string::npos);
  const Scenario back = parse_scenario(j, "/nonexistent/HDRAC_CONFIG");
  ck_assert(to_json(back) == j);
  for (int k = 0; k < 21; ++k) {
    const size_t i = size_t(k);
    ck_assert(same_bits(back.trajectory.samples->t[i], sc.trajectory.samples->t[i]));
    for (int c = 0; c < 3; ++c)
      ck_assert(same_bits(back.trajectory.samples->p[i][c], sc.trajectory.samples->p[i][c]) &&
                same_bits(back.trajectory.samples->v[i][c], sc.trajectory.samples->v[i][c]) &&
                same_bits(back.trajectory.samples->a[i][c], sc.trajectory.samples->a[i][c]));
  }
  // the largest table's JSON fits a configuration message (64 KiB) with room for the rest
  auto big = std::make_shared<SampleTable>();
  for (int k = 0; k < kMaxSamples; ++k) {
    const size_t i = size_t(k);
    big->t[i] = 1000.0 + 0.1234567890123456789 * k;
    big->p[i] = big->v[i] = big->a[i] = Vector3d(-1.2345678901234567e-100, -0.12345678901234567, -1234.5678901234567);
  }
  big->rows = kMaxSamples;
  Scenario bs = sc;
  bs.trajectory.samples = big;
  const std::string bj = to_json(bs);
  std::printf("samples: a full table of %d rows of 24-character numbers: %zu bytes of configuration\n", kMaxSamples, bj.size());
  ck_assert_msg(bj.size() < 63000, "a full table's configuration is %zu bytes", bj.size());
  ck_assert(to_json(parse_scenario(bj, "HDRAC_CONFIG")) == bj);
}
END_TEST

START_TEST(t_samples_errors) {
  // Each bad file (the orientation columns' too) is refused at configuration time with one line naming the
  // key, the file and the line.
  char dir[] = "/tmp/hdrac-samples-XXXXXX";
  ck_assert(mkdtemp(dir) != nullptr);
  const std::string d = dir;
  const std::string good = "0, 0, 0, 1, 0, 0, 0, 0, 0, 0\n";
  std::string many;
  for (int k = 0; k <= kMaxSamples; ++k) many += std::to_string(k) + ", 0, 0, 1, 0, 0, 0, 0, 0, 0\n";
  const struct { const char* name; std::string csv; const char* says; } bad[] = {
      {"unsorted", good + "0.2, 0, 0, 1, 0, 0, 0, 0, 0, 0\n0.1, 0, 0, 1, 0, 0, 0, 0, 0, 0\n", "line 3: t 0.1"},
      {"repeated", good + "0, 0, 0, 1, 0, 0, 0, 0, 0, 0\n", "line 2: t 0"},
      {"nan", good + "0.1, 0, nan, 1, 0, 0, 0, 0, 0, 0\n", "line 2 column 3 is not a finite number"},
      {"inf", "# a comment\n" + good + "0.1, 0, 0, 1, 0, inf, 0, 0, 0, 0\n", "line 3 column 6 is not a finite number"},
      {"short", good + "0.1, 0, 0, 1, 0, 0, 0, 0, 0\n", "line 2 has 9 columns, not 10"},
      {"long", good + "0.1, 0, 0, 1, 0, 0, 0, 0, 0, 0, 0, 0, 0\n", "line 2 has 13 columns, not 10"},
      {"word", good + "0.1, 0, zero, 1, 0, 0, 0, 0, 0, 0\n", "line 2 column 3 is not a number: \"zero\""},
      {"empty_field", good + "0.1, 0, , 1, 0, 0, 0, 0, 0, 0\n", "line 2 column 3 is empty"},
      {"negative_t", "-0.5, 0, 0, 1, 0, 0, 0, 0, 0, 0\n", "t must be >= 0"},
      {"no_rows", "# only a comment\n\n", "holds no rows"},
      {"too_many", many, "more than 200 rows"},
      {"fifteen", good + "0.1, 0, 0, 1, 0, 0, 0, 0, 0, 0, 1, 0, 0, 0, 0\n", "line 2 has 15 columns, not 10"},
      {"widths", good + "0.1, 0, 0, 1, 0, 0, 0, 0, 0, 0, 1, 0, 0, 0, 0, 0, 0, 0, 0, 0\n", "line 2 has 20 columns, the rows before it 10"},
      {"not_unit", "0, 0, 0, 1, 0, 0, 0, 0, 0, 0, 1, 0, 0, 0, 0, 0, 0, 0, 0, 0\n0.1, 0, 0, 1, 0, 0, 0, 0, 0, 0, 0.9, 0, 0, 0, 0, 0, 0, 0, 0, 0\n",
       "line 2 columns 11-14 (qw, qx, qy, qz) are not a unit quaternion"},
      {"nan_omega", "0, 0, 0, 1, 0, 0, 0, 0, 0, 0, 1, 0, 0, 0, 0, nan, 0, 0, 0, 0\n", "line 1 column 16 is not a finite number"},
  };
  const std::string yaml = d + "/s.yaml";
  for (const auto& b : bad) {
    std::FILE* f = std::fopen((d + "/" + b.name + ".csv").c_str(), "w");
    std::fputs(b.csv.c_str(), f);
    std::fclose(f);
    const std::string text = std::string("trajectory: {kind: samples, file: ") + b.name + ".csv}\n";
    bool threw = false;
    try {
      parse_scenario(text, yaml);
    } catch (const ConfigError& e) {
      threw = true;
      const std::string w = e.what();
      ck_assert_msg(w.find("trajectory.file") != std::string::npos && w.find(b.says) != std::string::npos &&
                        w.find(std::string(b.name) + ".csv") != std::string::npos && w.find('\n') == std::string::npos,
                    "%s: the error '%s' does not say %s", b.name, e.what(), b.says);
    }
    ck_assert_msg(threw, "%s was accepted", b.name);
  }
  for (const std::string& text : {std::string("trajectory: {kind: samples}"), std::string("trajectory: {kind: samples, file: none.csv}"),
                                   std::string("trajectory: {kind: samples, file: /dev/zero}"), std::string("trajectory: {kind: samples, file: /tmp}"),
                                   std::string("trajectory: {kind: samples, samples: [[0, 1, 2]]}"),
                                   std::string("trajectory: {kind: samples, samples: [[0, 0, 0, .nan, 0, 0, 0, 0, 0, 0]]}")}) {
    bool threw = false;
    try {
      parse_scenario(text, yaml);
    } catch (const ConfigError& e) {
      threw = std::string(e.what()).find("trajectory.") != std::string::npos;
    }
    ck_assert_msg(threw, "'%s' was accepted", text.c_str());
  }
  // a trajectory from the bus names no file to open; inline rows it may carry
  controller::ControllerNode node(parse_scenario("initial: {position: [-0.1, 0.2, 0.8]}\n", yaml));
  std::string why;
  ck_assert(!node.set_trajectory("{kind: samples, file: /etc/passwd}", why));
  ck_assert_msg(why.find("not read at run time") != std::string::npos, "%s", why.c_str());
  ck_assert(node.set_trajectory("{kind: samples, samples: [[0, 0.1, 0.2, 0.5, 0, 0, 0, 0, 0, 0]]}", why));
  ck_assert(!node.set_trajectory("{kind: samples, samples: [[0, 0.1, 200, 0.5, 0, 0, 0, 0, 0, 0]]}", why));
  // comments, blank lines, CR LF and spaces are read
  std::FILE* f = std::fopen((d + "/ok.csv").c_str(), "w");
  std::fputs("# t, x, ...\r\n\r\n 0 ,0.1,0.2,0.3,0,0,0,0,0,0\r\n1e-1, 0.1, 0.2, 0.3, 0, 0, 0, 0, 0, 0\r\n", f);
  std::fclose(f);
  const Scenario ok = parse_scenario("trajectory: {kind: samples, file: ok.csv}\n", yaml);
  ck_assert_int_eq(ok.trajectory.samples->rows, 2);
  ck_assert(ok.trajectory.samples->t[1] == 0.1 && ok.trajectory.samples->p[1][2] == 0.3);
  ck_assert(!ok.trajectory.oriented());
  // the orientation columns: read, and logged inline so that they read back as themselves
  f = std::fopen((d + "/oriented.csv").c_str(), "w");
  std::fputs("0, 0.1, 0.2, 0.3, 0, 0, 0, 0, 0, 0, 0, 1, 0, 0, 0, 0, 0, 0, 0, 0\n"
             "0.5, 0.1, 0.2, 0.3, 0, 0, 0, 0, 0, 0, 0, 0.7071067811865476, 0.7071067811865476, 0, 0, 0, 0.4, 0, 0, 0\n", f);
  std::fclose(f);
  const Scenario oq = parse_scenario("trajectory: {kind: samples, file: oriented.csv}\n", yaml);
  ck_assert(oq.trajectory.oriented() && oq.trajectory.samples->rows == 2);
  ck_assert(oq.trajectory.samples->q[1][1] == 0.7071067811865476 && oq.trajectory.samples->w[1][2] == 0.4);
  const std::string oj = to_json(oq);
  ck_assert(to_json(parse_scenario(oj, "HDRAC_CONFIG")) == oj);
  std::remove((d + "/oriented.csv").c_str());
  for (const auto& b : bad) std::remove((d + "/" + b.name + ".csv").c_str());
  std::remove((d + "/ok.csv").c_str());
  ::rmdir(dir);
}
END_TEST

// ------------------------------------------------------------------------------------------------ node
namespace {

const char* kLineScenario = R"(
name: line-test
duration: 3.0
controller: {scheme: hdrac, variant: dddlsm, task: position, damping: rho2}
initial: {position: [-0.1, 0.2, 0.8], arm: right, elbow: up}
trajectory: {kind: line, to: [0.15, -0.15, 0.6], duration: 2.0}
)";
const char* kCircleScenario = R"(
name: circle-test
duration: 3.0
controller: {scheme: darac, variant: dddlsm, task: position, damping: rho2}
initial: {position: [0.186315, 0.108684, 0.3], arm: right, elbow: up}
trajectory: {kind: circle, center: [0.48, 0.28, 0.30], radius: 0.34, period: 4, ramp: 0.5}
)";
const char* kWaypointScenario = R"(
name: waypoint-test
duration: 3.0
controller: {scheme: hdrac, variant: dddlsm, task: pose, damping: rho2}
initial: {position: [-0.1, 0.2, 0.8], arm: right, elbow: up}
trajectory: {kind: waypoints, points: [[0.15, -0.15, 0.6], [0.3, 0.1, 0.5]], max_velocity: 1.0}
)";

// a 60 degree turn about z while moving, then a point that keeps it
const char* kOrientedScenario = R"(
name: oriented-test
duration: 3.0
controller: {scheme: hdrac, variant: dddlsm, task: pose, damping: rho2}
initial: {position: [-0.1, 0.2, 0.8], arm: right, elbow: up}
trajectory: {kind: waypoints, points: [[0.15, -0.15, 0.6, 0.8660254037844387, 0, 0, 0.5], [0.3, 0.1, 0.5]], max_velocity: 1.0}
)";

// the same, started mid-turn (as a run-time replacement logs it): the first segment times the rotation vector
const char* kOrientedMovingScenario = R"(
name: oriented-moving-test
duration: 3.0
controller: {scheme: hdrac, variant: dddlsm, task: pose, damping: rho2}
initial: {position: [-0.1, 0.2, 0.8], arm: right, elbow: up}
trajectory: {kind: waypoints, points: [[0.15, -0.15, 0.6, 0.8660254037844387, 0, 0, 0.5], [0.3, 0.1, 0.5]], max_velocity: 1.0, from_velocity: [0.2, 0, 0, 0, 0.3, 0], from_acceleration: [0, 0.5, 0, 0.4, 0, 0]}
)";

const char* kSamplesScenario = R"(
name: samples-test
duration: 3.0
controller: {scheme: hdrac, variant: dddlsm, task: position, damping: rho2}
initial: {position: [-0.1, 0.2, 0.8], arm: right, elbow: up}
trajectory: {kind: samples, file: path-through-hole-samples.csv}
)";

// samples with the orientation columns, inline, in the pose task: the axis of omega turns between the rows
const char* kOrientedSamplesScenario = R"(
name: oriented-samples-test
duration: 3.0
controller: {scheme: hdrac, variant: dddlsm, task: pose, damping: rho2}
initial: {position: [-0.1, 0.2, 0.8], arm: right, elbow: up}
trajectory:
  kind: samples
  samples:
    - [0.0, 0.2, 0.1, 0.5, 0, 0, 0, 0, 0, 0, 1, 0, 0, 0, 0, 0, 0.5, 0, 0, 0]
    - [0.5, 0.2, 0.1, 0.5, 0, 0, 0, 0, 0, 0, 0.98, 0, 0.198997487421324, 0, 0.3, 0.4, 0.2, 0.1, 0, 0]
    - [1.0, 0.2, 0.1, 0.5, 0, 0, 0, 0, 0, 0, 0.9, 0.3, 0.3, 0.1, 0, 0, 0, 0, 0, 0]
)";

Scenario scenario(const char* text) {
  return parse_scenario(text, std::string(HDRAC_SOURCE_DIR_FOR_TESTS) + "/scenarios/test.yaml");
}

// States of a made-up motion about the start joints (the node does not care where they come from).
std::vector<hdrac::joint_state_t> states(const Scenario& sc, int count, int64_t utime0) {
  const robot::Model m = robot::Model::load(sc.robot_path);
  const robot::Vec6 q0 = initial_joints(m, sc);
  std::vector<hdrac::joint_state_t> out(static_cast<size_t>(count));
  for (int k = 0; k < count; ++k) {
    hdrac::joint_state_t& st = out[size_t(k)];
    common::prepare(st, 6);
    st.utime = utime0 + int64_t(k) * 3000;
    st.seq = k;
    st.position.resize(6);
    st.velocity.resize(6);
    st.torque_applied.assign(6, 0.0);
    for (int i = 0; i < 6; ++i) {
      st.position[size_t(i)] = q0[i] + 0.05 * std::sin(0.01 * k * (i + 1));
      st.velocity[size_t(i)] = 0.05 * 0.01 * (i + 1) / 0.003 * std::cos(0.01 * k * (i + 1));
    }
  }
  return out;
}

// A node with its command and status, prepared for the robot's joints.
struct Ticker {
  explicit Ticker(const Scenario& sc) : node(sc) {
    common::prepare(cmd, 6);
    common::prepare(status, 6);
  }
  void tick(const hdrac::joint_state_t& st) { node.tick(st, cmd, status); }
  controller::ControllerNode node;
  hdrac::joint_torque_t cmd;
  hdrac::controller_status_t status;
};

}  // namespace

START_TEST(t_node_tracks_line) {
  const Scenario sc = scenario(kLineScenario);
  const auto sts = states(sc, 800, 5'000'000);
  controller::ControllerNode node(sc);
  hdrac::joint_torque_t cmd;
  common::prepare(cmd, 6);
  hdrac::controller_status_t status;
  common::prepare(status, 6);
  node.tick(sts[0], cmd, status);
  ck_assert(node.take_config_changed());
  // the origin and the start point are captured from the first state and logged
  const Scenario logged = parse_scenario(node.config_json(), "HDRAC_CONFIG");
  const TrajectoryConfig& tr = logged.trajectory;
  ck_assert(tr.kind == TrajectoryKind::Line && tr.has_origin && tr.has_from);
  ck_assert_int_eq(tr.origin_utime, 5'000'000);
  for (int i = 0; i < 3; ++i) ck_assert(same_bits(tr.from[i], status.wrist_center[i]));
  ck_assert(to_json(logged) == node.config_json());  // the logged text reads back as itself
  // a node rebuilt from the logged configuration (a replay joining after the first state) computes the same
  controller::ControllerNode replayed(logged);
  hdrac::joint_torque_t cmd2;
  common::prepare(cmd2, 6);
  hdrac::controller_status_t status2;
  common::prepare(status2, 6);
  replayed.tick(sts[0], cmd2, status2);
  ck_assert(!replayed.take_config_changed());
  // a step target to the same end point, for contrast
  Scenario step_sc = sc;
  step_sc.trajectory = TrajectoryConfig();
  controller::ControllerNode step(step_sc);
  hdrac::controller_status_t status3;
  common::prepare(status3, 6);
  step.tick(sts[0], cmd2, status3);
  int differ = 0;
  double worst = 0;
  for (size_t k = 1; k < sts.size(); ++k) {
    node.tick(sts[k], cmd, status);
    replayed.tick(sts[k], cmd2, status2);
    for (int i = 0; i < 6; ++i) ck_assert(same_bits(cmd.torque[size_t(i)], cmd2.torque[size_t(i)]));
    const double t = double(sts[k].utime - 5'000'000) * 1e-6;
    const Setpoint s = at(tr, t);
    for (int i = 0; i < 3; ++i) {
      ck_assert(same_bits(status.desired_position[i], s.p[i]));
      ck_assert(same_bits(status.desired_velocity[i], s.v[i]));
      ck_assert(same_bits(status.target_position[i], s.p[i]));
    }
    const Vector3d wc(status.wrist_center[0], status.wrist_center[1], status.wrist_center[2]);
    worst = std::max(worst, std::abs(status.position_error - (s.p - wc).norm()));
    hdrac::joint_torque_t c3;
    common::prepare(c3, 6);
    step.tick(sts[k], c3, status3);
    if (k > 10 && t < 2.0 && c3.torque[0] != cmd.torque[0]) ++differ;
    if (t > 2.0) ck_assert(status.desired_velocity[0] == 0.0 && status.desired_position[0] == 0.15);
  }
  ck_assert_msg(worst < 1e-15, "position_error is the tracking error |x_d - x|: off by %.3g", worst);
  // the step target's status: the target, at rest
  for (int i = 0; i < 3; ++i) {
    ck_assert(status3.desired_position[i] == status3.target_position[i]);
    ck_assert(status3.desired_velocity[i] == 0.0);
  }
  ck_assert_int_ge(differ, 600);  // the motion changes the command while it runs
  // without orientations the desired orientation is the target's, at rest
  for (int i = 0; i < 4; ++i) ck_assert(status.desired_orientation[i] == status.target_orientation[i]);
  for (int i = 0; i < 3; ++i) ck_assert(status.desired_angular_velocity[i] == 0.0);
}
END_TEST

START_TEST(t_node_tracks_orientation) {
  // Waypoints with orientations in the pose task: the start orientation is the tool's at the first state,
  // logged; the status carries R_d(t) and omega_d(t) of the motion; a node rebuilt from the logged
  // configuration computes the same bits; R_d differs from the held target while it turns.
  const Scenario sc = scenario(kOrientedScenario);
  const auto sts = states(sc, 700, 2'000'000);
  Ticker live(sc);
  live.tick(sts[0]);
  ck_assert(live.node.take_config_changed());
  const Scenario logged = parse_scenario(live.node.config_json(), "HDRAC_CONFIG");
  const TrajectoryConfig& tr = logged.trajectory;
  ck_assert(tr.oriented() && tr.has_from_orientation);
  ck_assert(to_json(logged) == live.node.config_json());
  ck_assert(angle_between(tr.from_orientation, Eigen::Map<const Vector4d>(live.status.ee_orientation)) < 1e-12);
  control::Motion m;
  ck_assert(m.prepare(tr).empty());
  Ticker replayed(logged);
  replayed.tick(sts[0]);
  ck_assert(!replayed.node.take_config_changed());
  double turned_max = 0;
  for (size_t k = 1; k < sts.size(); ++k) {
    live.tick(sts[k]);
    replayed.tick(sts[k]);
    for (int i = 0; i < 6; ++i) ck_assert(same_bits(live.cmd.torque[size_t(i)], replayed.cmd.torque[size_t(i)]));
    Setpoint sp;
    m.evaluate(double(sts[k].utime - 2'000'000) * 1e-6, sp);
    const Vector4d q_d = sp.q / sp.q.norm();  // (the core normalises the orientation it is given)
    for (int i = 0; i < 4; ++i) ck_assert(same_bits(live.status.desired_orientation[i], q_d[i]));
    for (int i = 0; i < 3; ++i) ck_assert(same_bits(live.status.desired_angular_velocity[i], sp.w[i]));
    turned_max = std::max(turned_max, angle_between(sp.q, tr.from_orientation));
  }
  std::printf("node: R_d turned up to %.4f rad from the start\n", turned_max);
  ck_assert(std::abs(turned_max - M_PI / 3) < 1e-9);
  // a run-time trajectory after it starts from where R_d is (and the step target holds that orientation)
  std::string why;
  ck_assert(live.node.set_trajectory("{kind: line, to: [0.2, 0.1, 0.5], duration: 1}", why));
  const Scenario after = parse_scenario(live.node.config_json(), "HDRAC_CONFIG");
  Setpoint last;
  m.evaluate(double(sts.back().utime - 2'000'000) * 1e-6, last);
  ck_assert(angle_between(after.target.orientation, last.q) < 1e-15);
  ck_assert(live.node.set_trajectory("{kind: waypoints, points: [[0.2, 0.1, 0.5, 1, 0, 0, 0]]}", why));
  const TrajectoryConfig again = parse_scenario(live.node.config_json(), "HDRAC_CONFIG").trajectory;
  ck_assert(again.has_from_orientation && angle_between(again.from_orientation, last.q) < 1e-15);
}
END_TEST

START_TEST(t_node_target_replaces_motion) {
  const Scenario sc = scenario(kCircleScenario);
  const auto sts = states(sc, 300, 0);
  controller::ControllerNode node(sc);
  hdrac::joint_torque_t cmd;
  common::prepare(cmd, 6);
  hdrac::controller_status_t status;
  common::prepare(status, 6);
  for (int k = 0; k < 200; ++k) node.tick(sts[size_t(k)], cmd, status);
  ck_assert(std::abs(status.desired_velocity[0]) + std::abs(status.desired_velocity[1]) > 0.1);
  node.take_config_changed();
  hdrac::cartesian_target_t t{};
  t.position[0] = 0.3, t.position[1] = 0.2, t.position[2] = 0.5;
  t.orientation[0] = 1;
  node.set_target(t);
  ck_assert(node.take_config_changed());
  ck_assert(parse_scenario(node.config_json(), "HDRAC_CONFIG").trajectory.kind == TrajectoryKind::None);
  node.tick(sts[200], cmd, status);
  ck_assert(status.desired_position[0] == 0.3 && status.desired_position[2] == 0.5);
  ck_assert(status.desired_velocity[0] == 0 && status.desired_velocity[1] == 0 && status.desired_velocity[2] == 0);
}
END_TEST

START_TEST(t_node_runtime_trajectory) {
  // HDRAC_TRAJECTORY's block replaces a step target from the current set-point, at the last state's time;
  // a node rebuilt from the configuration logged then computes the same commands; a bad block (one the
  // parser refuses, or one Ruckig cannot time) changes nothing.
  Scenario sc = scenario(kLineScenario);
  sc.trajectory = TrajectoryConfig();
  sc.target.has_position = true;
  sc.target.position = Vector3d(0.15, -0.15, 0.6);
  const auto sts = states(sc, 600, 0);
  controller::ControllerNode node(sc);
  hdrac::joint_torque_t cmd, cmd2;
  common::prepare(cmd, 6);
  common::prepare(cmd2, 6);
  hdrac::controller_status_t status;
  common::prepare(status, 6);
  for (int k = 0; k < 100; ++k) node.tick(sts[size_t(k)], cmd, status);
  node.take_config_changed();
  std::string why;
  ck_assert(!node.set_trajectory("{kind: waypoints, points: [[0.3, 0.1]]}", why));
  ck_assert_msg(why.find("trajectory.points") != std::string::npos, "%s", why.c_str());
  ck_assert(!node.set_trajectory("{kind: none}", why));
  ck_assert(!node.set_trajectory("{kind: waypoints, points: [[500, 0, 0]]}", why));
  ck_assert_msg(why.find("100 m") != std::string::npos, "%s", why.c_str());
  // a block Ruckig cannot time (a segment of days, beyond its longest trajectory) is refused as it arrives
  ck_assert(!node.set_trajectory("{kind: waypoints, points: [[0.3, 0.1, 0.5]], max_velocity: 1e-6}", why));
  ck_assert_msg(why.find("Ruckig cannot time") != std::string::npos, "%s", why.c_str());
  ck_assert(!node.take_config_changed());
  ck_assert(node.set_trajectory("{\"kind\": \"waypoints\", \"points\": [[0.3, 0.1, 0.5]], \"max_velocity\": 1.0}", why));
  ck_assert(node.take_config_changed());
  const Scenario logged = parse_scenario(node.config_json(), "HDRAC_CONFIG");
  ck_assert(logged.trajectory.kind == TrajectoryKind::Waypoints && logged.trajectory.has_from);
  ck_assert(logged.trajectory.from == Vector3d(0.15, -0.15, 0.6));
  ck_assert_int_eq(logged.trajectory.origin_utime, sts[99].utime);
  controller::ControllerNode replayed(logged);
  hdrac::controller_status_t status2;
  common::prepare(status2, 6);
  double prev[3] = {0.15, -0.15, 0.6}, worst_step = 0;
  for (size_t k = 100; k < sts.size(); ++k) {
    node.tick(sts[k], cmd, status);
    replayed.tick(sts[k], cmd2, status2);
    for (int i = 0; i < 6; ++i) ck_assert(same_bits(cmd.torque[size_t(i)], cmd2.torque[size_t(i)]));
    double d2 = 0;
    for (int i = 0; i < 3; ++i) d2 += (status.desired_position[i] - prev[i]) * (status.desired_position[i] - prev[i]);
    worst_step = std::max(worst_step, std::sqrt(d2));
    for (int i = 0; i < 3; ++i) prev[i] = status.desired_position[i];
  }
  // at most sqrt(3) x 1 m/s x 3 ms per tick on the way, and it got there
  ck_assert_msg(worst_step <= std::sqrt(3.0) * 0.003 + 1e-12 && worst_step > 1e-4, "largest step %.4g m", worst_step);
  ck_assert(prev[0] == 0.3 && prev[1] == 0.1 && prev[2] == 0.5);
}
END_TEST

START_TEST(t_node_no_allocation) {
  // A tick with a trajectory (evaluation, the core's law with the feed-forward, the status) allocates
  // nothing, for each kind (waypoints in the pose task, with and without orientations, and started mid-turn;
  // samples from the committed file, and with orientations); the first tick (which captures and renders the
  // configuration, and times the waypoints) is outside.
  long steps = 0, during = 0;
  for (const char* text : {kLineScenario, kCircleScenario, kWaypointScenario, kSamplesScenario, kOrientedScenario,
                           kOrientedSamplesScenario, kOrientedMovingScenario}) {
    const Scenario sc = scenario(text);
    ck_assert(text != kOrientedSamplesScenario || (sc.trajectory.oriented() && sc.trajectory.samples->rows == 3));
    const auto sts = states(sc, 400, 0);
    Ticker t(sc);
    t.tick(sts[0]);
    Eigen::internal::set_is_malloc_allowed(false);
    const long before = hdrac_alloc_count();
    hdrac_alloc_counting(1);
    for (size_t k = 1; k < sts.size(); ++k) {
      t.node.tick(sts[k], t.cmd);
      t.node.fill_status(t.status);
      ++steps;
    }
    hdrac_alloc_counting(0);
    Eigen::internal::set_is_malloc_allowed(true);
    during += hdrac_alloc_count() - before;
  }
  ck_assert_int_eq(steps, 7 * 399);
  ck_assert_msg(during == 0, "%ld allocations in %ld ticks", during, steps);
  // the counter counts
  const long before = hdrac_alloc_count();
  hdrac_alloc_counting(1);
  std::string* s = new std::string(100, 'x');
  hdrac_alloc_counting(0);
  delete s;
  ck_assert_int_ge(hdrac_alloc_count() - before, 1);
}
END_TEST

START_TEST(t_node_segment) {
  // The status's segment: -1 for the step target, 0 on a line, the waypoint moved to, the samples' row passed.
  struct Case { const char* text; bool step; };
  for (const Case c : {Case{kLineScenario, true}, Case{kLineScenario, false}, Case{kWaypointScenario, false},
                       Case{kSamplesScenario, false}}) {
    Scenario sc = scenario(c.text);
    if (c.step) sc.trajectory = TrajectoryConfig();
    const auto sts = states(sc, 800, 1'000'000);
    controller::ControllerNode node(sc);
    hdrac::joint_torque_t cmd;
    common::prepare(cmd, 6);
    hdrac::controller_status_t status;
    common::prepare(status, 6);
    node.tick(sts[0], cmd, status);
    control::Motion m;
    m.prepare(parse_scenario(node.config_json(), "HDRAC_CONFIG").trajectory);
    int seen_max = -2, changes = 0, last = status.segment;
    for (size_t k = 0; k < sts.size(); ++k) {
      node.tick(sts[k], cmd, status);
      const double t = double(sts[k].utime - 1'000'000) * 1e-6;
      int want = -1;
      if (!c.step && sc.trajectory.kind == TrajectoryKind::Line) want = 0;
      if (sc.trajectory.kind == TrajectoryKind::Waypoints) want = t >= m.reached(0) ? 1 : 0;
      if (sc.trajectory.kind == TrajectoryKind::Samples) {  // the rows every 0.1 s: the last with t_k <= t
        want = 0;
        while (want < 20 && sc.trajectory.samples->t[size_t(want) + 1] <= t) ++want;
      }
      ck_assert_msg(status.segment == want, "%s: at %.3f s segment %d, not %d", sc.name.c_str(), t, status.segment, want);
      seen_max = std::max(seen_max, int(status.segment));
      changes += status.segment != last;
      last = status.segment;
    }
    std::printf("segment: %s%s: up to %d, %d changes\n", sc.name.c_str(), c.step ? " (step)" : "", seen_max, changes);
    if (sc.trajectory.kind == TrajectoryKind::Waypoints) ck_assert(seen_max == 1 && changes == 1);
    if (sc.trajectory.kind == TrajectoryKind::Samples) ck_assert(seen_max == 20 && changes == 20);
  }
  // a step target replaces the motion: -1 from the next tick
  const Scenario sc = scenario(kWaypointScenario);
  const auto sts = states(sc, 3, 0);
  controller::ControllerNode node(sc);
  hdrac::joint_torque_t cmd;
  common::prepare(cmd, 6);
  hdrac::controller_status_t status;
  common::prepare(status, 6);
  node.tick(sts[0], cmd, status);
  ck_assert_int_eq(status.segment, 0);
  hdrac::cartesian_target_t tg{};
  tg.position[0] = 0.15, tg.position[1] = -0.15, tg.position[2] = 0.6;
  tg.orientation[0] = 1;
  node.set_target(tg);
  node.tick(sts[1], cmd, status);
  ck_assert_int_eq(status.segment, -1);
}
END_TEST

START_TEST(t_config_errors) {
  const std::string base = "initial: {position: [-0.1, 0.2, 0.8]}\n";
  const struct { const char* text; const char* says; } bad[] = {
      {"trajectory: {to: [0, 0, 1]}", "trajectory.kind"},
      {"trajectory: {kind: spiral}", "trajectory.kind"},
      {"trajectory: {kind: line, duration: 2}", "trajectory.to"},
      {"trajectory: {kind: line, to: [0, 0, 1], duration: 0}", "trajectory.duration"},
      {"trajectory: {kind: circle, radius: 0.1}", "trajectory.center"},
      {"trajectory: {kind: circle, center: [0, 0, 1], normal: [0, 0, 0]}", "trajectory.normal"},
      {"trajectory: {kind: circle, center: [0, 0, 1], period: -1}", "trajectory.period"},
      {"trajectory: {kind: line, to: [0, 0, 1], radius: 0.1}", "trajectory.radius"},
      {"trajectory: {kind: waypoints}", "trajectory.points"},
      {"trajectory: {kind: waypoints, points: [[0, 0]]}", "trajectory.points"},
      {"trajectory: {kind: waypoints, points: [[0, 0, 1]], max_jerk: 0}", "trajectory.max_jerk"},
      {"trajectory: {kind: waypoints, points: [[0, 0, 1]], dwell: -1}", "trajectory.dwell"},
      {"trajectory: {kind: waypoints, points: [[0, 0, 1, 1, 0, 0]]}", "trajectory.points"},
      {"trajectory: {kind: waypoints, points: [[0, 0, 1], [0, 0, 1, 0.5, 0, 0, 0]]}", "point 2: its orientation is not a unit quaternion"},
      {"trajectory: {kind: waypoints, points: [[0, 0, 1, 1, 0, .nan, 0]]}", "trajectory.points"},
      {"trajectory: {kind: waypoints, points: [[0, 0, 1]], max_angular_velocity: 0}", "trajectory.max_angular_velocity"},
      {"trajectory: {kind: waypoints, points: [[0, 0, 1]], max_angular_jerk: -1}", "trajectory.max_angular_jerk"},
      {"trajectory: {kind: waypoints, points: [[0, 0, 1]], from_orientation: [1, 1, 0, 0]}", "trajectory.from_orientation"},
      {"trajectory: {kind: circle, center: [0, 0, 1], from_velocity: [0.1, 0, 0, 0, 0, 0]}", "trajectory.from_velocity"},
      {"trajectory: {kind: line, to: [0, 0, 1], start: 1, from_velocity: [0.1, 0, 0, 0, 0, 0]}", "needs start 0"},
      {"trajectory: {kind: line, to: [0, 0, 1], from_velocity: [0.1, 0, 0]}", "trajectory.from_velocity"},
      {"trajectory: {kind: line, to: [0, 0, 1], from_acceleration: [0, 0, 0, 0, 0, 1e6]}", "trajectory.from_acceleration"},
  };
  for (const auto& b : bad) {
    bool threw = false;
    try {
      parse_scenario(base + b.text, "bad.yaml");
    } catch (const ConfigError& e) {
      threw = true;
      ck_assert_msg(std::strstr(e.what(), b.says) != nullptr, "'%s': the error '%s' does not name %s", b.text,
                    e.what(), b.says);
    }
    ck_assert_msg(threw, "'%s' was accepted", b.text);
  }
  // every kind's configuration reads back as itself
  for (const char* text : {kLineScenario, kCircleScenario, kWaypointScenario, kSamplesScenario, kOrientedScenario}) {
    const std::string j = to_json(scenario(text));
    ck_assert(j.find("\"trajectory\"") != std::string::npos);
    const std::string again = to_json(parse_scenario(j, "HDRAC_CONFIG"));
    ck_assert_str_eq(again.c_str(), j.c_str());
  }
  // no trajectory: the configuration's JSON has no trajectory key (the step target as before)
  ck_assert(to_json(parse_scenario(base, "ok.yaml")).find("trajectory") == std::string::npos);
}
END_TEST

START_TEST(t_node_sample_interval) {
  // The node's sampling interval (controller.sample_interval: measured) is the plant's periods (seq) since the
  // state its last tick answered, at most watchdog_periods (3), times the period: the command is the core's with that
  // interval, to the bit. The first state, and every state one period after the last, take the period; with
  // sample_interval: period every tick does. A node rebuilt from the republished configuration (the replay,
  // after a target) that follows the first computes the same; one that does not differs at the first gap.
  // DRRAC, whose rho_r = 1/dt acts everywhere (HDRAC's only near a singularity).
  Scenario sc = scenario(kLineScenario);
  sc.controller.scheme = Scheme::DRRAC;
  sc.trajectory = TrajectoryConfig();
  sc.target.has_position = true;
  sc.target.position = Eigen::Vector3d(0.15, -0.15, 0.6);
  Scenario fixed_sc = sc;
  fixed_sc.controller.measured_interval = false;
  ck_assert(sc.controller.measured_interval && sc.controller.watchdog_periods == 3);  // the defaults
  const auto all = states(sc, 40, 2'000'000);
  const size_t pick[] = {0, 1, 2, 5, 6, 11, 13, 14, 17};
  const double expect[] = {0, 0, 0, 3, 0, 3, 2, 0, 3};  // periods (0: the period itself)
  Ticker a(sc), p(fixed_sc);
  std::unique_ptr<Ticker> follower, loner;
  const robot::Model m = robot::Model::load(sc.robot_path);
  for (size_t i = 0; i < sizeof(pick) / sizeof(pick[0]); ++i) {
    const hdrac::joint_state_t& st = all[pick[i]];
    a.tick(st);
    p.tick(st);
    const Scenario logged = parse_scenario(a.node.config_json(), "HDRAC_CONFIG");
    ck_assert(logged.controller.measured_interval);
    // the core's command for this state with the expected interval, and with the period
    const control::Controller core(m, logged.controller);
    control::Input in;
    for (int j = 0; j < 6; ++j) {
      in.q[j] = st.position[size_t(j)];
      in.qd[j] = st.velocity[size_t(j)];
    }
    in.target_position = logged.target.position;
    in.target_orientation = logged.target.orientation;
    in.use_orientation = logged.target.use_orientation;
    in.hold_q456 = logged.controller.hold_q456;
    control::Output with, without;
    in.sample_interval = expect[i] * sc.controller.period;
    core.step(in, with);
    in.sample_interval = 0;
    core.step(in, without);
    for (int j = 0; j < 6; ++j) {
      ck_assert_msg(same_bits(a.cmd.torque[size_t(j)], with.tau[j]), "state %zu joint %d", pick[i], j);
      ck_assert(same_bits(p.cmd.torque[size_t(j)], without.tau[j]));
    }
    if (expect[i] > 0) ck_assert(a.cmd.torque[0] != p.cmd.torque[0]);
    if (i == 2) {  // rebuilt from the logged configuration after the third state
      follower = std::make_unique<Ticker>(logged);
      follower->node.follow(a.node);
      loner = std::make_unique<Ticker>(logged);
    } else if (i > 2) {
      follower->tick(st);
      loner->tick(st);
      for (int j = 0; j < 6; ++j) ck_assert(same_bits(follower->cmd.torque[size_t(j)], a.cmd.torque[size_t(j)]));
      if (i == 3) ck_assert(loner->cmd.torque[0] != a.cmd.torque[0]);
    }
  }
}
END_TEST

namespace {

// The set-point of the configuration a node logged, at the utime of a state.
Setpoint setpoint_of(const Scenario& logged, int64_t utime) {
  control::Motion m;
  ck_assert(m.prepare(logged.trajectory).empty());
  Setpoint sp;
  m.evaluate(double(utime - logged.trajectory.origin_utime) * 1e-6, sp);
  return sp;
}

Vector3d vec(const double* x) { return Vector3d(x[0], x[1], x[2]); }

}  // namespace

START_TEST(t_node_continuous_replacement) {
  // A block that replaces a motion mid-way starts from the set-point's velocity and acceleration, linear and
  // angular (logged as from_velocity, from_acceleration): at the switch the new motion's x_d, v_d, a_d, R_d,
  // omega_d and omega_d' are the old one's at the last tick (to 1e-9), the first tick after it changes v_d and
  // omega_d by no more than a_d dt and the jerk limit allow, and a node rebuilt from the logged configuration
  // computes the same commands. With from_rest: true the replacement starts at rest, as before the rates
  // existed: the configuration carries no rates and v_d steps to 0.
  const double dt = 0.003;
  struct Case {
    const char* scenario;
    const char* block;
    bool oriented;
  } cases[] = {
      {kLineScenario, "{kind: waypoints, points: [[0.3, 0.1, 0.5]], max_velocity: 1.0}", false},
      {kLineScenario, "{kind: line, to: [0.3, 0.1, 0.5], duration: 1.5}", false},
      // mid-way through the 60 degree turn about z, a turn about x to another point
      {kOrientedScenario, "{kind: waypoints, points: [[0.2, 0.1, 0.5, 0.9238795325112867, 0.3826834323650898, 0, 0]]}", true},
  };
  for (const Case& c : cases) {
    const Scenario sc = scenario(c.scenario);
    const auto sts = states(sc, 500, 1'000'000);
    Ticker live(sc), rest(sc);
    const int switch_at = c.oriented ? 120 : 300;  // mid-way: 0.36 s into the turn, 0.9 s into the line
    for (int k = 0; k < switch_at; ++k) {
      live.tick(sts[size_t(k)]);
      rest.tick(sts[size_t(k)]);
    }
    const Scenario before = parse_scenario(live.node.config_json(), "HDRAC_CONFIG");
    const Setpoint old_sp = setpoint_of(before, sts[size_t(switch_at - 1)].utime);
    ck_assert_msg(old_sp.v.norm() > 0.05, "the old motion moves at the switch (%.3g m/s)", old_sp.v.norm());
    if (c.oriented) ck_assert_msg(old_sp.w.norm() > 0.1, "the old motion turns at the switch (%.3g rad/s)", old_sp.w.norm());
    std::string why;
    ck_assert_msg(live.node.set_trajectory(c.block, why), "%s", why.c_str());
    const std::string at_rest = std::string(c.block).insert(std::string(c.block).size() - 1, ", from_rest: true");
    ck_assert_msg(rest.node.set_trajectory(at_rest, why), "%s", why.c_str());
    const Scenario logged = parse_scenario(live.node.config_json(), "HDRAC_CONFIG");
    ck_assert(to_json(logged) == live.node.config_json());
    const TrajectoryConfig& tr = logged.trajectory;
    ck_assert(tr.has_from_rates && tr.oriented() == c.oriented);
    for (int i = 0; i < 3; ++i) {
      ck_assert(same_bits(tr.from_velocity[i], live.status.desired_velocity[i]));
      ck_assert(same_bits(tr.from_velocity[3 + i], c.oriented ? live.status.desired_angular_velocity[i] : 0.0));
    }
    // at the switch
    const Setpoint s0 = setpoint_of(logged, sts[size_t(switch_at - 1)].utime);
    const double dp = (s0.p - old_sp.p).norm(), dv = (s0.v - old_sp.v).norm(), da = (s0.a - old_sp.a).norm();
    const double dq = c.oriented ? angle_between(s0.q, old_sp.q) : 0, dw = (s0.w - old_sp.w).norm(),
                 ddw = (s0.dw - old_sp.dw).norm();
    std::printf("%s: at the switch x_d %.2g m, v_d %.2g m/s, a_d %.2g m/s^2, R_d %.2g rad, omega_d %.2g rad/s, "
                "omega_d' %.2g rad/s^2 from the old motion's\n", c.block, dp, dv, da, dq, dw, ddw);
    ck_assert(dp < 1e-12 && dv < 1e-9 && da < 1e-9 && dq < 1e-9 && dw < 1e-9 && ddw < 1e-9);
    // the new motion's omega_d is the rate of its R_d, omega_d' that of omega_d, over its first second
    if (c.oriented) {
      control::Motion m;
      ck_assert(m.prepare(tr).empty());
      const RotationCheck rc = check_rotation([&](double t) { Setpoint sp; m.evaluate(t, sp); return sp; }, 0.0005, 1.0);
      std::printf("  omega_d vs the rate of R_d %.2g rad/s, omega_d' vs that of omega_d %.2g rad/s^2, R_d jumps %.2g rad\n",
                  rc.rate, rc.accel, rc.jump);
      ck_assert(rc.rate < 1e-6 && rc.accel < 1e-5 && rc.jump < 1e-8);
      Setpoint end;
      m.evaluate(m.end_time() + 0.1, end);
      ck_assert(angle_between(end.q, tr.point_orientation[0]) < 1e-9 && end.w.norm() == 0);
    }
    // the first tick after it, live, rebuilt from the log, and from rest
    Ticker replayed(logged);
    replayed.node.follow(live.node);
    const Vector3d v_last = vec(live.status.desired_velocity), w_last = vec(live.status.desired_angular_velocity);
    double worst_v = 0, worst_w = 0;
    Vector3d v_prev = v_last, w_prev = w_last;
    for (int k = switch_at; k < switch_at + 100; ++k) {
      live.tick(sts[size_t(k)]);
      replayed.tick(sts[size_t(k)]);
      for (int i = 0; i < 6; ++i) ck_assert(same_bits(live.cmd.torque[size_t(i)], replayed.cmd.torque[size_t(i)]));
      worst_v = std::max(worst_v, (vec(live.status.desired_velocity) - v_prev).norm());
      worst_w = std::max(worst_w, (vec(live.status.desired_angular_velocity) - w_prev).norm());
      v_prev = vec(live.status.desired_velocity);
      w_prev = vec(live.status.desired_angular_velocity);
      if (k == switch_at) rest.tick(sts[size_t(k)]);
    }
    // a tick changes v_d by at most (|a_d| + jerk dt) dt per axis
    const double bound_v = std::sqrt(3.0) * (tr.max_acceleration + 1e-9) * dt,
                 bound_w = std::sqrt(3.0) * (tr.max_angular_acceleration + 1e-9) * dt;
    const double rest_step = (vec(rest.status.desired_velocity) - v_last).norm();
    std::printf("  largest change between ticks: v_d %.3g m/s (bound %.3g), omega_d %.3g rad/s (bound %.3g); from "
                "rest v_d steps %.3g m/s\n", worst_v, bound_v, worst_w, bound_w, rest_step);
    ck_assert(worst_v <= bound_v && worst_w <= bound_w);
    ck_assert(rest_step > 0.8 * v_last.norm());
    const Scenario rest_logged = parse_scenario(rest.node.config_json(), "HDRAC_CONFIG");
    ck_assert(!rest_logged.trajectory.has_from_rates && rest_logged.trajectory.from_rest);
    ck_assert(rest.node.config_json().find("from_velocity") == std::string::npos);
  }
}
END_TEST

START_TEST(t_rates_at_rest) {
  // A start whose rates are all zero is the start at rest, bit for bit, for waypoints with and without
  // orientations and for a line; so is a replacement of a motion at rest (nothing logged).
  for (const char* text : {kWaypointScenario, kOrientedScenario, kLineScenario}) {
    Scenario sc = scenario(text);
    TrajectoryConfig& tr = sc.trajectory;
    tr.has_from = tr.has_from_orientation = true;
    tr.from = Vector3d(-0.1, 0.2, 0.8);
    tr.from_orientation = Vector4d(0, 1, 0, 0);
    TrajectoryConfig zero = tr;
    zero.has_from_rates = true;
    control::Motion a, b;
    ck_assert(a.prepare(tr).empty() && b.prepare(zero).empty());
    ck_assert(!zero.starts_moving() && zero.oriented() == tr.oriented());
    ck_assert(same_bits(a.end_time(), b.end_time()));
    for (double t = 0; t < a.end_time() + 0.1; t += 0.0071) {
      Setpoint x, y;
      a.evaluate(t, x);
      b.evaluate(t, y);
      for (int i = 0; i < 3; ++i)
        ck_assert(same_bits(x.p[i], y.p[i]) && same_bits(x.v[i], y.v[i]) && same_bits(x.a[i], y.a[i]) &&
                  same_bits(x.w[i], y.w[i]));
      for (int i = 0; i < 4; ++i) ck_assert(same_bits(x.q[i], y.q[i]));
    }
  }
  Scenario sc = scenario(kLineScenario);
  sc.trajectory = TrajectoryConfig();
  const auto sts = states(sc, 5, 0);
  Ticker t(sc);
  for (const auto& st : sts) t.tick(st);
  std::string why;
  ck_assert(t.node.set_trajectory("{kind: waypoints, points: [[0.3, 0.1, 0.5]]}", why));
  ck_assert(t.node.config_json().find("from_velocity") == std::string::npos);
  ck_assert(!parse_scenario(t.node.config_json(), "HDRAC_CONFIG").trajectory.has_from_rates);
}
END_TEST

START_TEST(t_norm_limits) {
  // A turn replanned from a moving start (waypoints, from_velocity, from_acceleration): with norm_limits (set
  // by the node on every such block) |omega_d| and |omega_d'| stay within max_angular_velocity and
  // max_angular_acceleration over a 0.1 ms sampling, for a start omega_d along the turn's axis, against it,
  // across it and along diagonals; without it (a log from before the key) each rotation-vector component
  // has the whole limit, the meaning those logs had, and |omega_d'| reaches sqrt(3) times its limit on the
  // diagonals (|omega_d| 1.5 % over its limit here). The linear
  // limits are per axis by definition (replanned or not): each component of v_d stays within max_velocity.
  const Vector4d q0(1, 0, 0, 0), q1 = turned(Vector3d::UnitZ(), 1.0, q0);
  const double w0 = 2.4, dw0 = 10.0;
  const Vector3d dirs[] = {Vector3d::UnitZ(), -Vector3d::UnitZ(), Vector3d::UnitX(), Vector3d(1, 1, 1).normalized(),
                           Vector3d(1, -1, 1).normalized()};
  double old_worst = 0, old_worst_dw = 0, prepare_s[2] = {};  // (the slowest prepare, printed, not judged)
  for (const Vector3d& d : dirs) {
    for (const bool accelerating : {false, true}) {
      TrajectoryConfig tr;
      tr.kind = TrajectoryKind::Waypoints;
      tr.has_from = tr.has_from_orientation = tr.has_from_rates = true;
      tr.from = Vector3d(0.3, 0.1, 0.5);
      tr.from_orientation = q0;
      tr.num_points = 1;
      tr.points[0] = Vector3d(0.35, 0.12, 0.48);
      tr.point_oriented[0] = true;
      tr.point_orientation[0] = q1;
      tr.from_velocity << 0.1, 0, 0, w0 * d;
      if (accelerating) tr.from_acceleration.tail<3>() = dw0 * Vector3d(d.y(), d.z(), d.x());
      double peak[2][2] = {};
      for (const bool norm : {false, true}) {
        tr.norm_limits = norm;
        control::Motion m;
        const auto t0 = std::chrono::steady_clock::now();
        ck_assert(m.prepare(tr).empty());
        prepare_s[norm] = std::max(prepare_s[norm], std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
        for (double t = 0; t <= m.end_time() + 1e-3; t += 1e-4) {
          Setpoint sp;
          m.evaluate(t, sp);
          peak[norm][0] = std::max(peak[norm][0], sp.w.norm());
          peak[norm][1] = std::max(peak[norm][1], sp.dw.norm());
        }
        Setpoint end;
        m.evaluate(m.end_time() + 0.01, end);
        ck_assert(angle_between(end.q, q1) < 1e-9 && end.w.norm() == 0);
      }
      std::printf("start omega_d %.1f rad/s along (%.2f %.2f %.2f)%s: peak |omega_d| %.4f rad/s, |omega_d'| %.3f "
                  "rad/s^2 (per component: %.4f, %.3f)\n", w0, d.x(), d.y(), d.z(), accelerating ? ", accelerating" : "",
                  peak[1][0], peak[1][1], peak[0][0], peak[0][1]);
      ck_assert(peak[1][0] <= tr.max_angular_velocity * (1 + 1e-9));
      ck_assert(peak[1][1] <= tr.max_angular_acceleration * (1 + 1e-9));
      std::fflush(stdout);
      old_worst = std::max(old_worst, peak[0][0]);
      old_worst_dw = std::max(old_worst_dw, peak[0][1]);
    }
  }
  std::printf("slowest prepare: %.3f ms with norm_limits, %.3f ms without\n", prepare_s[1] * 1e3, prepare_s[0] * 1e3);
  ck_assert_msg(old_worst > 2.5 * 1.01 && old_worst_dw > 17.0 * 1.7, "the per-component limits exceed the norms (%.4f "
                "rad/s, %.3f rad/s^2)", old_worst, old_worst_dw);
  // the position: from a start velocity along a diagonal, per axis
  TrajectoryConfig tr;
  tr.kind = TrajectoryKind::Waypoints;
  tr.has_from = tr.has_from_rates = true;
  tr.from = Vector3d(0.3, 0.1, 0.5);
  tr.num_points = 1;
  tr.points[0] = Vector3d(0.6, 0.4, 0.8);
  tr.max_velocity = 1.0;
  tr.from_velocity.head<3>() = 0.95 * Vector3d(1, -1, 1);
  control::Motion m;
  ck_assert(m.prepare(tr).empty());
  double axis = 0, norm = 0;
  for (double t = 0; t <= m.end_time(); t += 1e-4) {
    Setpoint sp;
    m.evaluate(t, sp);
    axis = std::max(axis, sp.v.cwiseAbs().maxCoeff());
    norm = std::max(norm, sp.v.norm());
  }
  std::printf("position from 0.95 m/s per axis on a diagonal: peak |v_d| component %.4f m/s, norm %.4f m/s (max_velocity 1)\n",
              axis, norm);
  ck_assert(axis <= tr.max_velocity * (1 + 1e-9));
}
END_TEST

START_TEST(t_node_line_stops_turn) {
  // A line that replaces a turn mid-way brings omega_d to rest within the turn's limits while it runs: the
  // node logs the turn's omega_d, omega_d' and R_d with the line, so R_d and omega_d are continuous at the
  // switch, omega_d is the rate of R_d, and omega_d reaches 0; a node rebuilt from the logged configuration
  // computes the same commands.
  const double dt = 0.003;
  const Scenario sc = scenario(kOrientedScenario);
  const auto sts = states(sc, 500, 1'000'000);
  Ticker live(sc);
  const int switch_at = 120;
  for (int k = 0; k < switch_at; ++k) live.tick(sts[size_t(k)]);
  const Scenario before = parse_scenario(live.node.config_json(), "HDRAC_CONFIG");
  const Setpoint old_sp = setpoint_of(before, sts[size_t(switch_at - 1)].utime);
  ck_assert_msg(old_sp.w.norm() > 0.1, "the old motion turns at the switch (%.3g rad/s)", old_sp.w.norm());
  std::string why;
  ck_assert_msg(live.node.set_trajectory("{kind: line, to: [0.3, 0.1, 0.5], duration: 1.5}", why), "%s", why.c_str());
  const Scenario logged = parse_scenario(live.node.config_json(), "HDRAC_CONFIG");
  ck_assert(to_json(logged) == live.node.config_json());
  const TrajectoryConfig& tr = logged.trajectory;
  ck_assert(tr.kind == TrajectoryKind::Line && tr.oriented() && tr.has_from_orientation);
  const Setpoint s0 = setpoint_of(logged, sts[size_t(switch_at - 1)].utime);
  const double dq = angle_between(s0.q, old_sp.q), dw = (s0.w - old_sp.w).norm(), ddw = (s0.dw - old_sp.dw).norm(),
               dv = (s0.v - old_sp.v).norm();
  std::printf("line replacing a turn: at the switch R_d %.2g rad, omega_d %.2g rad/s, omega_d' %.2g rad/s^2, v_d %.2g "
              "m/s from the turn's (omega_d %.3f rad/s)\n", dq, dw, ddw, dv, old_sp.w.norm());
  ck_assert(dq < 1e-9 && dw < 1e-9 && ddw < 1e-9 && dv < 1e-9);
  control::Motion m;
  ck_assert(m.prepare(tr).empty());
  const RotationCheck rc = check_rotation([&](double t) { Setpoint sp; m.evaluate(t, sp); return sp; }, 0.0005, 1.0);
  std::printf("  omega_d vs the rate of R_d %.2g rad/s, omega_d' vs that of omega_d %.2g rad/s^2, R_d jumps %.2g rad, "
              "peak |omega_d| %.3f rad/s, |omega_d'| %.3f rad/s^2\n", rc.rate, rc.accel, rc.jump, rc.peak_w, rc.peak_dw);
  ck_assert(rc.rate < 1e-6 && rc.accel < 1e-5 && rc.jump < 1e-8);
  ck_assert(rc.peak_dw <= tr.max_angular_acceleration * (1 + 1e-9));
  ck_assert(rc.peak_w <= std::max(old_sp.w.norm(), tr.max_angular_velocity) * (1 + 1e-9));
  // on the node: every tick after the switch, live and rebuilt from the log
  Ticker replayed(logged);
  replayed.node.follow(live.node);
  Vector3d w_prev = vec(live.status.desired_angular_velocity);
  double worst_w = 0;
  int rested_at = -1;
  for (int k = switch_at; k < 500; ++k) {
    live.tick(sts[size_t(k)]);
    replayed.tick(sts[size_t(k)]);
    for (int i = 0; i < 6; ++i) ck_assert(same_bits(live.cmd.torque[size_t(i)], replayed.cmd.torque[size_t(i)]));
    const Vector3d w = vec(live.status.desired_angular_velocity);
    worst_w = std::max(worst_w, (w - w_prev).norm());
    w_prev = w;
    if (rested_at < 0 && w.norm() == 0.0) rested_at = k;
  }
  std::printf("  largest change of omega_d between ticks %.3g rad/s (bound %.3g); omega_d 0 from %.3f s after the switch\n",
              worst_w, tr.max_angular_acceleration * dt, (rested_at - switch_at + 1) * dt);
  ck_assert(worst_w <= tr.max_angular_acceleration * dt * (1 + 1e-9));
  ck_assert(rested_at > switch_at && w_prev.norm() == 0.0);
  Setpoint end;
  m.evaluate(m.end_time() + 0.1, end);
  ck_assert(end.w.norm() == 0 && end.dw.norm() == 0);
}
END_TEST

int main() {
  make_suite("trajectory", {t_line, t_circle, t_waypoints, t_waypoints_dwell, t_waypoints_orientation, t_samples,
                            t_samples_orientation, t_samples_tilted_axis, t_samples_file, t_config_errors, t_samples_errors, t_rates_at_rest, t_norm_limits});
  make_suite("trajectory_node", {t_node_tracks_line, t_node_tracks_orientation, t_node_target_replaces_motion,
                                 t_node_runtime_trajectory, t_node_no_allocation, t_node_segment, t_node_sample_interval,
                                 t_node_continuous_replacement, t_node_line_stops_turn});
  return hdrac_check_main();
}
