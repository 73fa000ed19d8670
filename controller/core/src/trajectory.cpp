#include <hdrac/control/trajectory.hpp>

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

void line(const TrajectoryConfig& tr, double t, Setpoint& out) noexcept {
  const Eigen::Vector3d d = tr.to - tr.from;
  const double tau = (t - tr.start) / tr.duration;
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

}  // namespace

void evaluate(const TrajectoryConfig& tr, double t, Setpoint& out) noexcept {
  out.v.setZero();
  out.a.setZero();
  switch (tr.kind) {
    case TrajectoryKind::Line: line(tr, t, out); return;
    case TrajectoryKind::Circle: circle(tr, t, out); return;
    case TrajectoryKind::None: break;
  }
  out.p = tr.from;
}

double end_time(const TrajectoryConfig& tr) noexcept {
  switch (tr.kind) {
    case TrajectoryKind::Line: return tr.start + tr.duration;
    case TrajectoryKind::Circle: return tr.start + 2.0 * tr.ramp + tr.turns * tr.period;
    case TrajectoryKind::None: break;
  }
  return 0.0;
}

}  // namespace hdrac::control
