// The desired motion of the controlled point: x_d(t), x_d'(t), x_d''(t) of a trajectory of the configuration
// (config.hpp, TrajectoryConfig), in closed form. A pure function of (trajectory, t): no allocation, no
// state, so a replay that evaluates the same t gets the same bits. The controller node evaluates it every
// tick and hands the three to the core, where they enter a* = x_d'' + K_D (x_d' - x') + K_P (x_d - x).
#pragma once

#include <Eigen/Dense>
#include <hdrac/config/config.hpp>

namespace hdrac::control {

struct Setpoint {
  Eigen::Vector3d p = Eigen::Vector3d::Zero();  // m
  Eigen::Vector3d v = Eigen::Vector3d::Zero();  // m/s
  Eigen::Vector3d a = Eigen::Vector3d::Zero();  // m/s^2
};

// The set-point at t seconds after the trajectory's time origin. Needs tr.from (the node captures it
// from the first state when the scenario gives none). kind None gives tr.from at rest.
void evaluate(const TrajectoryConfig& tr, double t, Setpoint& out) noexcept;

// When the motion ends (s after the origin): start + duration (line), start + 2 ramp + turns period
// (circle), 0 (none).
double end_time(const TrajectoryConfig& tr) noexcept;

}  // namespace hdrac::control
