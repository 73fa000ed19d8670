#include "part_resolve.hpp"

#include <hdrac/control/damping.hpp>

#include "svd_law.hpp"

#include <algorithm>

namespace hdrac::control {
namespace {

// The brake's rho_r for the reduced Jacobian's smallest singular value sigma_k (u_k, v_k; qd on the free
// joints): the law's rate (svd_law.hpp) with sigma_k for sigma_n.
template <int m, int N>
double reduced_rho_r(const PartResolveContext<N>& x, double sigma_k, const Eigen::Matrix<double, m, 1>& u_k,
                     const robot::VecOf<N>& v_k, const robot::VecOf<N>& qd) {
  const ControllerConfig& c = x.c;
  const double rho_r = detail::scheme_rho_r(c.scheme, sigma_k, c);
  if (!(c.arrival_rate && c.scheme == Scheme::HDRAC)) return rho_r;
  double g;
  if (m == 3 && x.wrist) {
    robot::Vec3 jv;
    robot::wrist_jdot_qdot(x.m, x.k, v_k, jv);
    g = u_k.template head<3>().dot(jv);
  } else {
    Vec6 jv;
    robot::tool_jdot_qdot(x.m, x.k, v_k, jv);
    g = u_k.dot(jv.template head<m>());
  }
  return detail::arrival_rho_r(rho_r, c.period, sigma_k, g, v_k.dot(qd));
}

// The solve of svd_law.hpp on J with the fixed joints' columns taken out: k = min(m, free joints) task
// directions, the rest null; qd read on the free joints only.
template <int m, int N>
bool solve_free(const PartResolveContext<N>& x, const Eigen::Matrix<double, m, N>& J,
                const Eigen::Matrix<double, m, 1>& a, bool brake, double rho_r0,
                const typename PartSolverN<N>::Mask& fixed, const robot::VecOf<N>& fixed_qdd, robot::VecOf<N>& out) {
  const ControllerConfig& c = x.c;
  Eigen::Matrix<double, m, N> Jf = J;
  robot::VecOf<N> qd = x.qd;
  int free = 0;
  for (int i = 0; i < N; ++i) {
    if (fixed[i] || !(J.col(i).squaredNorm() > 0.0)) {
      Jf.col(i).setZero();
      qd[i] = 0.0;
    } else {
      ++free;
    }
  }
  const Eigen::Matrix<double, m, 1> rhs = a - (J - Jf) * fixed_qdd;
  out.setZero();
  if (free > 0) {
    const Eigen::JacobiSVD<Eigen::Matrix<double, m, N>> svd(Jf, Eigen::ComputeFullU | Eigen::ComputeFullV);
    const auto& s = svd.singularValues();
    const auto& U = svd.matrixU();
    const auto& V = svd.matrixV();
    const int k = std::min(m, free);
    const bool damped = c.scheme != Scheme::RAC;
    if (!damped && !(s[k - 1] >= kRacSingularTolerance)) return false;
    const double rho_min = damped ? damping_factor(c.damping, c.damping_params, s[k - 1]) : 0.0;
    const double rho_null = damped ? damping_factor(c.damping, c.damping_params, 0.0) : 0.0;
    const bool whole_n = c.arrival_rate && c.scheme == Scheme::HDRAC;
    const double rate = brake ? reduced_rho_r<m, N>(x, s[k - 1], U.col(k - 1), V.col(k - 1), qd) : 0.0;
    for (int i = 0; i < k; ++i) {
      const double rho =
          damped && c.variant == Variant::SVD ? damping_factor(c.damping, c.damping_params, s[i]) : rho_min;
      const double share = whole_n && i == k - 1 ? 1.0 : damped_share(s[i], rho);
      out += (damped_inverse(s[i], rho) * U.col(i).dot(rhs) - rate * share * V.col(i).dot(qd)) * V.col(i);
    }
    if (rho_r0 != 0.0)
      for (int i = k; i < N; ++i) out -= (rho_r0 * damped_share(0.0, rho_null) * V.col(i).dot(qd)) * V.col(i);
  }
  for (int i = 0; i < N; ++i)
    if (fixed[i]) out[i] = fixed_qdd[i];
  return true;
}

}  // namespace

template <int N>
bool resolve_without(const void* ctx, int part, const typename PartSolverN<N>::Mask& fixed,
                     const robot::VecOf<N>& fixed_qdd, robot::VecOf<N>& qdd) noexcept {
  const auto& x = *static_cast<const PartResolveContext<N>*>(ctx);
  if (part != kBrake && part != kPull) return false;
  const bool brake = part == kBrake;
  const double rho_r0 = brake ? x.parts.rho_r0 : 0.0;
  const Vec6& a = x.parts.a_task[part];
  if (x.parts.task_dof == 6) return solve_free<6, N>(x, x.parts.J, a, brake, rho_r0, fixed, fixed_qdd, qdd);
  const Eigen::Matrix<double, 3, N> J = x.parts.J.template topRows<3>();
  return solve_free<3, N>(x, J, Vec3(a.head<3>()), brake, rho_r0, fixed, fixed_qdd, qdd);
}

template bool resolve_without<6>(const void*, int, const PartSolverN<6>::Mask&, const robot::Vec6&,
                                 robot::Vec6&) noexcept;
template bool resolve_without<7>(const void*, int, const PartSolverN<7>::Mask&, const robot::Vec7&,
                                 robot::Vec7&) noexcept;

}  // namespace hdrac::control
