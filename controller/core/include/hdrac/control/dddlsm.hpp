// The degenerated-direction damped least-squares solve of Table I (Steps II-IV) and (47)-(52) for the
// PUMA 560 of Figure 3. Two corrections to the paper as printed: Step III row 2 column 2 is
// b3 (C3 d4 + S3 b4) = M, and the bracket of (49) is [b3 (S3 d4 - C3 b4) + b4^2 + d4^2].
// N is used in Table I's form S23 d4 - C23 b4 + C2 b3 (eq. (41) prints +C23 b4).
// With rho_M = rho_N = rho_S5 = 0 (and M, N, S5 != 0) the result is exactly J^-1 times the input.
#pragma once

#include <hdrac/robot/model.hpp>

namespace hdrac::control {

struct DirectionDamping {
  double rho_M = 0, rho_N = 0, rho_S5 = 0;
};

// Pose task: abar = [linear acceleration of the tool point in frame 3; angular acceleration in frame 5]
// (the vector of (45)); writes xi_1..xi_6 of (47)-(52).
void dddlsm_solve_pose(const robot::PumaGeometry& g, const robot::Vec6& q, const robot::Vec6& abar,
                       const DirectionDamping& rho, robot::Vec6& xi);

// Position task: abar = linear acceleration of the wrist centre in frame 3; the upper-left 3x3 of
// Steps II-IV (no h7 terms: the controlled point is the wrist centre). Writes xi_1..xi_3.
void dddlsm_solve_position(const robot::PumaGeometry& g, const robot::Vec6& q, const robot::Vec3& abar,
                           const DirectionDamping& rho, robot::Vec3& xi);

}  // namespace hdrac::control
