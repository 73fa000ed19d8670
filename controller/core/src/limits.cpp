#include <hdrac/control/limits.hpp>

#include <cmath>

namespace hdrac::control {
namespace {

// Kept below the limit by this share of it, so that rounding in tau = f + s M qdd never lands a command a
// few ulp beyond an effort (which the plant would clip).
constexpr double kMargin = 1e-9;

double bound_of(double limit) { return std::isfinite(limit) && limit > 0 ? limit * (1.0 - kMargin) : INFINITY; }

// Lowers s to the largest value in [0, s] with lo <= x + s d <= hi; a row already outside [lo, hi] at s = 0
// admits only moves back toward it. True when this row lowered s.
bool tighten(double x, double d, double hi, double& s) {
  const double lim = d > 0 ? (hi - x) / d : d < 0 ? (-hi - x) / d : INFINITY;
  if (!(lim < s)) return false;
  s = lim > 0 ? lim : 0.0;
  return true;
}

}  // namespace

JointLimits JointLimits::of(const robot::Model& m) {
  JointLimits l;
  for (int i = 0; i < robot::kDof; ++i) {
    l.effort[i] = bound_of(m.joints[size_t(i)].effort);
    l.velocity[i] = bound_of(m.joints[size_t(i)].velocity);
  }
  return l;
}

void scale_to_limits(const JointLimits& lim, double dt, const Vec6& qd, const Vec6& f,
                     const Vec6 (&qdd_part)[kLimitParts], const Vec6 (&tau_part)[kLimitParts], Vec6& qdd,
                     Vec6& tau, LimitReport& r) noexcept {
  r = LimitReport();
  tau = f;
  qdd.setZero();
  Vec6 v = qd;  // the joint speeds at the next sample with the parts taken so far
  for (int i = 0; i < robot::kDof; ++i) {
    if (std::fabs(f[i]) > lim.effort[i]) r.infeasible = true;
    if (std::fabs(qd[i]) > lim.velocity[i]) r.speed_exceeded = true;
  }
  for (int k = 0; k < kLimitParts; ++k) {
    double s = 1.0;
    if (k == kLimitParts - 1 && r.infeasible) {
      s = 0.0;  // no pull toward the target while the arm cannot be held
    } else {
      for (int i = 0; i < robot::kDof; ++i) {
        if (tighten(tau[i], tau_part[k][i], lim.effort[i], s)) {
          r.joint[k] = i + 1;
          r.kind[k] = LimitKind::Torque;
        }
        if (tighten(v[i], dt * qdd_part[k][i], lim.velocity[i], s)) {
          r.joint[k] = i + 1;
          r.kind[k] = LimitKind::Speed;
        }
      }
    }
    r.scale[k] = s;
    if (s == 0.0) continue;
    tau += s * tau_part[k];
    qdd += s * qdd_part[k];
    v += (dt * s) * qdd_part[k];
  }
  if (r.infeasible) tau = tau.cwiseMax(-lim.effort).cwiseMin(lim.effort);
}

}  // namespace hdrac::control
