#include <hdrac/control/limits.hpp>

#include <algorithm>
#include <cmath>

namespace hdrac::control {
namespace {

// Kept below the limit by this share of it, so that rounding in tau = f + s M qdd never lands a command a
// few ulp beyond an effort (which the plant would clip).
constexpr double kMargin = 1e-9;
constexpr int kBrake = 1;
constexpr int kPull = kLimitParts - 1;

double bound_of(double limit) { return std::isfinite(limit) && limit > 0 ? limit * (1.0 - kMargin) : INFINITY; }

// Lowers s to the largest value in [0, s] with lo <= x + s d <= hi; a row already outside [lo, hi] at s = 0
// admits only moves back toward it. True when this row lowered s.
bool tighten(double x, double d, double hi, double& s) {
  const double lim = d > 0 ? (hi - x) / d : d < 0 ? (-hi - x) / d : INFINITY;
  if (!(lim < s)) return false;
  s = lim > 0 ? lim : 0.0;
  return true;
}

// One-sided: the largest value in [0, s] with x + s d <= hi (a row already above admits only d <= 0).
bool tighten_above(double x, double d, double hi, double& s) {
  const double lim = d > 0 ? (hi - x) / d : INFINITY;
  if (!(lim < s)) return false;
  s = lim > 0 ? lim : 0.0;
  return true;
}

// Two-sided, asymmetric: the largest value in [0, s] with lo <= x + s d <= hi (outside: only moves back).
bool tighten_range(double x, double d, double lo, double hi, double& s) {
  const double lim = d > 0 ? (hi - x) / d : d < 0 ? (lo - x) / d : INFINITY;
  if (!(lim < s)) return false;
  s = lim > 0 ? lim : 0.0;
  return true;
}

// The bound on the next-sample speed toward a limit d ahead, d1 = d - dt qd / 2 (d' of the header), from
// which deceleration a stops in time; where even that is too late (d1 <= 0 < d), the speed that lands on
// the limit at the next sample, 2 d1 / dt <= 0; at or beyond the limit, 0.
double stopping_speed(double d, double d1, double a, double dt) {
  if (!(d > 0)) return 0.0;
  if (!(d1 > 0)) return 2.0 * d1 / dt;
  if (!(a > 0)) return 0.0;
  if (std::isinf(a)) return 2.0 * d1 / dt;
  const double h = 0.5 * a * dt;
  return 2.0 * a * d1 / (h + std::sqrt(h * h + 2.0 * a * d1));
}

// The running sum of the parts taken so far and the limits it keeps.
template <int N>
struct Levels {
  using Vec = robot::VecOf<N>;
  const JointLimitsN<N>& lim;
  double dt;
  Vec& tau;
  Vec& qdd;
  Vec v;  // the joint speeds at the next sample with the parts taken so far
  const PositionBoundN<N>* pos;

  // Adds the largest share s in [0, 1] of (qk, tk) that keeps every effort and next-sample speed; the bound
  // that set it goes to joint and kind.
  double take(const Vec& qk, const Vec& tk, int& joint, LimitKind& kind) {
    const double s = share(qk, tk, joint, kind);
    add(qk, tk, s);
    return s;
  }

  // That share, not added.
  double share(const Vec& qk, const Vec& tk, int& joint, LimitKind& kind) const {
    double s = 1.0;
    for (int i = 0; i < N; ++i) {
      if (tighten(tau[i], tk[i], lim.effort[i], s)) {
        joint = i + 1;
        kind = LimitKind::Torque;
      }
      if (tighten(v[i], dt * qk[i], lim.velocity[i], s)) {
        joint = i + 1;
        kind = LimitKind::Speed;
      }
      if (pos && tighten_range(v[i], dt * qk[i], -pos->down[i], pos->up[i], s)) {
        joint = i + 1;
        kind = LimitKind::Position;
      }
    }
    return s;
  }

  void add(const Vec& qk, const Vec& tk, double s) {
    if (s > 0.0) {
      tau += s * tk;
      qdd += s * qk;
      v += (dt * s) * qk;
    }
  }
};

// A candidate part, its torque and the factor and bound it gets.
template <int N>
struct Part {
  robot::VecOf<N> qdd, tau;
  double cut = 1, s = 0;
  int joint = 0;
  LimitKind kind = LimitKind::None;
};

}  // namespace

template <int N>
JointLimitsN<N> JointLimitsN<N>::of(const robot::ModelN<N>& m, bool position) {
  JointLimitsN<N> l;
  l.position = position;
  for (int i = 0; i < N; ++i) {
    const robot::Joint& j = m.joints[size_t(i)];
    l.effort[i] = bound_of(j.effort);
    l.velocity[i] = bound_of(j.velocity);
    if (position && std::isfinite(j.lower) && std::isfinite(j.upper) && j.lower < j.upper) {
      const double margin = std::min(kPositionMargin, 0.25 * (j.upper - j.lower));
      l.lower[i] = j.lower + margin;
      l.upper[i] = j.upper - margin;
    }
  }
  return l;
}

template <int N>
void position_bound(const JointLimitsN<N>& lim, double dt, const robot::VecOf<N>& q, const robot::VecOf<N>& qd,
                    const robot::VecOf<N>& f, const robot::MatOf<N>& M, PositionBoundN<N>& pb) noexcept {
  pb.M = M;
  for (int i = 0; i < N; ++i) {
    pb.up[i] = pb.down[i] = INFINITY;
    pb.a[i] = INFINITY;
    pb.d_up[i] = pb.d_down[i] = INFINITY;
    if (!std::isfinite(lim.lower[i]) && !std::isfinite(lim.upper[i])) continue;
    double a = INFINITY;
    for (int j = 0; j < N; ++j) {
      const double m = std::fabs(M(j, i));
      if (m == 0.0 || !std::isfinite(lim.effort[j])) continue;
      a = std::min(a, std::max(lim.effort[j] - std::fabs(f[j]), 0.0) / m);
    }
    pb.a[i] = a = kPositionShare * a;
    const double half_travel = 0.5 * dt * qd[i];
    if (std::isfinite(lim.upper[i])) {
      const double d = pb.d_up[i] = lim.upper[i] - q[i];
      pb.up[i] = stopping_speed(d, d - half_travel, a, dt);
    }
    if (std::isfinite(lim.lower[i])) {
      const double d = pb.d_down[i] = q[i] - lim.lower[i];
      pb.down[i] = stopping_speed(d, d + half_travel, a, dt);
    }
  }
}

template <int N>
bool within_position(const PositionBoundN<N>& pb, double dt, const robot::VecOf<N>& qd,
                     const robot::VecOf<N>& qdd) noexcept {
  for (int i = 0; i < N; ++i) {
    const double v = qd[i] + dt * qdd[i];
    if (!(v <= pb.up[i]) || !(-v <= pb.down[i])) return false;
  }
  return true;
}

template <int N>
ApproachN<N> approach_direction(const robot::ModelN<N>& m, const robot::KinematicsN<N>& k, int task_dof,
                                double sigma_n, const Vec6& u_n, const robot::VecOf<N>& v_n, bool wrist) noexcept {
  double g;
  if (task_dof == 6) {
    Vec6 jv;
    robot::tool_jdot_qdot(m, k, v_n, jv);
    g = u_n.dot(jv);
  } else if (wrist) {
    robot::Vec3 jv;
    robot::wrist_jdot_qdot(m, k, v_n, jv);
    g = u_n.head<3>().dot(jv);
  } else {
    Vec6 jv;
    robot::tool_jdot_qdot(m, k, v_n, jv);
    g = u_n.head<3>().dot(jv.head<3>());
  }
  ApproachN<N> ap;
  if (!(std::isfinite(g) && g != 0.0 && std::isfinite(sigma_n))) return ap;
  ap.active = true;
  ap.r = g > 0 ? v_n : robot::VecOf<N>(-v_n);
  ap.rate = std::fabs(g);
  ap.sigma = sigma_n;
  return ap;
}

template <int N>
double approach_bound(const JointLimitsN<N>& lim, const robot::VecOf<N>& f, const ApproachN<N>& ap) noexcept {
  // the deceleration along r (torque f + alpha M r) that every effort allows
  double a = INFINITY;
  for (int i = 0; i < N; ++i) {
    const double m = ap.tau_r[i];
    if (m == 0.0) continue;
    const double headroom = m > 0 ? lim.effort[i] - f[i] : lim.effort[i] + f[i];
    a = std::min(a, std::max(headroom, 0.0) / std::fabs(m));
  }
  if (!std::isfinite(a)) return INFINITY;
  return std::sqrt(2.0 * kApproachShare * a * std::max(ap.sigma, 0.0) / ap.rate);
}

template <int N>
bool within_limits(const JointLimitsN<N>& lim, double dt, const robot::VecOf<N>& qd, const robot::VecOf<N>& qdd,
                   const robot::VecOf<N>& tau) noexcept {
  for (int i = 0; i < N; ++i)
    if (!(std::fabs(tau[i]) <= lim.effort[i]) || !(std::fabs(qd[i] + dt * qdd[i]) <= lim.velocity[i])) return false;
  return true;
}

template <int N>
void scale_to_limits(const JointLimitsN<N>& lim, double dt, const robot::VecOf<N>& qd, const robot::VecOf<N>& f,
                     const robot::VecOf<N> (&qdd_part)[kLimitParts], const robot::VecOf<N> (&tau_part)[kLimitParts],
                     robot::VecOf<N>& qdd, robot::VecOf<N>& tau, LimitReport& r, const ApproachN<N>* ap,
                     const PositionBoundN<N>* pos, const PartSolverN<N>* resolve) noexcept {
  using Vec = robot::VecOf<N>;
  r = LimitReport();
  tau = f;
  qdd.setZero();
  Levels<N> L{lim, dt, tau, qdd, qd, pos};
  for (int i = 0; i < N; ++i) {
    if (std::fabs(f[i]) > lim.effort[i]) r.infeasible = true;
    if (std::fabs(qd[i]) > lim.velocity[i]) r.speed_exceeded = true;
  }
  // The joints at a limit that the pull drives outward, its solve and its task force alike (kResolveMargin): out
  // of the brake's and the pull's solve, whichever limit sets their factors.
  using Mask = typename PartSolverN<N>::Mask;
  Mask at_limit = Mask::Constant(false);
  if (resolve && pos)
    for (int i = 0; i < N; ++i) {
      const double p = qdd_part[kPull][i], w = resolve->task_force[i];
      at_limit[i] = (p > 0.0 && w > 0.0 && pos->d_up[i] <= kResolveMargin) ||
                    (p < 0.0 && w < 0.0 && pos->d_down[i] <= kResolveMargin);
    }
  const auto mask_bits = [](const Mask& m) {
    int b = 0;
    for (int i = 0; i < N; ++i)
      if (m[i]) b |= 1 << i;
    return b;
  };
  // A part re-solved without the joints at a limit, and then without each joint whose position bound sets its
  // factor: a joint taken out keeps the share of the part its bound admitted, the others solve the rest of the
  // part's task; after the first, the candidate with the largest factor.
  const auto resolve_part = [&](int part, Part<N>& best, auto&& judge) {
    if (!(resolve && pos)) return;
    Mask fixed = Mask::Constant(false);
    Vec fixed_qdd = Vec::Zero();
    Part<N> p = best;
    if (at_limit.any()) {
      for (int i = 0; i < N; ++i) {
        if (!at_limit[i]) continue;
        double s = 1.0;
        tighten_range(L.v[i], dt * best.qdd[i], -pos->down[i], pos->up[i], s);
        fixed[i] = true;
        fixed_qdd[i] = s * best.qdd[i];
      }
      Part<N> next;
      if (!resolve->solve(resolve->ctx, part, fixed, fixed_qdd, next.qdd) || !next.qdd.allFinite()) return;
      next.tau = pos->M * next.qdd;
      judge(next);
      best = p = next;
      r.resolved |= 1 << part;
      r.removed[part] = mask_bits(fixed);
    } else if (best.kind != LimitKind::Position) {
      return;
    }
    for (int pass = 0; pass < N && p.kind == LimitKind::Position && p.s < 1.0; ++pass) {
      const int j = p.joint - 1;
      if (j < 0 || fixed[j]) break;
      fixed[j] = true;
      fixed_qdd[j] = p.s * p.qdd[j];
      Part<N> next;
      if (!resolve->solve(resolve->ctx, part, fixed, fixed_qdd, next.qdd) || !next.qdd.allFinite()) break;
      next.tau = pos->M * next.qdd;
      judge(next);
      p = next;
      if (p.s > best.s) {
        best = p;
        r.resolved |= 1 << part;
        r.removed[part] = mask_bits(fixed);
      }
    }
  };
  const auto plain = [&](Part<N>& p) { p.s = L.share(p.qdd, p.tau, p.joint, p.kind); };
  for (int k = 0; k < kPull; ++k) {
    Part<N> best{qdd_part[k], tau_part[k]};
    plain(best);
    if (k == kBrake) resolve_part(k, best, plain);
    L.add(best.qdd, best.tau, best.s);
    r.scale[k] = best.s;
    r.joint[k] = best.joint;
    r.kind[k] = best.kind;
  }
  if (pos) {
    // a next-sample speed beyond its position bound after hold and brake: brought back to it, joint by joint
    Vec b = Vec::Zero();
    for (int i = 0; i < N; ++i) {
      if (L.v[i] > pos->up[i]) b[i] = (pos->up[i] - L.v[i]) / dt;
      else if (-L.v[i] > pos->down[i]) b[i] = (-pos->down[i] - L.v[i]) / dt;
    }
    if ((b.array() != 0.0).any()) {
      int joint = 0;
      LimitKind kind = LimitKind::None;
      const Vec tb = pos->M * b;
      r.position_brake = L.take(b, tb, joint, kind) * b.cwiseAbs().maxCoeff();
    }
  }
  const bool bounded = ap && ap->active;
  if (bounded) {
    const double y_max = r.approach_bound = approach_bound(lim, f, *ap);
    // Beyond the bound after hold and brake: the excess speed toward the singularity is removed along r in
    // this sample (the one-sample removal of eq. 28, of the excess only), as far as the limits allow.
    const double y = -ap->r.dot(L.v);
    if (y > y_max) {
      const double alpha = (y - y_max) / dt;
      int joint = 0;
      LimitKind kind = LimitKind::None;
      r.approach_brake = alpha * L.take(alpha * ap->r, alpha * ap->tau_r, joint, kind);
    }
  }
  // the pull's component along r, cut where it would take the approach beyond the bound; then its factor
  const auto judge = [&](Part<N>& p) {
    if (bounded) {
      const double pr = ap->r.dot(p.qdd);
      tighten_above(-ap->r.dot(L.v), -dt * pr, r.approach_bound, p.cut);
      p.qdd -= ((1.0 - p.cut) * pr) * ap->r;
      p.tau -= ((1.0 - p.cut) * pr) * ap->tau_r;
    }
    plain(p);
  };
  Part<N> best{qdd_part[kPull], tau_part[kPull]};
  judge(best);
  if (!r.infeasible) resolve_part(kPull, best, judge);
  r.approach_cut = best.cut;
  if (r.infeasible) {
    r.scale[kPull] = 0.0;  // no pull toward the target while the arm cannot be held
  } else {
    L.add(best.qdd, best.tau, best.s);
    r.scale[kPull] = best.s;
    r.joint[kPull] = best.joint;
    r.kind[kPull] = best.kind;
    if (r.approach_cut < 1.0 && r.kind[kPull] == LimitKind::None) r.kind[kPull] = LimitKind::Approach;
  }
  if (bounded) r.approach_speed = -ap->r.dot(L.v);
  if (r.infeasible) tau = tau.cwiseMax(-lim.effort).cwiseMin(lim.effort);
}

#define HDRAC_LIMITS(N)                                                                                          \
  template struct JointLimitsN<N>;                                                                               \
  template ApproachN<N> approach_direction(const robot::ModelN<N>&, const robot::KinematicsN<N>&, int, double,   \
                                           const Vec6&, const robot::VecOf<N>&, bool) noexcept;                  \
  template double approach_bound(const JointLimitsN<N>&, const robot::VecOf<N>&, const ApproachN<N>&) noexcept; \
  template bool within_limits(const JointLimitsN<N>&, double, const robot::VecOf<N>&, const robot::VecOf<N>&,    \
                              const robot::VecOf<N>&) noexcept;                                                  \
  template void scale_to_limits(const JointLimitsN<N>&, double, const robot::VecOf<N>&, const robot::VecOf<N>&,  \
                                const robot::VecOf<N> (&)[kLimitParts], const robot::VecOf<N> (&)[kLimitParts],  \
                                robot::VecOf<N>&, robot::VecOf<N>&, LimitReport&, const ApproachN<N>*,           \
                                const PositionBoundN<N>*, const PartSolverN<N>*) noexcept;                       \
  template void position_bound(const JointLimitsN<N>&, double, const robot::VecOf<N>&, const robot::VecOf<N>&,   \
                               const robot::VecOf<N>&, const robot::MatOf<N>&, PositionBoundN<N>&) noexcept;     \
  template bool within_position(const PositionBoundN<N>&, double, const robot::VecOf<N>&,                        \
                                const robot::VecOf<N>&) noexcept;
HDRAC_LIMITS(6)
HDRAC_LIMITS(7)
#undef HDRAC_LIMITS

}  // namespace hdrac::control
