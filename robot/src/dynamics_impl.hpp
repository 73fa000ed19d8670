// Recursive Newton-Euler in base-frame coordinates (Luh, Walker and Paul), the mass matrix column by
// column from it, and forward dynamics through an LDLT of M. Templates, instantiated per joint count in a
// unit of its own (dynamics.cpp, dynamics7.cpp), as kinematics_impl.hpp explains.
#pragma once

#include "hdrac/robot/model.hpp"

namespace hdrac::robot {
namespace {  // one copy per unit: each includes this once

template <int N>
VecOf<N> rnea(const ModelN<N>& m, const KinematicsN<N>& k, const VecOf<N>& qd, const VecOf<N>& qdd,
              const Vec3& gravity) {
  std::array<Vec3, N> w, alpha, a_com, com;
  Vec3 w_prev = Vec3::Zero(), alpha_prev = Vec3::Zero(), o_prev = Vec3::Zero();
  Vec3 a_prev = -gravity;  // the base accelerates upward: gravity without an explicit force per link
  for (int i = 0; i < N; ++i) {
    const Vec3 z = k.frame[i].R.col(2);
    const Vec3 o = k.frame[i].p;
    const Vec3 r = o - o_prev;
    const Vec3 a_o = a_prev + alpha_prev.cross(r) + w_prev.cross(w_prev.cross(r));
    alpha[i] = alpha_prev + z * qdd[i] + w_prev.cross(z * qd[i]);
    w[i] = w_prev + z * qd[i];
    com[i] = k.frame[i].apply(m.links[i].com);
    const Vec3 c = com[i] - o;
    a_com[i] = a_o + alpha[i].cross(c) + w[i].cross(w[i].cross(c));
    w_prev = w[i];
    alpha_prev = alpha[i];
    a_prev = a_o;
    o_prev = o;
  }
  VecOf<N> tau;
  Vec3 f_next = Vec3::Zero(), n_next = Vec3::Zero(), o_next = k.frame[N - 1].p;
  for (int i = N - 1; i >= 0; --i) {
    const Link& l = m.links[i];
    const Mat3& R = k.frame[i].R;
    const Mat3 I = R * l.inertia * R.transpose();
    const Vec3 o = k.frame[i].p;
    const Vec3 F = l.mass * a_com[i];
    const Vec3 Nt = I * alpha[i] + w[i].cross(I * w[i]);
    const Vec3 f = F + f_next;
    const Vec3 n = Nt + n_next + (com[i] - o).cross(F) + (o_next - o).cross(f_next);
    tau[i] = R.col(2).dot(n);
    f_next = f;
    n_next = n;
    o_next = o;
  }
  return tau;
}

}  // namespace

template <int N>
VecOf<N> inverse_dynamics(const ModelN<N>& m, const VecOf<N>& q, const VecOf<N>& qd, const VecOf<N>& qdd,
                          const Vec3& gravity) {
  KinematicsN<N> k;
  forward_kinematics(m, q, k);
  return rnea(m, k, qd, qdd, gravity);
}

template <int N>
VecOf<N> inverse_dynamics(const ModelN<N>& m, const KinematicsN<N>& k, const VecOf<N>& qd, const VecOf<N>& qdd,
                          const Vec3& gravity) {
  return rnea(m, k, qd, qdd, gravity);
}

template <int N>
void inverse_dynamics_parts(const ModelN<N>& m, const KinematicsN<N>& k, const VecOf<N>& qd, const Vec3& gravity,
                            const VecOf<N>* qdd, int n, VecOf<N>& f, VecOf<N>* Mqdd) {
  // What every pass shares: joint axes, link origins and centres of mass, inertias in the base frame.
  std::array<Vec3, N> z, r, c;
  std::array<Mat3, N> I;
  Vec3 o_prev = Vec3::Zero();
  for (int i = 0; i < N; ++i) {
    const Mat3& R = k.frame[i].R;
    z[i] = R.col(2);
    r[i] = k.frame[i].p - o_prev;
    c[i] = R * m.links[i].com;
    I[i] = R * m.links[i].inertia * R.transpose();
    o_prev = k.frame[i].p;
  }
  f = rnea(m, k, qd, VecOf<N>::Zero(), gravity);
  for (int p = 0; p < n; ++p) {
    std::array<Vec3, N> alpha, a_com;
    Vec3 alpha_prev = Vec3::Zero(), a_prev = Vec3::Zero();
    for (int i = 0; i < N; ++i) {
      const Vec3 a_o = a_prev + alpha_prev.cross(r[i]);
      alpha[i] = alpha_prev + z[i] * qdd[p][i];
      a_com[i] = a_o + alpha[i].cross(c[i]);
      alpha_prev = alpha[i];
      a_prev = a_o;
    }
    Vec3 f_next = Vec3::Zero(), n_next = Vec3::Zero(), r_next = Vec3::Zero();
    for (int i = N - 1; i >= 0; --i) {
      const Vec3 F = m.links[i].mass * a_com[i];
      const Vec3 fi = F + f_next;
      const Vec3 ni = I[i] * alpha[i] + n_next + c[i].cross(F) + r_next.cross(f_next);
      Mqdd[p][i] = z[i].dot(ni);
      f_next = fi;
      n_next = ni;
      r_next = r[i];
    }
  }
}

template <int N>
MatOf<N> mass_matrix(const ModelN<N>& m, const VecOf<N>& q) {
  KinematicsN<N> k;
  forward_kinematics(m, q, k);
  MatOf<N> M;
  for (int j = 0; j < N; ++j) M.col(j) = rnea<N>(m, k, VecOf<N>::Zero(), VecOf<N>::Unit(j), Vec3::Zero());
  return 0.5 * (M + M.transpose());  // exact symmetry; the columns agree to rounding
}

template <int N>
VecOf<N> forward_dynamics(const ModelN<N>& m, const VecOf<N>& q, const VecOf<N>& qd, const VecOf<N>& tau,
                          const Vec3& gravity) {
  KinematicsN<N> k;
  forward_kinematics(m, q, k);
  MatOf<N> M;
  for (int j = 0; j < N; ++j) M.col(j) = rnea<N>(m, k, VecOf<N>::Zero(), VecOf<N>::Unit(j), Vec3::Zero());
  const VecOf<N> f = rnea<N>(m, k, qd, VecOf<N>::Zero(), gravity);
  return Eigen::LDLT<MatOf<N>>(0.5 * (M + M.transpose())).solve(tau - f);
}

template <int N>
double kinetic_energy(const ModelN<N>& m, const VecOf<N>& q, const VecOf<N>& qd) {
  KinematicsN<N> k;
  forward_kinematics(m, q, k);
  double T = 0;
  Vec3 w = Vec3::Zero();
  for (int i = 0; i < N; ++i) {
    w += k.frame[i].R.col(2) * qd[i];
    Vec3 v = Vec3::Zero();  // velocity of the centre of mass: sum over joints up to i
    const Vec3 c = k.frame[i].apply(m.links[i].com);
    for (int j = 0; j <= i; ++j) v += (k.frame[j].R.col(2) * qd[j]).cross(c - k.frame[j].p);
    const Mat3 I = k.frame[i].R * m.links[i].inertia * k.frame[i].R.transpose();
    T += 0.5 * m.links[i].mass * v.squaredNorm() + 0.5 * w.dot(I * w);
  }
  return T;
}

template <int N>
double potential_energy(const ModelN<N>& m, const VecOf<N>& q, const Vec3& gravity) {
  KinematicsN<N> k;
  forward_kinematics(m, q, k);
  double V = 0;
  for (int i = 0; i < N; ++i) V -= m.links[i].mass * gravity.dot(k.frame[i].apply(m.links[i].com));
  return V;
}

}  // namespace hdrac::robot

// Explicit instantiation of every routine above for N joints (one use per unit).
#define HDRAC_DYNAMICS(N)                                                                                       \
  template VecOf<N> inverse_dynamics<N>(const ModelN<N>&, const VecOf<N>&, const VecOf<N>&, const VecOf<N>&,    \
                                        const Vec3&);                                                          \
  template VecOf<N> inverse_dynamics<N>(const ModelN<N>&, const KinematicsN<N>&, const VecOf<N>&, const VecOf<N>&, \
                                        const Vec3&);                                                          \
  template void inverse_dynamics_parts<N>(const ModelN<N>&, const KinematicsN<N>&, const VecOf<N>&, const Vec3&,    \
                                          const VecOf<N>*, int, VecOf<N>&, VecOf<N>*);                         \
  template MatOf<N> mass_matrix<N>(const ModelN<N>&, const VecOf<N>&);                                          \
  template VecOf<N> forward_dynamics<N>(const ModelN<N>&, const VecOf<N>&, const VecOf<N>&, const VecOf<N>&,    \
                                        const Vec3&);                                                          \
  template double kinetic_energy<N>(const ModelN<N>&, const VecOf<N>&, const VecOf<N>&);                        \
  template double potential_energy<N>(const ModelN<N>&, const VecOf<N>&, const Vec3&);
