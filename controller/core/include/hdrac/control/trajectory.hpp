// The desired motion of the controlled point: x_d(t), x_d'(t), x_d''(t) of a trajectory of the configuration
// (config.hpp, TrajectoryConfig), in closed form, and with orientations (TrajectoryConfig::oriented) the tool's
// R_d(t), omega_d(t), omega_d'(t). A pure function of (trajectory, t): no allocation, no state, so a replay
// that evaluates the same t gets the same bits. The controller node evaluates it every tick and hands them to
// the core, where they enter a* = x_d'' + K_D (x_d' - x') + K_P (x_d - x) and, in the pose task,
// omega_d' + K_D (omega_d - omega) + K_P e_o(R_d, R).
#pragma once

#include <Eigen/Dense>
#include <hdrac/config/config.hpp>

#include <memory>
#include <string>

namespace hdrac::control {

struct Setpoint {
  Eigen::Vector3d p = Eigen::Vector3d::Zero();  // m
  Eigen::Vector3d v = Eigen::Vector3d::Zero();  // m/s
  Eigen::Vector3d a = Eigen::Vector3d::Zero();  // m/s^2
  // The orientation: R_d as a unit quaternion (w x y z), omega_d and omega_d' in the base frame. q is set only
  // by a trajectory with orientations (else left as it was; the node then holds the target's), w and dw
  // are 0 without.
  Eigen::Vector4d q{1, 0, 0, 0};
  Eigen::Vector3d w = Eigen::Vector3d::Zero();   // rad/s
  Eigen::Vector3d dw = Eigen::Vector3d::Zero();  // rad/s^2
};

// The set-point at t seconds after the trajectory's time origin. Needs tr.from (the node captures it
// from the first state when the scenario gives none). kind None gives tr.from at rest.
void evaluate(const TrajectoryConfig& tr, double t, Setpoint& out) noexcept;

// When the motion ends (s after the origin): start + duration (line), start + 2 ramp + turns period
// (circle), 0 (none; waypoints: Motion::end_time).
double end_time(const TrajectoryConfig& tr) noexcept;

// A trajectory ready to evaluate. The closed forms (line, circle) need nothing more; waypoints need their
// segments, each a Ruckig trajectory from rest to rest (ruckig::Trajectory<3>, fixed-size), computed once
// by prepare(), outside the tick. With orientations a segment has a 4th degree of freedom, the angle along
// the geodesic from the orientation before to the point's, within the rotational limits and in phase with
// the translation (ruckig::Trajectory<4>): the segment's move and rotation start and end together. A
// trajectory that starts moving (from_velocity, from_acceleration) times its first segment from that state;
// with orientations the rotation vector of R_d relative to the start replaces the angle there
// (ruckig::Trajectory<6>), so that omega_d may start about any axis. evaluate() is then a pure, allocation-free function of t: the same
// trajectory gives the same bits in a live run and in its replay.
class Motion {
 public:
  Motion();
  ~Motion();
  Motion(Motion&&) noexcept;
  Motion& operator=(Motion&&) noexcept;
  // Takes the trajectory (tr.from set) and computes what evaluate() needs. May allocate. Returns an empty
  // string, or why the waypoints could not be timed (then the set-point rests on tr.from).
  std::string prepare(const TrajectoryConfig& tr);
  void evaluate(double t, Setpoint& out) const noexcept;
  double end_time() const noexcept;
  // The segment the set-point is on at t (HDRAC_STATUS's segment): waypoints, the index of the point it
  // is moving to or resting on (0-based; 0 before the start); samples, the index of the last row whose t it
  // has passed (0 before the first); 0 for a line or a circle.
  int segment(double t) const noexcept;
  // waypoints: when point k (0-based) is reached, s after the origin (end_time() for another kind)
  double reached(int k) const noexcept;
  const TrajectoryConfig& trajectory() const { return tr_; }

 private:
  struct Segments;
  TrajectoryConfig tr_;
  std::unique_ptr<Segments> seg_;
};

}  // namespace hdrac::control
