#include <hdrac/control/singular.hpp>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <limits>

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

namespace {

using robot::Mat6;
using robot::Vec6;

// sigma_1 ... sigma_5 of J from its unit approximate smallest right singular vector x: the product of the
// singular values of J on x's orthogonal complement (the first five columns of the reflector that takes e_6
// to x), as the product of the diagonal of their modified Gram-Schmidt R. Exact when x is; wrong by the
// square of x's angle otherwise (J maps the two complements to orthogonal spaces).
double complement_product(const Mat6& J, const Vec6& x) {
  Vec6 w = x;
  w[5] += x[5] < 0 ? -1.0 : 1.0;  // H = I - 2 w w^T / w^T w, H e_6 = -+x
  const Vec6 Jw = J * w;
  Eigen::Matrix<double, 6, 5> P = J.leftCols<5>() - (2.0 / w.squaredNorm()) * Jw * w.head<5>().transpose();
  double prod = 1.0;
  for (int i = 0; i < 5; ++i) {
    const double r = P.col(i).norm();
    prod *= r;
    if (!(r > 0)) return 0.0;
    P.col(i) /= r;
    for (int j = i + 1; j < 5; ++j) P.col(j) -= P.col(i).dot(P.col(j)) * P.col(i);
  }
  return prod;
}

// The number of eigenvalues of the symmetric A below 0 by Sylvester's law of inertia (the signs of an
// unpivoted LDL^T's pivots); -1 when a pivot is not clearly away from 0 (|d| <= tiny) and the count is unsure.
int negative_eigenvalues(Mat6 A, double tiny) {
  int neg = 0;
  #pragma GCC unroll 6
  for (int k = 0; k < 6; ++k) {
    const double d = A(k, k);
    if (!(std::fabs(d) > tiny)) return -1;
    neg += d < 0;
    #pragma GCC unroll 6
    for (int i = k + 1; i < 6; ++i) {
      const double l = A(i, k) / d;
      #pragma GCC unroll 6
      for (int j = k + 1; j <= i; ++j) A(i, j) -= l * A(j, k);
    }
  }
  return neg;
}

// PA = LU of a 6x6 by partial pivoting, L unit lower and U in a, p the row order. A pivot below tiny in
// magnitude becomes +-tiny, so that a solve with a singular A stays finite (inverse iteration wants the
// direction of its result, which such a pivot does not spoil).
struct Lu6 {
  Mat6 a;
  int p[6];
  Lu6(const Mat6& A, double tiny) : a(A) {
    #pragma GCC unroll 6
    for (int k = 0; k < 6; ++k) {
      int m = k;
      #pragma GCC unroll 6
      for (int i = k + 1; i < 6; ++i)
        if (std::fabs(a(i, k)) > std::fabs(a(m, k))) m = i;
      p[k] = m;
      if (m != k) a.row(k).swap(a.row(m));
      if (!(std::fabs(a(k, k)) >= tiny)) a(k, k) = a(k, k) < 0 ? -tiny : tiny;
      const double inv = 1.0 / a(k, k);
      #pragma GCC unroll 6
      for (int i = k + 1; i < 6; ++i) a(i, k) *= inv;
      #pragma GCC unroll 6
      for (int j = k + 1; j < 6; ++j)
        #pragma GCC unroll 6
        for (int i = k + 1; i < 6; ++i) a(i, j) -= a(i, k) * a(k, j);
    }
  }
  Vec6 solve(Vec6 b) const {  // A x = b
    #pragma GCC unroll 6
    for (int k = 0; k < 6; ++k) std::swap(b[k], b[p[k]]);
    #pragma GCC unroll 6
    for (int k = 0; k < 6; ++k)
      #pragma GCC unroll 6
      for (int i = k + 1; i < 6; ++i) b[i] -= a(i, k) * b[k];
    #pragma GCC unroll 6
    for (int k = 5; k >= 0; --k) {
      b[k] /= a(k, k);
      #pragma GCC unroll 6
      for (int i = 0; i < k; ++i) b[i] -= a(i, k) * b[k];
    }
    return b;
  }
  Vec6 solve_transposed(Vec6 b) const {  // A^T x = b: U^T L^T P x = b
    #pragma GCC unroll 6
    for (int k = 0; k < 6; ++k) {
      #pragma GCC unroll 6
      for (int i = 0; i < k; ++i) b[k] -= a(i, k) * b[i];
      b[k] /= a(k, k);
    }
    #pragma GCC unroll 6
    for (int k = 5; k >= 0; --k)
      #pragma GCC unroll 6
      for (int i = k + 1; i < 6; ++i) b[k] -= a(i, k) * b[i];
    #pragma GCC unroll 6
    for (int k = 5; k >= 0; --k) std::swap(b[k], b[p[k]]);
    return b;
  }
  Vec6 normal_step(const Vec6& x) const {  // (A^T A)^-1 x, normalized
    const Vec6 y = solve(solve_transposed(x));
    return y / y.norm();
  }
};

}  // namespace

bool smallest_singular_6x6_direct(const Mat6& J, double abs_det, double& sigma_n, Vec6& u_n,
                                  Vec6& v_n) noexcept {
  constexpr double eps = std::numeric_limits<double>::epsilon();
  const Mat6 G = J.transpose() * J;
  const double scale = G.trace();  // >= lambda_max
  if (!(scale > 0) || !std::isfinite(scale)) return false;
  // inverse iteration on J^T J through J's own LU (backward stable: a step's error lies along the smallest
  // directions, however near singular J is), on a pair of vectors, then the smaller Ritz vector of the pair
  const Lu6 lu(J, eps * std::sqrt(scale));
  Vec6 a = Vec6::Constant(1.0 / std::sqrt(6.0)), b;
  b << 1, -1, 1, -1, 1, -1;
  b /= std::sqrt(6.0);
  for (int it = 0; it < kInverseSteps; ++it) {
    a = lu.normal_step(a);
    b = lu.normal_step(b);
    b -= a.dot(b) * a;
    b /= b.norm();
  }
  double s5_unused, s6_unused;
  Vec6 x;
  smallest_pair<6>(J, a, b, 0.0, s5_unused, s6_unused, x);
  // Rayleigh-quotient steps on J^T J - mu I (cubic convergence to the eigenvalue the pair led nearest), then
  // one more inverse step through J's LU, which takes off the rounding of J^T J that those carry
  double mu = (J * x).squaredNorm();
  for (int it = 0; it < kRayleighSteps; ++it) {
    Mat6 A = G;
    A.diagonal().array() -= mu;
    const Vec6 y = Lu6(A, eps * eps * scale).solve(x);
    const double yn = y.norm();
    if (!(yn > 0) || !std::isfinite(yn)) break;
    const Vec6 x1 = y / yn;
    const double moved = std::min((x1 - x).squaredNorm(), (x1 + x).squaredNorm());
    x = x1;
    mu = (J * x).squaredNorm();
    if (moved < 1e-20) break;  // x moved by < 1e-10: after a cubic step its error is of the order of rounding
  }
  x = lu.normal_step(x);
  if (!x.allFinite()) return false;
  mu = (J * x).squaredNorm();
  // accuracy: x's residual in J^T J (its angle to an eigenvector is at most res / the eigenvalues' gap: below
  // 1e-10 wherever sigma_{n-1} - sigma_n >= 1e-2 sigma_max), and the eigenvalue it belongs to the smallest:
  // one eigenvalue of J^T J below a shift above mu + res (1.1 mu + 64 eps |J|_F^2)
  const Vec6 Jx = J * x;
  const double res = (J.transpose() * Jx - mu * x).norm();
  if (!(res <= 2e-15 * scale)) return false;
  Mat6 A = G;
  A.diagonal().array() -= 1.1 * mu + 64 * eps * scale;
  if (negative_eigenvalues(A, 16 * eps * scale) != 1) return false;
  // sigma_n = |det J| / (sigma_1 ... sigma_5), to the relative accuracy of the product, however small; it
  // must agree with |J x| (to the rounding of J x, and x's angle), or abs_det is not J's determinant
  const double prod = complement_product(J, x);
  const double s = prod > 0 ? abs_det / prod : 0.0;
  const double jx = Jx.norm();
  if (!(std::fabs(s - jx) <= 1e-8 * jx + 16 * eps * std::sqrt(scale))) return false;
  sigma_n = s;
  v_n = x;
  u_n = jx > 0 ? Vec6(Jx / jx) : Vec6::Zero();
  return true;
}

void smallest_singular_6x6_eigen(const robot::Mat6& J, double abs_det, double& sigma_n, robot::Vec6& u_n,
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

bool smallest_singular_6x6(const robot::Mat6& J, double abs_det, double& sigma_n, robot::Vec6& u_n,
                           robot::Vec6& v_n) noexcept {
  if (smallest_singular_6x6_direct(J, abs_det, sigma_n, u_n, v_n)) return true;
  smallest_singular_6x6_eigen(J, abs_det, sigma_n, u_n, v_n);
  return false;
}

}  // namespace hdrac::control
