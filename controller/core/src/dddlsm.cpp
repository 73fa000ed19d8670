#include <hdrac/control/dddlsm.hpp>
#include <hdrac/control/damping.hpp>

#include <cmath>

namespace hdrac::control {
namespace {

struct Trig {
  double S2, C2, S3, C3, S23, C23, S4, C4, S5, C5;
  explicit Trig(const robot::Vec6& q)
      : S2(std::sin(q[1])), C2(std::cos(q[1])), S3(std::sin(q[2])), C3(std::cos(q[2])),
        S23(std::sin(q[1] + q[2])), C23(std::cos(q[1] + q[2])), S4(std::sin(q[3])), C4(std::cos(q[3])),
        S5(std::sin(q[4])), C5(std::cos(q[4])) {}
};

// Steps III-IV for the wrist centre: (47)-(49) from w_hat (Step II's first three rows).
void arm_solve(const robot::PumaGeometry& g, const Trig& t, const robot::Vec3& w_hat, const DirectionDamping& rho,
               double xi[3]) {
  const double b3 = g.b3, b4 = g.b4, d4 = g.d4, d23 = g.d2 - g.d3;
  const double w1 = d4 * w_hat[0] - b4 * w_hat[1];
  const double w2 = b4 * w_hat[0] + d4 * w_hat[1];
  const double w3 = w_hat[2];
  const double N = t.S23 * d4 - t.C23 * b4 + t.C2 * b3;
  const double M = b3 * (t.C3 * d4 + t.S3 * b4);
  const double L2 = b4 * b4 + d4 * d4;
  xi[0] = damped_inverse(N, rho.rho_N) * w3;
  xi[1] = damped_inverse(M, rho.rho_M) * (w2 - (d4 * t.S23 - b4 * t.C23) * d23 * xi[0]);
  xi[2] = (w1 + (d4 * t.C23 + b4 * t.S23) * d23 * xi[0] - (b3 * (t.S3 * d4 - t.C3 * b4) + L2) * xi[1]) / L2;
}

}  // namespace

void dddlsm_solve_position(const robot::PumaGeometry& g, const robot::Vec6& q, const robot::Vec3& abar,
                           const DirectionDamping& rho, robot::Vec3& xi) {
  const Trig t(q);
  double x[3];
  arm_solve(g, t, abar, rho, x);
  xi << x[0], x[1], x[2];
}

void dddlsm_solve_pose(const robot::PumaGeometry& g, const robot::Vec6& q, const robot::Vec6& abar,
                       const DirectionDamping& rho, robot::Vec6& xi) {
  const Trig t(q);
  const double h7 = g.h7;
  const double w4 = abar[3], w5 = abar[4], w6 = abar[5];
  // Step II: rows that cancel the h7 terms of Step I's upper-right block.
  const robot::Vec3 w_hat(abar[0] - t.S4 * h7 * w4 - t.C4 * t.C5 * h7 * w6, abar[1] - t.S5 * h7 * w6,
                          abar[2] + t.C4 * h7 * w4 - t.S4 * t.C5 * h7 * w6);
  double x[3];
  arm_solve(g, t, w_hat, rho, x);
  const double x23 = x[1] + x[2];
  const double x4 =
      damped_inverse(t.S5, rho.rho_S5) * (-w4 - (t.S23 * t.C4 * t.C5 + t.C23 * t.S5) * x[0] + t.S4 * t.C5 * x23);
  const double x5 = w6 - t.S23 * t.S4 * x[0] - t.C4 * x23;
  const double x6 = -w5 + (t.S23 * t.C4 * t.S5 - t.C23 * t.C5) * x[0] - t.S4 * t.S5 * x23 - t.C5 * x4;
  xi << x[0], x[1], x[2], x4, x5, x6;
}

}  // namespace hdrac::control
