// Start postures of the paper's examples from a controlled point and a tool orientation: the wrist-centre IK
// of the model on a named branch, then the spherical wrist. (Candidate for robot/: full pose IK.)
#pragma once

#include <hdrac/common/config.hpp>
#include <hdrac/robot/model.hpp>
#include <string>

namespace hdrac::control {

// Joint angles that put the controlled point at `position` (the wrist centre in the position task, the tool
// point in the pose task) with the tool orientation `orientation` (w x y z), on the branch arm (-1 right,
// N < 0) / elbow (+1 up, M > 0). Frames 4..6 compose to R(joint 4 origin) Rz(q4) Ry(q5) Rz(q6) relative to
// frame 3 (ZYZ); of its two solutions the one with |q4| <= pi/2 is taken (q4 = 0 when q5 = 0). The result is
// checked by forward kinematics. Returns false, with a reason, when out of reach or the check fails.
bool initial_joints(const robot::Model& m, Task task, const robot::Vec3& position,
                    const Eigen::Vector4d& orientation, int arm, int elbow, robot::Vec6& q,
                    std::string* why = nullptr);

// `p` moved radially (in the x-y plane, away from the z axis) by `offset` m: off the N = 0 circle along its
// degenerated direction (example 5's initial.singular_offset).
robot::Vec3 offset_from_circle(const robot::Vec3& p, double offset);

}  // namespace hdrac::control
