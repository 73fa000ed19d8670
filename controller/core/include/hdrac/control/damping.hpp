// The damping factors of section 4.4 and the velocity-damping rate rho_r of (29).
#pragma once

#include <hdrac/config/config.hpp>

namespace hdrac::control {

// rho(s) of one shape, s >= 0 (a singular value or the magnitude of a singularity parameter):
// rho1 fixed, rho2 normal-like (55), rho3 linear (53), rho4 second-order (54). Negative s is read as |s|.
double damping_factor(Damping kind, const DampingShape& shape, double s);

// The shape a configuration selects for singular values and for |M|, |N| (rho_M, rho_N: (62), (63)).
const DampingShape& damping_shape(Damping kind, const DampingParams& params);
double damping_factor(Damping kind, const DampingParams& params, double s);
// The same shape with rho_max and epsilon scaled by s5_scale, for |S5| (rho_S5: (64)).
double damping_factor_s5(Damping kind, const DampingParams& params, double s5);

// (29): rho_r = (1/dt)(1 - sigma_min/delta) for 0 <= sigma_min < delta, else 0.
double velocity_damping_rate(double sigma_min, double period, double delta);

// The one-dimensional damped inverse of (56): s / (s^2 + rho^2), with 0 for s = rho = 0 (pseudo-inverse).
inline double damped_inverse(double s, double rho) {
  const double d = s * s + rho * rho;
  return d > 0.0 ? s / d : 0.0;
}
// rho^2 / (s^2 + rho^2): the share of a direction that the velocity term of (24) removes (0 when both are 0).
inline double damped_share(double s, double rho) {
  const double d = s * s + rho * rho;
  return d > 0.0 ? rho * rho / d : 0.0;
}

}  // namespace hdrac::control
