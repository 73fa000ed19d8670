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

// The scenario's start joints. Throws ConfigError.
robot::Vec6 initial_joints(const robot::Model& m, const Scenario& s);

// `p` moved `offset` m horizontally, radially away from the joint-1 axis: off the N = 0 circle along its
// degenerated direction (example 5).
Eigen::Vector3d radial_offset(const Eigen::Vector3d& p, double offset);

}  // namespace hdrac
