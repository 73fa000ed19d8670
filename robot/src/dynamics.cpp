// Dynamics of the 6-joint model (dynamics7.cpp: the 7-joint one).
#include "dynamics_impl.hpp"

namespace hdrac::robot {

HDRAC_DYNAMICS(6)

}  // namespace hdrac::robot
