// Singular values and the smallest singular triplet of the task Jacobian without an SVD, for the dddlsm form
// (docs/control-laws.md, "The singular values without an SVD"). The PUMA's Jacobians have closed-form
// determinants (Table I): det of the wrist centre's 3x3 Jacobian over joints 1-3 is -M N, det of the 6x6 tool
// Jacobian M N S5. With |det| = sigma_1 ... sigma_n, the smallest singular value follows from the larger ones
// to the relative accuracy of those, however close to 0 it is; an eigen-solve of J^T J alone loses it there.
#pragma once

#include <hdrac/robot/model.hpp>

namespace hdrac::control {

// J 3x3 with |det J| = abs_det (given in closed form). Writes s descending; with u_n and v_n, also the left
// and right singular vectors of s[2] (unit, u_n^T J v_n = s[2] >= 0). Closed form: the trigonometric solution
// of J^T J's characteristic cubic for sigma_1, then sigma_2, sigma_3 from the second invariant (the sum of
// J's squared 2x2 minors) and abs_det; the vectors as cross products of rows of J^T J - s3^2 I and
// J J^T - s3^2 I. No iteration, no allocation.
void singular_values_3x3(const robot::Mat3& J, double abs_det, robot::Vec3& s, robot::Vec3* u_n = nullptr,
                         robot::Vec3* v_n = nullptr) noexcept;

// J 6x6 with |det J| = abs_det: the smallest singular value and its left and right singular vectors
// (u_n^T J v_n = sigma_n >= 0), sigma_n = abs_det / (sigma_1 ... sigma_5), u_n = J v_n / |J v_n|.
//
// smallest_singular_6x6_direct: v_n from a fixed number of steps, no eigen-solve: kInverseSteps of inverse
// iteration on J^T J through J's LU on a pair of vectors, the pair's smaller Ritz vector, up to
// kRayleighSteps Rayleigh-quotient steps (a 6x6 LU of J^T J - mu I each; fewer once a step moves v_n by less
// than 1e-10) and one more inverse step; sigma_1 ... sigma_5 as
// the product of J's singular values on v_n's complement (Gram-Schmidt). It returns false, and writes
// nothing, when its own check fails: v_n's residual in J^T J above 2e-15 |J|_F^2, the eigenvalue it found
// not the smallest (the inertia of J^T J - 1.1 mu I), or abs_det / (sigma_1 ... sigma_5) not |J v_n|
// (abs_det not J's determinant).
// smallest_singular_6x6_eigen: v_5 and v_6 from a symmetric eigen-solve of J^T J (Eigen's tridiagonal QR,
// iterative), sigma_5 from their 2x2 Gram matrix.
// smallest_singular_6x6: the direct form, the eigen-solve where it fails; returns whether the direct form
// held. The direct form's step count is bounded; none allocates.
inline constexpr int kInverseSteps = 3, kRayleighSteps = 4;
bool smallest_singular_6x6_direct(const robot::Mat6& J, double abs_det, double& sigma_n, robot::Vec6& u_n,
                                  robot::Vec6& v_n) noexcept;
void smallest_singular_6x6_eigen(const robot::Mat6& J, double abs_det, double& sigma_n, robot::Vec6& u_n,
                                 robot::Vec6& v_n) noexcept;
bool smallest_singular_6x6(const robot::Mat6& J, double abs_det, double& sigma_n, robot::Vec6& u_n,
                           robot::Vec6& v_n) noexcept;

}  // namespace hdrac::control
