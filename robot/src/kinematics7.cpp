// Kinematics of the 7-joint model (kinematics_impl.hpp says why in a unit of its own).
#include "kinematics_impl.hpp"

namespace hdrac::robot {

HDRAC_KINEMATICS(7)

}  // namespace hdrac::robot
