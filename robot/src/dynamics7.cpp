// Dynamics of the 7-joint model.
#include "dynamics_impl.hpp"

namespace hdrac::robot {

HDRAC_DYNAMICS(7)

}  // namespace hdrac::robot
