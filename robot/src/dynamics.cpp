// Dynamics of the 6-joint model (dynamics7.cpp: the 7-joint one).
#include "dynamics_impl.hpp"

namespace hdrac::robot {

#define HDRAC_DYNAMICS(N)                                                                                       \
  template VecOf<N> inverse_dynamics<N>(const ModelN<N>&, const VecOf<N>&, const VecOf<N>&, const VecOf<N>&,    \
                                        const Vec3&);                                                          \
  template MatOf<N> mass_matrix<N>(const ModelN<N>&, const VecOf<N>&);                                          \
  template VecOf<N> forward_dynamics<N>(const ModelN<N>&, const VecOf<N>&, const VecOf<N>&, const VecOf<N>&,    \
                                        const Vec3&);                                                          \
  template double kinetic_energy<N>(const ModelN<N>&, const VecOf<N>&, const VecOf<N>&);                        \
  template double potential_energy<N>(const ModelN<N>&, const VecOf<N>&, const Vec3&);
HDRAC_DYNAMICS(6)
#undef HDRAC_DYNAMICS

}  // namespace hdrac::robot
