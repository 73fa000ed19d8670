// The SVD form of the damped laws, shared by the 6-joint law (law.cpp) and the N-joint one (arm_law.cpp).
#pragma once

#include <hdrac/control/controller.hpp>
#include <hdrac/control/damping.hpp>
#include <hdrac/control/law.hpp>

#include <algorithm>
#include <cmath>

namespace hdrac::control::detail {

// The law's damping and velocity-rate settings of one tick.
struct LawResult {
  double sigma_min = 0, rho = 0, rho_M = 0, rho_N = 0, rho_S5 = 0, rho_r = 0;
  bool singular = false;
};

inline double scheme_rho_r(Scheme s, double sigma_min, const ControllerConfig& c) {
  switch (s) {
    case Scheme::HDRAC: return velocity_damping_rate(sigma_min, c.period, c.delta);
    // DRRAC (31) read as damping the next-sample velocity qd + dt qdd*: HDRAC with rho_r = 1/dt everywhere.
    case Scheme::DRRAC: return 1.0 / c.period;
    case Scheme::RAC:
    case Scheme::DARAC: return 0.0;
  }
  return 0.0;
}

// svd / dlsm for an m x n task Jacobian with k = min(m, n) singular values:
//   qdd = sum_{i<k} [s_i/(s_i^2+r_i^2) (u_i^T a) - rho_r r_i^2/(s_i^2+r_i^2) (v_i^T qd)] v_i
//       - sum_{i>=k} rho_r0 (v_i^T qd) v_i        (the null space of a redundant task, sigma = 0)
// i.e. (23) with each direction's own rho (svd) or one rho (dlsm); RAC has r_i = 0, rho_r = 0. The null
// directions are degenerated at every q: r_i = rho(0), and rho_r0 = rho_r(sigma = 0) (1/dt in HDRAC and
// DRRAC, 0 in RAC and DARAC). The settings are fixed once per tick; solve() is linear in (a, rho_r qd), so
// the limit-aware law calls it once per part.
template <int m, int n = m>
struct SvdLaw {
  static constexpr int k = m < n ? m : n;
  using TaskVec = Eigen::Matrix<double, m, 1>;
  using Vec = Eigen::Matrix<double, n, 1>;
  using Svd = Eigen::JacobiSVD<Eigen::Matrix<double, m, n>>;
  const Svd& svd;
  LawResult r;
  double rho_i[n] = {};
  double rho_r_null = 0;  // rho_r0 of the null directions
  bool whole_n = false;   // controller.arrival_rate: rho_r takes the whole velocity along v_n (share 1)

  // active false (the dddlsm form, which only reports the singular values): no settings computed
  SvdLaw(const ControllerConfig& c, const Svd& svd_, bool active) : svd(svd_) {
    if (!active) return;
    const auto& s = svd.singularValues();
    r.sigma_min = s[k - 1];
    const bool damped = c.scheme != Scheme::RAC;
    const double rho_min = damped ? damping_factor(c.damping, c.damping_params, r.sigma_min) : 0.0;
    r.rho = r.rho_M = rho_min;
    r.rho_r = scheme_rho_r(c.scheme, r.sigma_min, c);
    whole_n = c.arrival_rate && c.scheme == Scheme::HDRAC;
    if (!damped && !(r.sigma_min >= kRacSingularTolerance)) r.singular = true;
    for (int i = 0; i < k; ++i)
      if (damped) rho_i[i] = c.variant == Variant::SVD ? damping_factor(c.damping, c.damping_params, s[i]) : rho_min;
    if (k < n) {
      for (int i = k; i < n; ++i) rho_i[i] = damped ? damping_factor(c.damping, c.damping_params, 0.0) : 0.0;
      rho_r_null = scheme_rho_r(c.scheme, 0.0, c);
    }
  }

  void solve(const TaskVec& a, const Vec& qd, double rho_r, Vec& qdd, double rho_r0 = 0.0) const {
    const auto& s = svd.singularValues();
    const auto& U = svd.matrixU();
    const auto& V = svd.matrixV();
    qdd.setZero();
    for (int i = 0; i < k; ++i) {
      const double share = whole_n && i == k - 1 ? 1.0 : damped_share(s[i], rho_i[i]);
      const double coef = damped_inverse(s[i], rho_i[i]) * U.col(i).dot(a) - rho_r * share * V.col(i).dot(qd);
      qdd += coef * V.col(i);
    }
    for (int i = k; i < n; ++i) qdd -= (rho_r0 * damped_share(0.0, rho_i[i]) * V.col(i).dot(qd)) * V.col(i);
  }
};

// controller.arrival_rate (HDRAC): rho_r in place of (29), the rate that removes the velocity along v_n (all of
// it: whole_n) by the time sigma_n would reach 0 at its present rate, dsigma/dt = g (v_n^T qd) with g = u_n^T J'(v_n) v_n (the
// first-order change of a simple singular value along v_n), at most 1/dt; 0 while sigma_n is not falling; 1/dt
// at sigma_n = 0. (29) when g is not finite.
inline double arrival_rho_r(double rho_r, double period, double sigma_n, double g, double vn_qd) {
  const double rate = g * vn_qd;
  if (!std::isfinite(rate)) return rho_r;
  if (!(sigma_n > 0.0)) return 1.0 / period;
  return rate < 0.0 ? std::min(1.0 / period, -rate / sigma_n) : 0.0;
}

inline void copy_singular_values(const double* s, int n, double (&out)[6]) {
  for (int i = 0; i < 6; ++i) out[i] = i < n ? s[i] : 0.0;
}

// The end of a law's tick: the settings into the diagnostics (rho_N, rho_S5 are the dddlsm form's own), the
// status, with parts qdd* as their sum, and on a bad status the brake -kd qd (with parts, all in the brake).
template <int N>
Status close_law(Status status, const LawResult& law, const ControllerConfig& c, const robot::VecOf<N>& qd,
                 robot::VecOf<N>& qdd, LawPartsN<N>* parts, DiagnosticsN<N>& d) {
  d.sigma_min = law.sigma_min;
  d.rho = law.rho;
  d.rho_M = law.rho_M;
  d.rho_N = law.rho_N;
  d.rho_S5 = law.rho_S5;
  d.rho_r = law.rho_r;

  if (law.singular) status = Status::Singular;
  if (parts) {
    for (const auto& p : parts->qdd) qdd += p;
    if (status == Status::Ok && !qdd.allFinite()) status = Status::NonFiniteOutput;
    if (status != Status::Ok) {  // brake: all of it in the brake part
      for (auto& p : parts->qdd) p.setZero();
      parts->qdd[kBrake] = -c.kd * qd;
    }
  } else if (status == Status::Ok && !qdd.allFinite()) {
    status = Status::NonFiniteOutput;
  }
  if (status != Status::Ok) qdd = -c.kd * qd;  // brake
  return status;
}

}  // namespace hdrac::control::detail
