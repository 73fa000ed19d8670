// Where a scenario starts: initial.joints, or the inverse kinematics of initial.position and
// initial.orientation on the named branch (robot::pose_ik), moved initial.singular_offset off the N = 0
// circle. The one place that reads the initial block; the plant, the tests and the benchmarks call it.
#pragma once

#include <hdrac/robot/model.hpp>

#include "hdrac/config/config_io.hpp"

namespace hdrac {

// Joints that put the controlled point (the wrist centre in the position task, the tool point in the pose
// task) at `position` with the tool orientation `orientation` (w x y z) on the branch arm (-1 right, N < 0) /
// elbow (+1 up, M > 0), wrist q5 >= 0; checked by forward kinematics. Throws ConfigError.
robot::Vec6 start_joints(const robot::Model& m, Task task, const Eigen::Vector3d& position,
                         const Eigen::Vector4d& orientation, int arm, int elbow);

// The scenario's start joints: initial.joints (one per joint of the model), else initial.position (the
// PUMA's inverse kinematics), else 0. Throws ConfigError.
template <int N>
robot::VecOf<N> initial_joints(const robot::ModelN<N>& m, const Scenario& s);

// The scenario's start joint velocities at the start joints q0: initial.velocities (one per joint), plus
// initial.null_speed rad/s along the unit null-space vector of the tool Jacobian at q0 (a redundant arm;
// its sign makes the largest entry positive); 0 without either. Throws ConfigError.
template <int N>
robot::VecOf<N> initial_velocities(const robot::ModelN<N>& m, const Scenario& s, const robot::VecOf<N>& q0);

// A joint-indexed configuration list as the model's vector: empty gives `fallback`; another length than
// the model's joint count throws ConfigError naming `key`.
template <int N>
robot::VecOf<N> joint_list(const robot::ModelN<N>& m, const JointList& v, const char* key,
                           const robot::VecOf<N>& fallback = robot::VecOf<N>::Zero());

// `p` moved `offset` m horizontally, radially away from the joint-1 axis: off the N = 0 circle along its
// degenerated direction (example 5).
Eigen::Vector3d radial_offset(const Eigen::Vector3d& p, double offset);

}  // namespace hdrac
