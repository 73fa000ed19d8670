#include <cmath>

#include "hdrac/robot/model.hpp"

namespace hdrac::robot {
namespace {

Mat3 rot_z(double a) {
  const double c = std::cos(a), s = std::sin(a);
  Mat3 R;
  R << c, -s, 0, s, c, 0, 0, 0, 1;
  return R;
}

// Angular velocity, angular acceleration and origin acceleration of every link with qdd = 0.
void velocity_product_terms(const Kinematics& k, const Vec6& qd, std::array<Vec3, kDof>& w,
                            std::array<Vec3, kDof>& alpha, std::array<Vec3, kDof>& a_origin) {
  Vec3 w_prev = Vec3::Zero(), alpha_prev = Vec3::Zero(), a_prev = Vec3::Zero(), o_prev = Vec3::Zero();
  for (int i = 0; i < kDof; ++i) {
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

void forward_kinematics(const Model& m, const Vec6& q, Kinematics& k) {
  Pose t;
  for (int i = 0; i < kDof; ++i) {
    t = t * m.joints[i].origin;
    t.R = t.R * rot_z(q[i]);
    k.frame[i] = t;
  }
  k.tool = k.frame[kDof - 1] * m.tool;
  k.wrist_center = k.frame[m.wrist_frame].p;
}

void tool_jacobian(const Model&, const Kinematics& k, Mat6& J) {
  for (int i = 0; i < kDof; ++i) {
    const Vec3 z = k.frame[i].R.col(2);
    J.block<3, 1>(0, i) = z.cross(k.tool.p - k.frame[i].p);
    J.block<3, 1>(3, i) = z;
  }
}

void wrist_jacobian(const Model& m, const Kinematics& k, Mat36& Jw) {
  for (int i = 0; i < kDof; ++i)
    Jw.col(i) = i < m.wrist_frame ? Vec3(k.frame[i].R.col(2).cross(k.wrist_center - k.frame[i].p)) : Vec3::Zero();
}

void tool_jdot_qdot(const Model&, const Kinematics& k, const Vec6& qd, Vec6& out) {
  std::array<Vec3, kDof> w, alpha, a;
  velocity_product_terms(k, qd, w, alpha, a);
  const int last = kDof - 1;
  const Vec3 r = k.tool.p - k.frame[last].p;
  out.head<3>() = a[last] + alpha[last].cross(r) + w[last].cross(w[last].cross(r));
  out.tail<3>() = alpha[last];
}

void wrist_jdot_qdot(const Model& m, const Kinematics& k, const Vec6& qd, Vec3& out) {
  std::array<Vec3, kDof> w, alpha, a;
  velocity_product_terms(k, qd, w, alpha, a);
  out = a[m.wrist_frame];
}

void jacobian_s(const Kinematics& k, const Mat6& J, Mat6& Js) {
  Js.topRows<3>() = k.frame[2].R.transpose() * J.topRows<3>();
  Js.bottomRows<3>() = k.frame[4].R.transpose() * J.bottomRows<3>();
}

Eigen::Vector4d quaternion_from_rotation(const Mat3& R) {
  Eigen::Quaterniond q(R);
  q.normalize();
  if (q.w() < 0) q.coeffs() = -q.coeffs();
  return {q.w(), q.x(), q.y(), q.z()};
}

Mat3 rotation_from_quaternion(const Eigen::Vector4d& wxyz) {
  return Eigen::Quaterniond(wxyz[0], wxyz[1], wxyz[2], wxyz[3]).normalized().toRotationMatrix();
}

}  // namespace hdrac::robot
