// Kinematics of the 7-joint model (kinematics_impl.hpp says why in a unit of its own).
#include "kinematics_impl.hpp"

namespace hdrac::robot {

#define HDRAC_KINEMATICS(N)                                                                           \
  template void forward_kinematics<N>(const ModelN<N>&, const VecOf<N>&, KinematicsN<N>&);            \
  template void tool_jacobian<N>(const ModelN<N>&, const KinematicsN<N>&, JacobianOf<N>&);            \
  template void wrist_jacobian<N>(const ModelN<N>&, const KinematicsN<N>&, PointJacobianOf<N>&);      \
  template void tool_jdot_qdot<N>(const ModelN<N>&, const KinematicsN<N>&, const VecOf<N>&, Vec6&);   \
  template void wrist_jdot_qdot<N>(const ModelN<N>&, const KinematicsN<N>&, const VecOf<N>&, Vec3&);
HDRAC_KINEMATICS(7)
#undef HDRAC_KINEMATICS

}  // namespace hdrac::robot
