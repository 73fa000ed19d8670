#include <hdrac/control/singular.hpp>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>

namespace hdrac::control {
namespace {

using robot::Mat3;
using robot::Vec3;

// A unit vector spanning the null space of the symmetric B (rank <= 2): the longest cross product of two of
// its rows; e_3 when B is 0 (every direction is null).
Vec3 null_vector(const Mat3& B) {
  const Vec3 r0 = B.row(0), r1 = B.row(1), r2 = B.row(2);
  const Vec3 c[3] = {r0.cross(r1), r0.cross(r2), r1.cross(r2)};
  int best = 0;
  double n2 = c[0].squaredNorm();
  for (int i = 1; i < 3; ++i)
    if (c[i].squaredNorm() > n2) {
      n2 = c[i].squaredNorm();
      best = i;
    }
  if (!(n2 > 0)) return Vec3::UnitZ();
  return c[best] / std::sqrt(n2);
}

// The two smallest singular values of J, given orthonormal a, b spanning (to rounding) the invariant subspace
// of J^T J that belongs to them and |det J| / (the product of the other singular values) = rest: from the 2x2
// Gram matrix of J [a b], whose entries are of the order of those two singular values (so that the larger
// keeps the relative accuracy eps sigma_max / sigma), the smaller as rest / the larger. v_lo: the right
// singular vector of the smaller.
template <int n>
void smallest_pair(const Eigen::Matrix<double, n, n>& J, const Eigen::Matrix<double, n, 1>& a,
                   const Eigen::Matrix<double, n, 1>& b, double rest, double& s_hi, double& s_lo,
                   Eigen::Matrix<double, n, 1>& v_lo) {
  const Eigen::Matrix<double, n, 1> Ja = J * a, Jb = J * b;
  const double g00 = Ja.squaredNorm(), g11 = Jb.squaredNorm(), g01 = Ja.dot(Jb);
  const double h = 0.5 * (g00 - g11);
  const double l_hi = 0.5 * (g00 + g11) + std::sqrt(h * h + g01 * g01);
  s_hi = std::sqrt(l_hi);
  s_lo = s_hi > 0 ? std::min(rest / s_hi, s_hi) : 0.0;
  // the Gram matrix's eigenvector of its smaller eigenvalue, g00 + g11 - l_hi: (g01, l - g00) or (l - g11, g01)
  const double l_lo = g00 + g11 - l_hi;
  const double y0a = g01, y1a = l_lo - g00, y0b = l_lo - g11, y1b = g01;
  double y0 = y0a, y1 = y1a;
  if (y0b * y0b + y1b * y1b > y0a * y0a + y1a * y1a) {
    y0 = y0b;
    y1 = y1b;
  }
  const double yn = std::sqrt(y0 * y0 + y1 * y1);
  v_lo = yn > 0 ? Eigen::Matrix<double, n, 1>((y0 / yn) * a + (y1 / yn) * b) : b;
}

}  // namespace

void singular_values_3x3(const Mat3& J, double abs_det, Vec3& s, Vec3* u_n, Vec3* v_n) noexcept {
  const Mat3 A = J.transpose() * J;
  // the largest eigenvalue of A: the trigonometric solution on A - qI (Smith 1961), to eps |A|; its
  // eigenvector, to eps |A| / (its gap to the next)
  const double q = A.trace() / 3.0;
  Mat3 B = A;
  B.diagonal().array() -= q;
  const double p2 = (B.diagonal().squaredNorm() + 2.0 * (A(0, 1) * A(0, 1) + A(0, 2) * A(0, 2) + A(1, 2) * A(1, 2))) / 6.0;
  double l1 = q;
  if (p2 > 0) {
    const double p = std::sqrt(p2);
    const double r = std::clamp(0.5 * (B / p).determinant(), -1.0, 1.0);
    l1 = q + 2.0 * p * std::cos(std::acos(r) / 3.0);
  }
  s[0] = std::sqrt(std::max(l1, 0.0));
  Mat3 A1 = A;
  A1.diagonal().array() -= l1;
  const Vec3 v1 = null_vector(A1);
  // an orthonormal basis of v1's complement
  int k = 0;
  for (int i = 1; i < 3; ++i)
    if (std::fabs(v1[i]) < std::fabs(v1[k])) k = i;
  const Vec3 a = v1.cross(Vec3::Unit(k)).normalized(), b = v1.cross(a);
  Vec3 v;
  smallest_pair<3>(J, a, b, s[0] > 0 ? abs_det / s[0] : 0.0, s[1], s[2], v);
  if (!u_n || !v_n) return;
  const Vec3 Jv = J * v;
  const double n = Jv.norm();
  *v_n = v;
  *u_n = n > 0 ? Vec3(Jv / n) : null_vector(J * J.transpose());
}

void smallest_singular_6x6(const robot::Mat6& J, double abs_det, double& sigma_n, robot::Vec6& u_n,
                           robot::Vec6& v_n) noexcept {
  const Eigen::SelfAdjointEigenSolver<robot::Mat6> es(J.transpose() * J);
  const auto& l = es.eigenvalues();  // ascending
  double prod = 1.0;
  for (int i = 2; i < 6; ++i) prod *= std::sqrt(std::max(l[i], 0.0));
  double s5;
  smallest_pair<6>(J, es.eigenvectors().col(1), es.eigenvectors().col(0), prod > 0 ? abs_det / prod : 0.0, s5,
                   sigma_n, v_n);
  const robot::Vec6 Jv = J * v_n;
  const double n = Jv.norm();
  u_n = n > 0 ? robot::Vec6(Jv / n) : robot::Vec6::Zero();
}

}  // namespace hdrac::control
