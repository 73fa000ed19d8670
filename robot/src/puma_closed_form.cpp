// Closed forms of the PUMA 560 in the frames of Figure 3: singularity parameters (40)-(42), Table I Step I,
// and inverse kinematics.
#include <algorithm>
#include <cmath>

#include "hdrac/robot/model.hpp"

namespace hdrac::robot {

Singularity singularity(const PumaGeometry& g, const Vec6& q) {
  const double C2 = std::cos(q[1]), C3 = std::cos(q[2]), S3 = std::sin(q[2]);
  const double S23 = std::sin(q[1] + q[2]), C23 = std::cos(q[1] + q[2]);
  Singularity s;
  s.M = g.b3 * (C3 * g.d4 + S3 * g.b4);
  s.N = S23 * g.d4 - C23 * g.b4 + C2 * g.b3;  // Table I's sign of C23 b4; eq. (41) prints +
  s.S5 = std::sin(q[4]);
  return s;
}

void jacobian_s_closed_form(const PumaGeometry& g, const Vec6& q, Mat6& Js) {
  const double C2 = std::cos(q[1]), S3 = std::sin(q[2]), C3 = std::cos(q[2]);
  const double S23 = std::sin(q[1] + q[2]), C23 = std::cos(q[1] + q[2]);
  const double S4 = std::sin(q[3]), C4 = std::cos(q[3]), S5 = std::sin(q[4]), C5 = std::cos(q[4]);
  const double h7 = g.h7, e = g.d2 - g.d3;
  const double J31 = C23 * (C4 * S5 * h7 - g.b4) + S23 * (C5 * h7 + g.d4) + C2 * g.b3;
  Js << -C23 * (e + S4 * S5 * h7), S3 * g.b3 + C5 * h7 + g.d4, C5 * h7 + g.d4, -S4 * S5 * h7, C4 * C5 * h7, 0,
      S23 * (e + S4 * S5 * h7), C3 * g.b3 + C4 * S5 * h7 - g.b4, C4 * S5 * h7 - g.b4, 0, S5 * h7, 0,
      J31, 0, 0, C4 * S5 * h7, S4 * C5 * h7, 0,
      -S23 * C4 * C5 - C23 * S5, S4 * C5, S4 * C5, -S5, 0, 0,
      S23 * C4 * S5 - C23 * C5, -S4 * S5, -S4 * S5, -C5, 0, -1,
      S23 * S4, C4, C4, 0, 1, 0;
}

bool wrist_ik(const PumaGeometry& g, const Vec3& wc, int arm, int elbow, double& q1, double& q2, double& q3) {
  if (!g.valid) return false;
  // In frame 1 the wrist centre is (N, d2 - d3, z) with N = b3 C2 + L sin(psi), z = -b3 S2 + L cos(psi),
  // L = |(b4, d4)|, psi = q2 + q3 - phi, phi = atan2(b4, d4).
  const double e = g.d2 - g.d3;
  const double r2 = wc.x() * wc.x() + wc.y() * wc.y();
  if (r2 < e * e * (1 - 1e-12)) return false;  // inside the N = 0 circle; its rim itself is reachable
  const double N = (arm < 0 ? -1.0 : 1.0) * std::sqrt(std::max(0.0, r2 - e * e));
  q1 = std::atan2(wc.y(), wc.x()) - std::atan2(e, N);
  const double L = std::hypot(g.b4, g.d4), phi = std::atan2(g.b4, g.d4);
  const double c = (N * N + wc.z() * wc.z() - g.b3 * g.b3 - L * L) / (2 * g.b3 * L);
  if (c > 1.0 || c < -1.0) return false;
  const double rel = (elbow < 0 ? -1.0 : 1.0) * std::acos(c);  // M = b3 L sin(rel): elbow up <=> M > 0
  const double a1 = std::atan2(wc.z(), N) - std::atan2(L * std::sin(rel), g.b3 + L * std::cos(rel));
  q2 = -a1;
  q3 = M_PI / 2 + phi - rel;
  q1 = std::remainder(q1, 2 * M_PI);
  q2 = std::remainder(q2, 2 * M_PI);
  q3 = std::remainder(q3, 2 * M_PI);
  return true;
}

bool pose_ik(const Model& m, const Pose& tool, int arm, int elbow, int wrist, Vec6& q) {
  const PumaGeometry& g = m.puma;
  if (!g.valid) return false;
  Pose f6;  // frame 6 from the tool pose: tool = f6 * m.tool
  f6.R = tool.R * m.tool.R.transpose();
  f6.p = tool.p - f6.R * m.tool.p;
  double q1, q2, q3;
  if (!wrist_ik(g, f6.p, arm, elbow, q1, q2, q3)) return false;
  Vec6 qa;
  qa << q1, q2, q3, 0, 0, 0;
  Kinematics k;
  forward_kinematics(m, qa, k);
  const Mat3 Rx90 = Eigen::AngleAxisd(M_PI / 2, Vec3::UnitX()).toRotationMatrix();
  const Mat3 A = Rx90.transpose() * k.frame[2].R.transpose() * f6.R;  // = Rz(q4) Ry(q5) Rz(q6)
  const double s = wrist < 0 ? -1.0 : 1.0;
  const double s5 = std::hypot(A(0, 2), A(1, 2));
  double q4, q5, q6;
  if (s5 < 1e-12) {
    q5 = A(2, 2) > 0 ? 0.0 : M_PI;
    q4 = 0.0;
    const Mat3 B = Eigen::AngleAxisd(q5, Vec3::UnitY()).toRotationMatrix().transpose() * A;  // = Rz(q6)
    q6 = std::atan2(B(1, 0), B(0, 0));
  } else {
    q5 = std::atan2(s * s5, A(2, 2));
    q4 = std::atan2(s * A(1, 2), s * A(0, 2));
    q6 = std::atan2(s * A(2, 1), -s * A(2, 0));
  }
  q << q1, q2, q3, q4, q5, q6;
  return true;
}

}  // namespace hdrac::robot
