#include <hdrac/control/trajectory.hpp>

#include <ruckig/ruckig.hpp>

#include <algorithm>
#include <array>
#include <cmath>

namespace hdrac::control {
namespace {

// The minimum-jerk blend on tau in [0, 1]: s = 10 tau^3 - 15 tau^4 + 6 tau^5, its first and second
// derivatives in tau, and its integral from 0 (for the circle's phase, whose rate follows s).
struct Blend {
  double s, ds, dds, integral;
};
Blend blend(double tau) noexcept {
  const double t2 = tau * tau, t3 = t2 * tau;
  return {t3 * (10.0 - 15.0 * tau + 6.0 * t2), 30.0 * t2 * (1.0 - 2.0 * tau + t2), 60.0 * tau * (1.0 - 3.0 * tau + 2.0 * t2),
          t2 * t2 * (2.5 - 3.0 * tau + t2)};
}

// The quintic on s in [0, 1] with value, first and second derivative (in s) d0 = 0, v0, a0 at 0 and d, v1, a1
// at 1: its value, first and second derivative at s.
template <class V>
void quintic(const V& d, const V& v0, const V& v1, const V& a0, const V& a1, double s, V& x, V& dx, V& ddx) noexcept {
  const V c3 = 10.0 * d - 6.0 * v0 - 4.0 * v1 - 1.5 * a0 + 0.5 * a1;
  const V c4 = -15.0 * d + 8.0 * v0 + 7.0 * v1 + 1.5 * a0 - a1;
  const V c5 = 6.0 * d - 3.0 * v0 - 3.0 * v1 - 0.5 * a0 + 0.5 * a1;
  x = s * (v0 + s * (0.5 * a0 + s * (c3 + s * (c4 + s * c5))));
  dx = v0 + s * (a0 + s * (3.0 * c3 + s * (4.0 * c4 + s * 5.0 * c5)));
  ddx = a0 + s * (6.0 * c3 + s * (12.0 * c4 + s * 20.0 * c5));
}

void line(const TrajectoryConfig& tr, double t, Setpoint& out) noexcept {
  const Eigen::Vector3d d = tr.to - tr.from;
  const double tau = (t - tr.start) / tr.duration;
  if (tr.starts_moving() && tau >= 0.0 && tau < 1.0) {  // from the start's velocity and acceleration
    const double T = tr.duration;
    const Eigen::Vector3d v0 = T * tr.from_velocity.head<3>(), a0 = (T * T) * tr.from_acceleration.head<3>(),
                          rest = Eigen::Vector3d::Zero();
    Eigen::Vector3d x, dx, ddx;
    quintic(d, v0, rest, a0, rest, tau, x, dx, ddx);
    out.p = tr.from + x;
    out.v = dx / T;
    out.a = ddx / (T * T);
    return;
  }
  if (!(tau > 0.0)) {
    out.p = tr.from;
    return;
  }
  if (tau >= 1.0) {
    out.p = tr.to;
    return;
  }
  const Blend b = blend(tau);
  out.p = tr.from + b.s * d;
  out.v = (b.ds / tr.duration) * d;
  out.a = (b.dds / (tr.duration * tr.duration)) * d;
}

void circle(const TrajectoryConfig& tr, double t, Setpoint& out) noexcept {
  const Eigen::Vector3d n = tr.normal.normalized();
  Eigen::Vector3d u = tr.from - tr.center;
  u -= u.dot(n) * n;
  if (u.norm() < 1e-12) u = n.unitOrthogonal();  // `from` on the axis: any radial direction
  u.normalize();
  const Eigen::Vector3d w = n.cross(u);
  const double w0 = 2.0 * M_PI / tr.period, Tr = tr.ramp, Tc = tr.turns * tr.period;
  // phase, rate, rate of rate
  double phi = 0, dphi = 0, ddphi = 0;
  const double x = t - tr.start;
  if (!(x > 0.0)) {
  } else if (x < Tr) {
    const Blend b = blend(x / Tr);
    phi = w0 * Tr * b.integral;
    dphi = w0 * b.s;
    ddphi = w0 * b.ds / Tr;
  } else if (x < Tr + Tc) {
    phi = w0 * (0.5 * Tr + (x - Tr));
    dphi = w0;
  } else if (x < 2.0 * Tr + Tc) {
    const double tau = (x - Tr - Tc) / Tr;
    const Blend b = blend(tau);
    phi = w0 * (0.5 * Tr + Tc + Tr * (tau - b.integral));
    dphi = w0 * (1.0 - b.s);
    ddphi = -w0 * b.ds / Tr;
  } else {
    phi = w0 * (Tr + Tc);
  }
  const double c = std::cos(phi), s = std::sin(phi), r = tr.radius;
  const Eigen::Vector3d radial = c * u + s * w, tangent = -s * u + c * w;
  out.p = tr.center + r * radial;
  out.v = (r * dphi) * tangent;
  out.a = (r * ddphi) * tangent - (r * dphi * dphi) * radial;
}

// Quaternions as Eigen::Vector4d (w x y z), Hamilton's product: a * b is the rotation R_a R_b.
Eigen::Vector4d qmul(const Eigen::Vector4d& a, const Eigen::Vector4d& b) noexcept {
  return {a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3], a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2],
          a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1], a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0]};
}

// The geodesic from q0 to q1: R_1 = exp(angle [axis]x) R_0, axis in the base frame, angle in [0, pi]. For
// q0 = +-q1 the angle is 0 and the axis `fallback` (unit).
struct Geodesic {
  Eigen::Vector3d axis;
  double angle;
};
Geodesic geodesic(const Eigen::Vector4d& q0, const Eigen::Vector4d& q1, const Eigen::Vector3d& fallback) noexcept {
  Eigen::Vector4d d = qmul(q1, Eigen::Vector4d(q0[0], -q0[1], -q0[2], -q0[3]));
  if (d[0] < 0) d = -d;
  const double s = d.tail<3>().norm();
  if (!(s > 1e-15)) return {fallback, 0.0};
  return {d.tail<3>() / s, 2.0 * std::atan2(s, d[0])};
}

// exp(angle [axis]x) R_0 as a quaternion
Eigen::Vector4d rotated(const Eigen::Vector4d& q0, const Eigen::Vector3d& axis, double angle) noexcept {
  const double h = 0.5 * angle, sh = std::sin(h);
  return qmul(Eigen::Vector4d(std::cos(h), sh * axis[0], sh * axis[1], sh * axis[2]), q0);
}

// The rotation vector r of R = exp([r]x) R_0 and its base-frame rates: omega = J(r) r', omega' = J(r) r'' +
// J(r)' r', with J the left Jacobian of SO(3), J(r) = I + alpha [r]x + beta [r]x^2, alpha = (1 - cos th) / th^2,
// beta = (th - sin th) / th^3, th = |r|; and J(r)' r' = (r . r') (alpha'/th r x r' + beta'/th r x (r x r'))
// + beta r' x (r x r'). Below th = 0.05 their series to th^4 (both forms agree to 1e-11 there; the closed ones
// lose digits below it).
struct LeftJacobian {
  double alpha, beta, dalpha, dbeta;  // alpha, beta, alpha'(th) / th, beta'(th) / th
};
LeftJacobian left_jacobian(double th) noexcept {
  const double t2 = th * th;
  if (th < 0.05)
    return {0.5 - t2 / 24.0 + t2 * t2 / 720.0, 1.0 / 6.0 - t2 / 120.0 + t2 * t2 / 5040.0,
            -1.0 / 12.0 + t2 / 180.0 - t2 * t2 / 6720.0, -1.0 / 60.0 + t2 / 1260.0 - t2 * t2 / 60480.0};
  const double c = std::cos(th), s = std::sin(th), t4 = t2 * t2;
  return {(1.0 - c) / t2, (th - s) / (t2 * th), (th * s - 2.0 * (1.0 - c)) / t4, (1.0 - c) / t4 - 3.0 * (th - s) / (t4 * th)};
}
Eigen::Vector3d jacobian_times(const Eigen::Vector3d& r, const LeftJacobian& j, const Eigen::Vector3d& x) noexcept {
  const Eigen::Vector3d rx = r.cross(x);
  return x + j.alpha * rx + j.beta * r.cross(rx);
}
// J(r)' r' for r' = dr
Eigen::Vector3d jacobian_rate_times(const Eigen::Vector3d& r, const LeftJacobian& j, const Eigen::Vector3d& dr) noexcept {
  const Eigen::Vector3d rx = r.cross(dr);
  return r.dot(dr) * (j.dalpha * rx + j.dbeta * r.cross(rx)) + j.beta * dr.cross(rx);
}
// J(r)^-1 x = x - [r]x x / 2 + gamma [r]x^2 x, gamma = (1 - (th / 2) cot(th / 2)) / th^2 (th < 2 pi)
Eigen::Vector3d jacobian_solve(const Eigen::Vector3d& r, const Eigen::Vector3d& x) noexcept {
  const double th = r.norm(), t2 = th * th;
  const double gamma = th < 0.05 ? 1.0 / 12.0 + t2 / 720.0 + t2 * t2 / 30240.0
                                 : (1.0 - 0.5 * th * std::cos(0.5 * th) / std::sin(0.5 * th)) / t2;
  const Eigen::Vector3d rx = r.cross(x);
  return x - 0.5 * rx + gamma * r.cross(rx);
}

// exp([r]x) R_q as a quaternion
Eigen::Vector4d exp_times(const Eigen::Vector3d& r, const Eigen::Vector4d& q) noexcept {
  const double th = r.norm(), k = th < 1e-4 ? 0.5 - th * th / 48.0 : std::sin(0.5 * th) / th;
  return qmul(Eigen::Vector4d(std::cos(0.5 * th), k * r[0], k * r[1], k * r[2]), q);
}

// Oriented samples between rows k and k + 1: R_d = exp([r(s)]x) R_k, r the quintic in s from 0 to the
// rotation vector r_1 (R_(k+1) = exp([r_1]x) R_k) whose rate and rate of rate at both ends give each row's
// omega and omega' in full: h omega_k, h^2 omega_k' at s = 0 (J(0) = I, J(0)' r' = 0), and
// h J(r_1)^-1 omega_(k+1), h^2 J(r_1)^-1 (omega_(k+1)' - J(r_1)' r_1') at s = 1. r_1 is the geodesic's,
// angle u, or the other way round, (angle - 2 pi) u, whichever is nearer the turn the rows' omega make
// over h (the trapezoid h (omega_k + omega_(k+1)) . u / 2): rows more than half a turn apart are turned the
// way their omega say, up to kMaxSampleTurn (J(r_1)^-1 grows without bound towards a full turn).
constexpr double kMaxSampleTurn = 1.75 * M_PI;  // rad
void sample_orientation(const SampleTable& st, size_t k, double h, double s, Setpoint& out) noexcept {
  const Geodesic g = geodesic(st.q[k], st.q[k + 1], Eigen::Vector3d::UnitX());
  const double turn = 0.5 * h * (st.w[k] + st.w[k + 1]).dot(g.axis), other = g.angle - 2.0 * M_PI;
  const bool round = -other <= kMaxSampleTurn && std::abs(other - turn) < std::abs(g.angle - turn);
  const double angle = round ? other : g.angle;
  const Eigen::Vector3d r1 = angle * g.axis;
  const LeftJacobian j1 = left_jacobian(std::abs(angle));
  const Eigen::Vector3d dr1 = jacobian_solve(r1, st.w[k + 1]);
  const Eigen::Vector3d ddr1 = jacobian_solve(r1, st.dw[k + 1] - jacobian_rate_times(r1, j1, dr1));
  Eigen::Vector3d r, dr, ddr;
  quintic(r1, Eigen::Vector3d(h * st.w[k]), Eigen::Vector3d(h * dr1), Eigen::Vector3d((h * h) * st.dw[k]),
          Eigen::Vector3d((h * h) * ddr1), s, r, dr, ddr);
  dr /= h;
  ddr /= h * h;
  const LeftJacobian j = left_jacobian(r.norm());
  out.q = exp_times(r, st.q[k]);
  out.w = jacobian_times(r, j, dr);
  out.dw = jacobian_times(r, j, ddr) + jacobian_rate_times(r, j, dr);
}

// Between rows k and k + 1 (h apart), the quintic in s = (t - t_k) / h with x, h x', h^2 x'' of both rows
// at s = 0 and 1; before the first row and after the last, that row's x (and orientation) at rest.
void samples(const TrajectoryConfig& tr, double t, Setpoint& out) noexcept {
  const SampleTable* st = tr.samples.get();
  if (!st || st->rows == 0) {
    out.p = tr.from;
    return;
  }
  const double x = t - tr.start;
  const int n = st->rows;
  if (!(x > st->t[0])) {
    out.p = st->p[0];
    if (st->oriented) out.q = st->q[0];
    return;
  }
  if (x >= st->t[size_t(n - 1)]) {
    out.p = st->p[size_t(n - 1)];
    if (st->oriented) out.q = st->q[size_t(n - 1)];
    return;
  }
  const size_t k = size_t(std::upper_bound(st->t.begin(), st->t.begin() + n, x) - st->t.begin()) - 1;
  const double h = st->t[k + 1] - st->t[k], s = (x - st->t[k]) / h;
  const Eigen::Vector3d d = st->p[k + 1] - st->p[k], v0 = h * st->v[k], v1 = h * st->v[k + 1],
                        a0 = (h * h) * st->a[k], a1 = (h * h) * st->a[k + 1];
  Eigen::Vector3d dp, dv, da;
  quintic(d, v0, v1, a0, a1, s, dp, dv, da);
  out.p = st->p[k] + dp;
  out.v = dv / h;
  out.a = da / (h * h);
  if (st->oriented) sample_orientation(*st, k, h, s, out);
}

}  // namespace

void evaluate(const TrajectoryConfig& tr, double t, Setpoint& out) noexcept {
  out.v.setZero();
  out.a.setZero();
  out.w.setZero();
  out.dw.setZero();
  switch (tr.kind) {
    case TrajectoryKind::Line: line(tr, t, out); return;
    case TrajectoryKind::Circle: circle(tr, t, out); return;
    case TrajectoryKind::Samples: samples(tr, t, out); return;
    case TrajectoryKind::None:
    case TrajectoryKind::Waypoints: break;  // (Motion)
  }
  out.p = tr.from;
}

double end_time(const TrajectoryConfig& tr) noexcept {
  switch (tr.kind) {
    case TrajectoryKind::Line: return tr.start + tr.duration;
    case TrajectoryKind::Circle: return tr.start + 2.0 * tr.ramp + tr.turns * tr.period;
    case TrajectoryKind::Samples: return tr.samples && tr.samples->rows > 0 ? tr.start + tr.samples->t[size_t(tr.samples->rows - 1)] : tr.start;
    case TrajectoryKind::None:
    case TrajectoryKind::Waypoints: break;
  }
  return 0.0;
}

struct Motion::Segments {
  int count = 0;
  bool oriented = false;                        // traj4 (with the angle) rather than traj
  bool turning = false;                         // oriented, segment 0 starting with a velocity or acceleration: first
  std::array<ruckig::Trajectory<3>, kMaxWaypoints> traj;
  std::array<ruckig::Trajectory<4>, kMaxWaypoints> traj4;
  // turning: segment 0 with the rotation vector r of R_d = exp([r]x) R_from in place of the angle, DOF 3..5
  // its components on the columns of `frame` (the geodesic's axis first)
  ruckig::Trajectory<6> first;
  Eigen::Matrix3d frame = Eigen::Matrix3d::Identity();
  // a line that starts turning: the rotation vector r of R_d = exp([r]x) R_from from the start's rates to rest
  bool stopping = false;
  ruckig::Trajectory<3> stop;
  std::array<double, kMaxWaypoints + 1> t0{};  // segment k runs from t0[k] to t0[k + 1], s after the origin
  // oriented: segment k rotates from q_from[k] about axis[k] (base frame) to q_to[k] (= q_from[k + 1])
  std::array<Eigen::Vector4d, kMaxWaypoints> q_from, q_to;
  std::array<Eigen::Vector3d, kMaxWaypoints> axis;
  double duration(int k) const {
    if (k == 0 && turning) return first.get_duration();
    return oriented ? traj4[size_t(k)].get_duration() : traj[size_t(k)].get_duration();
  }
};

namespace {

// The limits of each DOF: the Cartesian ones on 0..2, the rotational ones on the rest.
template <size_t D>
void set_limits(const TrajectoryConfig& tr, ruckig::InputParameter<D>& in) {
  in.synchronization = ruckig::Synchronization::Phase;
  for (size_t i = 0; i < D; ++i) {
    in.max_velocity[i] = i < 3 ? tr.max_velocity : tr.max_angular_velocity;
    in.max_acceleration[i] = i < 3 ? tr.max_acceleration : tr.max_angular_acceleration;
    in.max_jerk[i] = i < 3 ? tr.max_jerk : tr.max_angular_jerk;
  }
}

// A norm limit's shares among the three components of a rotation vector: sigma, |sigma| = 1, each sigma_i at
// least the start's |w_i| / v (with the rise its acceleration still gives, dw_i^2 / (2 j sigma_i), when it
// speeds the component up) and |dw_i| / a, the rest of the budget along f (the displacement's direction, unit,
// or 0: all of it in proportion to the start's). Components limited to v sigma_i, a sigma_i, j sigma_i keep
// |r'| <= v, |r''| <= a, |r'''| <= j. A start whose components' needs exceed the norm gets them in proportion.
Eigen::Vector3d shares(const Eigen::Vector3d& w, const Eigen::Vector3d& dw, const Eigen::Vector3d& f, double v, double a,
                       double j) noexcept {
  constexpr double kFloor = 1e-6;  // a component at rest keeps a limit Ruckig can divide by
  Eigen::Vector3d sigma = Eigen::Vector3d::Constant(kFloor);
  for (int pass = 0; pass < 3; ++pass) {
    Eigen::Vector3d b;
    for (int i = 0; i < 3; ++i) {
      const double rise = w[i] * dw[i] > 0 ? dw[i] * dw[i] / (2.0 * j * sigma[i]) : 0.0;
      b[i] = std::max((std::abs(w[i]) + rise) / v, std::abs(dw[i]) / a);
    }
    const double nb = b.squaredNorm();
    Eigen::Vector3d next;
    if (nb >= 1.0 || f.isZero()) next = nb > 0 ? Eigen::Vector3d(b / std::sqrt(nb)) : Eigen::Vector3d(f);
    else next = (b.array().square() + (1.0 - nb) * f.array().square()).sqrt().matrix();
    next = next.cwiseMax(kFloor);
    sigma = next / next.norm();
  }
  return sigma;
}

// The rotational limits of DOF 3..5 of in (a rotation vector's components): their shares of each norm.
template <size_t D>
void set_turn_limits(const TrajectoryConfig& tr, const Eigen::Vector3d& sigma, double accel_scale, ruckig::InputParameter<D>& in,
                     size_t first) {
  for (size_t i = 0; i < 3; ++i) {
    in.max_velocity[first + i] = tr.max_angular_velocity * sigma[int(i)];
    in.max_acceleration[first + i] = tr.max_angular_acceleration * accel_scale * sigma[int(i)];
    in.max_jerk[first + i] = tr.max_angular_jerk * sigma[int(i)];
  }
}

// omega_d and omega_d' of R_d = exp([r]x) R_0 from r, r', r''
void rotation_rates(const Eigen::Vector3d& r, const Eigen::Vector3d& dr, const Eigen::Vector3d& ddr, Setpoint& out) noexcept {
  const LeftJacobian j = left_jacobian(r.norm());
  out.w = jacobian_times(r, j, dr);
  out.dw = jacobian_times(r, j, ddr) + jacobian_rate_times(r, j, dr);
}

// The largest |omega_d'| of a rotation-vector trajectory (DOF first..first + 2 in frame) over n + 1 instants
template <size_t D>
double peak_angular_acceleration(const ruckig::Trajectory<D>& traj, const Eigen::Matrix3d& frame, size_t first, int n) {
  double peak = 0;
  std::array<double, D> p, v, a;
  Setpoint sp;
  for (int k = 0; k <= n; ++k) {
    traj.at_time(traj.get_duration() * k / n, p, v, a);
    rotation_rates(frame * Eigen::Vector3d(p[first], p[first + 1], p[first + 2]),
                   frame * Eigen::Vector3d(v[first], v[first + 1], v[first + 2]),
                   frame * Eigen::Vector3d(a[first], a[first + 1], a[first + 2]), sp);
    peak = std::max(peak, sp.dw.norm());
  }
  return peak;
}

// omega_d' = J(r) r'' + J(r)' r': the second term, quadratic in r', can take |omega_d'| past |r''|'s limit.
// Timed again with the acceleration shares scaled down until the peak over a fine sampling is within it.
constexpr int kAccelerationChecks = 4000;  // instants sampled per timing
constexpr int kRetimings = 6;

std::string cannot_time(int k, ruckig::Result r) {
  return "waypoint " + std::to_string(k + 1) + ": Ruckig cannot time the segment (result " + std::to_string(int(r)) + ")";
}

// Times segments first.. with Ruckig to rest, all DOF in phase (a straight line to each point, the angle in
// proportion); D = 3 (the position) or 4 (and the angle along the geodesic, 0 to angle[k]). Each starts at
// rest, but segment 0 of the position alone starts with the trajectory's from_velocity and from_acceleration
// (then the DOF are in phase only if those are along the line).
template <size_t D>
std::string time_segments(const TrajectoryConfig& tr, const std::array<double, kMaxWaypoints>& angle,
                          std::array<ruckig::Trajectory<D>, kMaxWaypoints>& traj, std::array<double, kMaxWaypoints + 1>& t0,
                          int first) {
  ruckig::Ruckig<D> otg;
  ruckig::InputParameter<D> in;
  set_limits(tr, in);
  Eigen::Vector3d at = first == 0 ? tr.from : tr.points[first - 1];
  if (first == 0) t0[0] = tr.start;
  for (int k = first; k < tr.num_points; ++k) {
    const bool moving = D == 3 && k == 0 && tr.starts_moving();
    for (int i = 0; i < 3; ++i) {
      in.current_position[size_t(i)] = at[i];
      in.current_velocity[size_t(i)] = moving ? tr.from_velocity[i] : 0.0;
      in.current_acceleration[size_t(i)] = moving ? tr.from_acceleration[i] : 0.0;
      in.target_position[size_t(i)] = tr.points[k][i];
    }
    if constexpr (D == 4) {
      in.current_position[3] = 0.0;
      in.target_position[3] = angle[size_t(k)];
    }
    const ruckig::Result r = otg.calculate(in, traj[size_t(k)]);
    if (r != ruckig::Result::Working && r != ruckig::Result::Finished) return cannot_time(k, r);
    t0[size_t(k) + 1] = t0[size_t(k)] + traj[size_t(k)].get_duration() + tr.dwell;
    at = tr.points[k];
  }
  return {};
}

// Segment 0 of an oriented motion that starts turning: the position and the rotation vector r (R_d = exp([r]x)
// R_from, omega_d = J(r) r', omega_d' = J(r) r'' + J(r)' r') from the start's rates to rest at r = angle u, in
// the components of r on (u, e1, e2). At r = 0, J = I and J' r' = 0: r'(0) and r''(0) are the start's omega
// and omega'.
std::string time_turning_start(const TrajectoryConfig& tr, const Eigen::Vector3d& u, double angle,
                               ruckig::Trajectory<6>& traj, Eigen::Matrix3d& frame, std::array<double, kMaxWaypoints + 1>& t0) {
  const Eigen::Vector3d e1 = u.unitOrthogonal();
  frame << u, e1, u.cross(e1);
  const Eigen::Vector3d w = frame.transpose() * tr.from_velocity.tail<3>(),
                        dw = frame.transpose() * tr.from_acceleration.tail<3>();
  ruckig::Ruckig<6> otg;
  ruckig::InputParameter<6> in;
  set_limits(tr, in);
  for (size_t i = 0; i < 3; ++i) {
    in.current_position[i] = tr.from[int(i)];
    in.current_velocity[i] = tr.from_velocity[int(i)];
    in.current_acceleration[i] = tr.from_acceleration[int(i)];
    in.target_position[i] = tr.points[0][int(i)];
    in.current_position[3 + i] = 0.0;
    in.current_velocity[3 + i] = w[int(i)];
    in.current_acceleration[3 + i] = dw[int(i)];
    in.target_position[3 + i] = i == 0 ? angle : 0.0;
  }
  const Eigen::Vector3d sigma = shares(w, dw, angle > 0 ? Eigen::Vector3d(Eigen::Vector3d::UnitX()) : Eigen::Vector3d(Eigen::Vector3d::Zero()),
                                       tr.max_angular_velocity, tr.max_angular_acceleration, tr.max_angular_jerk);
  double scale = 1.0;
  for (int pass = 0;; ++pass) {
    if (tr.norm_limits) set_turn_limits(tr, sigma, scale, in, 3);
    const ruckig::Result r = otg.calculate(in, traj);
    if (r != ruckig::Result::Working && r != ruckig::Result::Finished) return cannot_time(0, r);
    if (!tr.norm_limits || pass == kRetimings) break;
    const double peak = peak_angular_acceleration(traj, frame, 3, kAccelerationChecks);
    if (peak <= tr.max_angular_acceleration) break;
    scale *= tr.max_angular_acceleration / peak * (1.0 - 1e-6);
  }
  t0[0] = tr.start;
  t0[1] = tr.start + traj.get_duration() + tr.dwell;
  return {};
}

// A line that starts turning: r from 0 with r' = omega_d, r'' = omega_d' (the start's) to rest, anywhere,
// within the rotational limits on the norms (Ruckig's velocity interface: no target orientation).
std::string time_stop(const TrajectoryConfig& tr, ruckig::Trajectory<3>& traj) {
  const Eigen::Vector3d w = tr.from_velocity.tail<3>(), dw = tr.from_acceleration.tail<3>();
  const Eigen::Vector3d sigma =
      shares(w, dw, Eigen::Vector3d::Zero(), tr.max_angular_velocity, tr.max_angular_acceleration, tr.max_angular_jerk);
  ruckig::Ruckig<3> otg;
  ruckig::InputParameter<3> in;
  in.control_interface = ruckig::ControlInterface::Velocity;
  in.synchronization = ruckig::Synchronization::Phase;
  for (size_t i = 0; i < 3; ++i) {
    in.current_position[i] = 0.0;
    in.current_velocity[i] = w[int(i)];
    in.current_acceleration[i] = dw[int(i)];
    in.target_velocity[i] = 0.0;
    in.target_acceleration[i] = 0.0;
  }
  double scale = 1.0;
  for (int pass = 0;; ++pass) {
    set_turn_limits(tr, sigma, scale, in, 0);
    const ruckig::Result r = otg.calculate(in, traj);
    if (r != ruckig::Result::Working && r != ruckig::Result::Finished)
      return "the turn cannot be brought to rest (Ruckig result " + std::to_string(int(r)) + ")";
    if (pass == kRetimings) break;
    const double peak = peak_angular_acceleration(traj, Eigen::Matrix3d::Identity(), 0, kAccelerationChecks);
    if (peak <= tr.max_angular_acceleration) break;
    scale *= tr.max_angular_acceleration / peak * (1.0 - 1e-6);
  }
  return {};
}

}  // namespace

Motion::Motion() = default;
Motion::~Motion() = default;
Motion::Motion(Motion&&) noexcept = default;
Motion& Motion::operator=(Motion&&) noexcept = default;

std::string Motion::prepare(const TrajectoryConfig& tr) {
  tr_ = tr;
  seg_.reset();
  if (tr.kind == TrajectoryKind::Line && tr.starts_turning()) {
    auto seg = std::make_unique<Segments>();
    seg->stopping = true;
    seg->q_from[0] = tr.from_orientation;
    const std::string why = time_stop(tr, seg->stop);
    if (!why.empty()) return why;
    seg_ = std::move(seg);
    return {};
  }
  if (tr.kind != TrajectoryKind::Waypoints) return {};
  auto seg = std::make_unique<Segments>();
  seg->oriented = tr.oriented();
  std::array<double, kMaxWaypoints> angle{};
  if (seg->oriented) {
    // each point's orientation, or the one before; its sign the nearer to the one before, as the geodesic's end
    Eigen::Vector4d q = tr.from_orientation;
    Eigen::Vector3d axis = Eigen::Vector3d::UnitX();
    for (int k = 0; k < tr.num_points; ++k) {
      const size_t i = size_t(k);
      Eigen::Vector4d next = tr.point_oriented[k] ? tr.point_orientation[k] : q;
      if (next.dot(q) < 0) next = -next;
      const Geodesic g = geodesic(q, next, axis);
      seg->q_from[i] = q;
      seg->q_to[i] = next;
      seg->axis[i] = axis = g.axis;
      angle[i] = g.angle;
      q = next;
    }
  }
  seg->turning = seg->oriented && tr.starts_moving();
  std::string why = seg->turning ? time_turning_start(tr, seg->axis[0], angle[0], seg->first, seg->frame, seg->t0) : std::string();
  if (why.empty())
    why = seg->oriented ? time_segments<4>(tr, angle, seg->traj4, seg->t0, seg->turning ? 1 : 0)
                        : time_segments<3>(tr, angle, seg->traj, seg->t0, 0);
  if (!why.empty()) return why;
  seg->count = tr.num_points;
  seg_ = std::move(seg);
  return {};
}

void Motion::evaluate(double t, Setpoint& out) const noexcept {
  if (tr_.kind != TrajectoryKind::Waypoints) {
    control::evaluate(tr_, t, out);
    if (seg_ && seg_->stopping) {
      std::array<double, 3> p, v, a;
      seg_->stop.at_time(std::clamp(t - tr_.start, 0.0, seg_->stop.get_duration()), p, v, a);
      const Eigen::Vector3d r(p[0], p[1], p[2]);
      out.q = exp_times(r, seg_->q_from[0]);
      if (t - tr_.start < seg_->stop.get_duration())
        rotation_rates(r, Eigen::Vector3d(v[0], v[1], v[2]), Eigen::Vector3d(a[0], a[1], a[2]), out);
    }
    return;
  }
  out.v.setZero();
  out.a.setZero();
  out.w.setZero();
  out.dw.setZero();
  const bool oriented = seg_ && seg_->oriented;
  // a motion that starts moving is on its first segment at the origin already
  const bool moving = tr_.starts_moving();
  if (!seg_ || seg_->count == 0 || !(t > seg_->t0[0] || (moving && t == seg_->t0[0]))) {
    out.p = tr_.from;
    if (oriented) out.q = seg_->q_from[0];
    return;
  }
  const int n = seg_->count;
  if (t >= seg_->t0[size_t(n)]) {
    out.p = tr_.points[n - 1];
    if (oriented) out.q = seg_->q_to[size_t(n - 1)];
    return;
  }
  int k = 0;
  while (k + 1 < n && t >= seg_->t0[size_t(k) + 1]) ++k;
  const size_t i = size_t(k);
  const double into = t - seg_->t0[i];
  if (tr_.dwell > 0 && into >= seg_->duration(k)) {  // dwelling on point k
    out.p = tr_.points[k];
    if (oriented) out.q = seg_->q_to[i];
    return;
  }
  if (!oriented) {
    std::array<double, 3> p, v, a;
    seg_->traj[i].at_time(into, p, v, a);
    out.p = Eigen::Vector3d(p[0], p[1], p[2]);
    out.v = Eigen::Vector3d(v[0], v[1], v[2]);
    out.a = Eigen::Vector3d(a[0], a[1], a[2]);
    return;
  }
  if (k == 0 && seg_->turning) {
    std::array<double, 6> p, v, a;
    seg_->first.at_time(into, p, v, a);
    out.p = Eigen::Vector3d(p[0], p[1], p[2]);
    out.v = Eigen::Vector3d(v[0], v[1], v[2]);
    out.a = Eigen::Vector3d(a[0], a[1], a[2]);
    const Eigen::Vector3d r = seg_->frame * Eigen::Vector3d(p[3], p[4], p[5]),
                          dr = seg_->frame * Eigen::Vector3d(v[3], v[4], v[5]),
                          ddr = seg_->frame * Eigen::Vector3d(a[3], a[4], a[5]);
    out.q = exp_times(r, seg_->q_from[0]);
    rotation_rates(r, dr, ddr, out);
    return;
  }
  std::array<double, 4> p, v, a;
  seg_->traj4[i].at_time(into, p, v, a);
  out.p = Eigen::Vector3d(p[0], p[1], p[2]);
  out.v = Eigen::Vector3d(v[0], v[1], v[2]);
  out.a = Eigen::Vector3d(a[0], a[1], a[2]);
  out.q = rotated(seg_->q_from[i], seg_->axis[i], p[3]);
  out.w = v[3] * seg_->axis[i];
  out.dw = a[3] * seg_->axis[i];
}

int Motion::segment(double t) const noexcept {
  if (tr_.kind == TrajectoryKind::Samples) {
    const SampleTable* st = tr_.samples.get();
    if (!st || st->rows == 0) return 0;
    const auto* end = st->t.begin() + st->rows;
    const int k = int(std::upper_bound(st->t.begin(), end, t - tr_.start) - st->t.begin()) - 1;
    return k < 0 ? 0 : k;
  }
  if (tr_.kind != TrajectoryKind::Waypoints || !seg_ || seg_->count == 0) return 0;
  int k = 0;
  while (k + 1 < seg_->count && t >= seg_->t0[size_t(k) + 1]) ++k;
  return k;
}

double Motion::reached(int k) const noexcept {
  if (!seg_ || k < 0 || k >= seg_->count) return end_time();
  return seg_->t0[size_t(k)] + seg_->duration(k);
}

double Motion::end_time() const noexcept {
  if (seg_ && seg_->stopping) return std::max(control::end_time(tr_), tr_.start + seg_->stop.get_duration());
  if (tr_.kind != TrajectoryKind::Waypoints) return control::end_time(tr_);
  return seg_ ? seg_->t0[size_t(seg_->count)] : tr_.start;
}

}  // namespace hdrac::control
