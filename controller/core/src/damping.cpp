#include <hdrac/control/damping.hpp>

#include <cmath>

namespace hdrac::control {

double damping_factor(Damping kind, const DampingShape& shape, double s) {
  s = std::fabs(s);
  const double rmax = shape.rho_max;
  switch (kind) {
    case Damping::Rho1:
      return rmax;
    case Damping::Rho2: {
      if (rmax <= 0.0) return 0.0;
      const double d = s - rmax;
      return rmax * std::exp(-d * d / (2.0 * rmax * rmax));
    }
    case Damping::Rho3:
      return s < shape.epsilon ? rmax * (1.0 - s / shape.epsilon) : 0.0;
    case Damping::Rho4: {
      if (s >= shape.epsilon) return 0.0;
      const double r = s / shape.epsilon;
      return rmax * std::sqrt(1.0 - r * r);
    }
  }
  return 0.0;
}

const DampingShape& damping_shape(Damping kind, const DampingParams& p) {
  switch (kind) {
    case Damping::Rho1: return p.rho1;
    case Damping::Rho2: return p.rho2;
    case Damping::Rho3: return p.rho3;
    case Damping::Rho4: return p.rho4;
  }
  return p.rho2;
}

double damping_factor(Damping kind, const DampingParams& p, double s) {
  return damping_factor(kind, damping_shape(kind, p), s);
}

double damping_factor_s5(Damping kind, const DampingParams& p, double s5) {
  const DampingShape& base = damping_shape(kind, p);
  const DampingShape scaled{base.rho_max * p.s5_scale, base.epsilon * p.s5_scale};
  return damping_factor(kind, scaled, s5);
}

double velocity_damping_rate(double sigma_min, double period, double delta) {
  sigma_min = std::fabs(sigma_min);
  return sigma_min < delta ? (1.0 - sigma_min / delta) / period : 0.0;
}

}  // namespace hdrac::control
