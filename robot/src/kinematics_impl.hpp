// The kinematics templates, included by the one .cpp per joint count that instantiates them: each size is
// compiled in a unit of its own, so the 6-joint code is optimized as if it were alone (GCC inlines less in a
// unit that also holds the 7-joint instantiation: forward kinematics was 4 % slower that way).
#pragma once

#include <cmath>

#include "hdrac/robot/model.hpp"

namespace hdrac::robot {
namespace {  // one copy per unit: each includes this once

Mat3 rot_z(double a) {
  const double c = std::cos(a), s = std::sin(a);
  Mat3 R;
  R << c, -s, 0, s, c, 0, 0, 0, 1;
  return R;
}

// Angular velocity, angular acceleration and origin acceleration of every link with qdd = 0.
template <int N>
void velocity_product_terms(const KinematicsN<N>& k, const VecOf<N>& qd, std::array<Vec3, N>& w,
                            std::array<Vec3, N>& alpha, std::array<Vec3, N>& a_origin) {
  Vec3 w_prev = Vec3::Zero(), alpha_prev = Vec3::Zero(), a_prev = Vec3::Zero(), o_prev = Vec3::Zero();
  for (int i = 0; i < N; ++i) {
    const Vec3 z = k.frame[i].R.col(2);
    const Vec3 r = k.frame[i].p - o_prev;
    a_origin[i] = a_prev + alpha_prev.cross(r) + w_prev.cross(w_prev.cross(r));
    alpha[i] = alpha_prev + w_prev.cross(z * qd[i]);
    w[i] = w_prev + z * qd[i];
    w_prev = w[i];
    alpha_prev = alpha[i];
    a_prev = a_origin[i];
    o_prev = k.frame[i].p;
  }
}

}  // namespace

template <int N>
void forward_kinematics(const ModelN<N>& m, const VecOf<N>& q, KinematicsN<N>& k) {
  Pose t;
  for (int i = 0; i < N; ++i) {
    t = t * m.joints[i].origin;
    t.R = t.R * rot_z(q[i]);
    k.frame[i] = t;
  }
  k.tool = k.frame[N - 1] * m.tool;
  k.wrist_center = k.frame[m.wrist_frame].p;
}

template <int N>
void tool_jacobian(const ModelN<N>&, const KinematicsN<N>& k, JacobianOf<N>& J) {
  for (int i = 0; i < N; ++i) {
    const Vec3 z = k.frame[i].R.col(2);
    J.template block<3, 1>(0, i) = z.cross(k.tool.p - k.frame[i].p);
    J.template block<3, 1>(3, i) = z;
  }
}

template <int N>
void wrist_jacobian(const ModelN<N>& m, const KinematicsN<N>& k, PointJacobianOf<N>& Jw) {
  for (int i = 0; i < N; ++i)
    Jw.col(i) = i < m.wrist_frame ? Vec3(k.frame[i].R.col(2).cross(k.wrist_center - k.frame[i].p)) : Vec3::Zero();
}

template <int N>
void tool_jdot_qdot(const ModelN<N>&, const KinematicsN<N>& k, const VecOf<N>& qd, Vec6& out) {
  std::array<Vec3, N> w, alpha, a;
  velocity_product_terms<N>(k, qd, w, alpha, a);
  const int last = N - 1;
  const Vec3 r = k.tool.p - k.frame[last].p;
  out.head<3>() = a[last] + alpha[last].cross(r) + w[last].cross(w[last].cross(r));
  out.tail<3>() = alpha[last];
}

template <int N>
void wrist_jdot_qdot(const ModelN<N>& m, const KinematicsN<N>& k, const VecOf<N>& qd, Vec3& out) {
  std::array<Vec3, N> w, alpha, a;
  velocity_product_terms<N>(k, qd, w, alpha, a);
  out = a[m.wrist_frame];
}

}  // namespace hdrac::robot

// Explicit instantiation of every routine above for N joints (one use per unit).
#define HDRAC_KINEMATICS(N)                                                                           \
  template void forward_kinematics<N>(const ModelN<N>&, const VecOf<N>&, KinematicsN<N>&);            \
  template void tool_jacobian<N>(const ModelN<N>&, const KinematicsN<N>&, JacobianOf<N>&);            \
  template void wrist_jacobian<N>(const ModelN<N>&, const KinematicsN<N>&, PointJacobianOf<N>&);      \
  template void tool_jdot_qdot<N>(const ModelN<N>&, const KinematicsN<N>&, const VecOf<N>&, Vec6&);   \
  template void wrist_jdot_qdot<N>(const ModelN<N>&, const KinematicsN<N>&, const VecOf<N>&, Vec3&);
