// The orientation errors of Theorem 1: eps_e = f(theta) u, where theta (in [0, pi]) and u (base frame) are
// the angle and axis of the rotation from the current orientation to the desired one, R_d R^T.
#pragma once

#include <Eigen/Dense>
#include <hdrac/config/config.hpp>

namespace hdrac::control {

// f(theta) u for the chosen f: theta, tan(theta/2), sin(theta) (Luh's), sin(theta/2). Writes theta.
// Returns false only for tan(theta/2) at theta = pi (within 2e-9), where the Rodrigues parameters are infinite.
bool orientation_error(OrientationError kind, const Eigen::Matrix3d& R, const Eigen::Matrix3d& R_d,
                       Eigen::Vector3d& eps, double& theta);

// The potential term of (34): int_0^theta f(phi) dphi.
double orientation_potential(OrientationError kind, double theta);

}  // namespace hdrac::control
