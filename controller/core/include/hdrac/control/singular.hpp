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
// (u_n^T J v_n = sigma_n >= 0), from a symmetric eigen-solve of J^T J (Eigen's tridiagonal QR, fixed size,
// no allocation) for v_n and sigma_1..sigma_5, sigma_n = abs_det / (sigma_1 ... sigma_5), u_n = J v_n / |J v_n|.
void smallest_singular_6x6(const robot::Mat6& J, double abs_det, double& sigma_n, robot::Vec6& u_n,
                           robot::Vec6& v_n) noexcept;

}  // namespace hdrac::control
