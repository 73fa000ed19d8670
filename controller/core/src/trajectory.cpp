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

// Between rows k and k + 1 (h apart), the quintic in s = (t - t_k) / h with x, h x', h^2 x'' of both rows
// at s = 0 and 1; before the first row and after the last, that row's x at rest.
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
    return;
  }
  if (x >= st->t[size_t(n - 1)]) {
    out.p = st->p[size_t(n - 1)];
    return;
  }
  const size_t k = size_t(std::upper_bound(st->t.begin(), st->t.begin() + n, x) - st->t.begin()) - 1;
  const double h = st->t[k + 1] - st->t[k], s = (x - st->t[k]) / h;
  const Eigen::Vector3d d = st->p[k + 1] - st->p[k], v0 = h * st->v[k], v1 = h * st->v[k + 1],
                        a0 = (h * h) * st->a[k], a1 = (h * h) * st->a[k + 1];
  const Eigen::Vector3d c3 = 10.0 * d - 6.0 * v0 - 4.0 * v1 - 1.5 * a0 + 0.5 * a1;
  const Eigen::Vector3d c4 = -15.0 * d + 8.0 * v0 + 7.0 * v1 + 1.5 * a0 - a1;
  const Eigen::Vector3d c5 = 6.0 * d - 3.0 * v0 - 3.0 * v1 - 0.5 * a0 + 0.5 * a1;
  out.p = st->p[k] + s * (v0 + s * (0.5 * a0 + s * (c3 + s * (c4 + s * c5))));
  out.v = (v0 + s * (a0 + s * (3.0 * c3 + s * (4.0 * c4 + s * 5.0 * c5)))) / h;
  out.a = (a0 + s * (6.0 * c3 + s * (12.0 * c4 + s * 20.0 * c5))) / (h * h);
}

}  // namespace

void evaluate(const TrajectoryConfig& tr, double t, Setpoint& out) noexcept {
  out.v.setZero();
  out.a.setZero();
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
  std::array<ruckig::Trajectory<3>, kMaxWaypoints> traj;
  std::array<double, kMaxWaypoints + 1> t0{};  // segment k runs from t0[k] to t0[k + 1], s after the origin
};

Motion::Motion() = default;
Motion::~Motion() = default;
Motion::Motion(Motion&&) noexcept = default;
Motion& Motion::operator=(Motion&&) noexcept = default;

std::string Motion::prepare(const TrajectoryConfig& tr) {
  tr_ = tr;
  seg_.reset();
  if (tr.kind != TrajectoryKind::Waypoints) return {};
  auto seg = std::make_unique<Segments>();
  ruckig::Ruckig<3> otg;
  ruckig::InputParameter<3> in;
  in.synchronization = ruckig::Synchronization::Phase;  // all axes in phase: a straight line to each point
  in.max_velocity = {tr.max_velocity, tr.max_velocity, tr.max_velocity};
  in.max_acceleration = {tr.max_acceleration, tr.max_acceleration, tr.max_acceleration};
  in.max_jerk = {tr.max_jerk, tr.max_jerk, tr.max_jerk};
  Eigen::Vector3d at = tr.from;
  seg->t0[0] = tr.start;
  for (int k = 0; k < tr.num_points; ++k) {
    for (int i = 0; i < 3; ++i) {
      in.current_position[size_t(i)] = at[i];
      in.target_position[size_t(i)] = tr.points[k][i];
    }
    const ruckig::Result r = otg.calculate(in, seg->traj[size_t(k)]);
    if (r != ruckig::Result::Working && r != ruckig::Result::Finished)
      return "waypoint " + std::to_string(k + 1) + ": Ruckig cannot time the segment (result " +
             std::to_string(int(r)) + ")";
    seg->t0[size_t(k) + 1] = seg->t0[size_t(k)] + seg->traj[size_t(k)].get_duration() + tr.dwell;
    at = tr.points[k];
  }
  seg->count = tr.num_points;
  seg_ = std::move(seg);
  return {};
}

void Motion::evaluate(double t, Setpoint& out) const noexcept {
  if (tr_.kind != TrajectoryKind::Waypoints) return control::evaluate(tr_, t, out);
  out.v.setZero();
  out.a.setZero();
  if (!seg_ || seg_->count == 0 || !(t > seg_->t0[0])) {
    out.p = tr_.from;
    return;
  }
  const int n = seg_->count;
  if (t >= seg_->t0[size_t(n)]) {
    out.p = tr_.points[n - 1];
    return;
  }
  int k = 0;
  while (k + 1 < n && t >= seg_->t0[size_t(k) + 1]) ++k;
  const double into = t - seg_->t0[size_t(k)];
  if (tr_.dwell > 0 && into >= seg_->traj[size_t(k)].get_duration()) {  // dwelling on point k
    out.p = tr_.points[k];
    return;
  }
  std::array<double, 3> p, v, a;
  seg_->traj[size_t(k)].at_time(into, p, v, a);
  out.p = Eigen::Vector3d(p[0], p[1], p[2]);
  out.v = Eigen::Vector3d(v[0], v[1], v[2]);
  out.a = Eigen::Vector3d(a[0], a[1], a[2]);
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
  return seg_->t0[size_t(k)] + seg_->traj[size_t(k)].get_duration();
}

double Motion::end_time() const noexcept {
  if (tr_.kind != TrajectoryKind::Waypoints) return control::end_time(tr_);
  return seg_ ? seg_->t0[size_t(seg_->count)] : tr_.start;
}

}  // namespace hdrac::control
