// Configuration of a run: plain data, parsed and validated once from a scenario YAML before any loop
// starts (config_yaml.cpp), published as JSON on HDRAC_CONFIG, and parsed back by the replay tool.
// Defaults are the paper's (section 5). This header has no dependency beyond Eigen.
#pragma once

#include <Eigen/Dense>
#include <array>
#include <cstdint>
#include <memory>
#include <string>

namespace hdrac {

// A joint-indexed list of a configuration: as many entries as the robot has joints (6 or 7), checked
// against the model where it is used; fixed capacity, no heap.
constexpr int kMaxJoints = 7;
using JointList = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxJoints, 1>;

enum class Scheme { RAC, DARAC, DRRAC, HDRAC };
enum class Variant { DDDLSM, SVD, DLSM };
enum class Task { Position, Pose };
enum class Damping { Rho1, Rho2, Rho3, Rho4 };
enum class OrientationError { Theta, TanHalf, Sin, SinHalf };
// ignore: the paper's law, which assumes ideal actuators. scale: the limit-aware law, which scales the parts
// of qdd* (hold, brake, pull toward the target, in that order of priority) so that no torque exceeds the
// URDF's effort and no joint speed its velocity limit at the next sample.
enum class Limits { Ignore, Scale };

const char* to_string(Scheme);
const char* to_string(Variant);
const char* to_string(Task);
const char* to_string(Damping);
const char* to_string(OrientationError);
const char* to_string(Limits);
// Parse a name; return false on an unknown one.
bool parse(const std::string&, Scheme&);
bool parse(const std::string&, Variant&);
bool parse(const std::string&, Task&);
bool parse(const std::string&, Damping&);
bool parse(const std::string&, OrientationError&);
bool parse(const std::string&, Limits&);

// Parameters of one damping shape as a function of a singular value or singularity parameter s >= 0:
//   rho1: rho_max                                  (fixed)
//   rho2: rho_max exp(-(s - rho_max)^2 / (2 rho_max^2))   (55), i.e. (57) and (62)-(63) for rho_max = 0.02
//   rho3: rho_max (1 - s/epsilon) for s < epsilon, else 0 (53), (58)
//   rho4: rho_max sqrt(1 - (s/epsilon)^2) for s < epsilon, else 0 (54), (59)
struct DampingShape {
  double rho_max = 0.02;
  double epsilon = 0.1;  // rho3, rho4 only
};

struct DampingParams {
  DampingShape rho1{0.02, 0.1};
  DampingShape rho2{0.02, 0.1};
  DampingShape rho3{0.02578, 0.1};
  DampingShape rho4{0.02041, 0.1};
  // S5 = sin q5 is damped with the same shape, its rho_max and epsilon multiplied by s5_scale:
  // 0.5 turns (62) into (64) (rho_max 0.01, 0.01 e^{-5000 (|S5| - 0.01)^2}).
  double s5_scale = 0.5;
};

struct ControllerConfig {
  Scheme scheme = Scheme::HDRAC;
  Variant variant = Variant::DDDLSM;
  Task task = Task::Position;
  Damping damping = Damping::Rho2;
  DampingParams damping_params;
  OrientationError orientation_error = OrientationError::Sin;
  Limits limits = Limits::Ignore;
  // With limits: scale, also keep every joint able to stop within its URDF lower/upper limits (limits.hpp).
  bool position_limits = false;
  // With position_limits: a joint whose position bound stops the pull is taken out of the pull's solve (its share
  // of the pull fixed at what the bound admits) and the task re-solved by the other joints, joint by joint
  // (limits.hpp). false: the pull is scaled as a whole.
  bool position_resolve = false;
  // HDRAC, svd/dlsm: rho_r from the time sigma_min, at its present rate of change, would take to reach 0 instead of
  // (29)'s deceleration region: min(1/dt, max(0, -dsigma/dt) / sigma) (docs/control-laws.md, "Arrival rate").
  // false: the paper's (29).
  bool arrival_rate = false;
  double period = 0.003;   // control period Delta t, s
  // The law's Delta t at each tick. true (measured): the plant's periods since the state the last tick answered
  // (the states' seq), from 1 to watchdog_periods, times the period, i.e. how long the plant held the last
  // command; when no state is missed it is the period. false (period): always the period.
  bool measured_interval = true;
  double kp = 64.0;        // K_P = kp I
  double kd = 16.0;        // K_D = kd I
  double delta = 0.02;     // deceleration region of (29)
  int watchdog_periods = 3;
  // Real time: the loop's deadlines are nudged so that each tick comes phase_lag seconds (at most half a
  // period) after the state it answers arrived: a phase-locked loop on the plant's clock. 0 leaves the
  // phase where start() put it.
  double phase_lag = 0.0003;
  // Position task: the posture joints 4..6 are held at. The daemon captures it from the first state and
  // republishes its configuration with it, so a replay sees the same value.
  bool has_hold = false;
  Eigen::Vector3d hold_q456 = Eigen::Vector3d::Zero();
};

struct PlantConfig {
  std::string engine = "ode";           // the physics engine: ode or mujoco
  double physics_step = 0.001;          // s; divides the control period
  bool enforce_torque_limits = false;   // the paper assumes ideal actuators
  bool enforce_position_limits = false; // hard, inelastic stops at each joint's URDF lower/upper limit
  bool reject_over_limit = false;       // when enforcing: reject instead of clip
  double lockstep_timeout = 0.2;        // wall s to wait for the answering command
  int lockstep_resends = 25;            // resends of an unanswered state before a fault
  double lockstep_max_rate = 0;         // lockstep: at most this many periods per wall second (0: no limit);
                                        // pacing only, the states do not depend on it
  int stale_periods = 3;                // real-time: older commands are stale -> brake
  JointList friction;                   // viscous, N m s/rad, one per joint; empty: none
  double payload = 0.0;                 // kg at the tool point
  double torque_noise = 0.0;            // N m, standard deviation, per joint and period
  unsigned noise_seed = 1;
};

struct InitialConfig {
  bool has_joints = false;
  JointList joints;  // rad, one per joint
  JointList velocities;    // rad/s at the start, one per joint; empty: 0
  double null_speed = 0;   // rad/s along the tool Jacobian's null space at the start (redundant arms)
  bool has_position = false;
  Eigen::Vector3d position = Eigen::Vector3d::Zero();  // wrist centre (position task) or tool point (pose)
  Eigen::Vector4d orientation{1, 0, 0, 0};             // tool orientation, w x y z
  int arm = -1;    // -1 right (N < 0), +1 left
  int elbow = +1;  // +1 up (M > 0), -1 down
  double singular_offset = 0.0;  // m off the N = 0 circle along the degenerated direction
};

// The step target, applied from the first tick. Without one (has_position false) the controller holds the
// controlled point where the first state puts it, and republishes its configuration with that target.
struct TargetConfig {
  bool has_position = false;
  Eigen::Vector3d position = Eigen::Vector3d::Zero();
  Eigen::Vector4d orientation{1, 0, 0, 0};  // w x y z
  bool use_orientation = false;
};

// The desired motion of the controlled point (wrist centre or tool point): x_d(t), x_d'(t), x_d''(t) from a
// closed-form time law, evaluated by the controller every tick (trajectory.hpp) and fed into a* of every
// scheme. t is seconds since the time origin: the utime of the first state the controller answers,
// captured then and written back (`origin_utime`), like `from`, so that a replay evaluates the same t.
//   line:   from -> to along a straight line, minimum-jerk time law s(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5,
//           tau = (t - start) / duration, clamped to [0, 1].
//   circle: centre, radius, unit normal; phase 0 at the radial direction of `from` projected onto the plane,
//           the phase growing counter-clockwise about the normal. The phase rate ramps from 0 to
//           2 pi / period over `ramp` s (a minimum-jerk ramp of the rate), holds for turns * period s, ramps
//           down to 0 over `ramp` s; then the set-point rests. Total angle 2 pi turns + (2 pi / period) ramp.
//   waypoints: `from`, then each of `points` in turn, each reached at rest along the straight line to it,
//           timed by Ruckig (jerk-limited, time-optimal within max_velocity, max_acceleration, max_jerk on
//           each axis; the segments computed once, when the motion starts, and evaluated every tick); the
//           set-point rests `dwell` s on each point before it moves on.
//   samples: rows of (t, x, ẋ, ẍ) read from a CSV file at configuration time (t in s after `start`,
//           strictly increasing), between two rows the quintic Hermite polynomial that matches x, ẋ, ẍ at
//           both; before the first row its x at rest, after the last row the last x at rest.
// Before `start` the set-point rests at the motion's first point. The pose task holds the target
// orientation (target.orientation) with zero angular velocity and acceleration.
enum class TrajectoryKind { None, Line, Circle, Waypoints, Samples };
constexpr int kMaxWaypoints = 16;
// The rows a samples trajectory may hold: its rows travel inline in the trajectory's JSON on HDRAC_CONFIG,
// which stays within the 64 KiB of a configuration message (10 numbers of at most 24 characters a row).
constexpr int kMaxSamples = 200;
constexpr int kSampleColumns = 10;  // t, x, y, z, vx, vy, vz, ax, ay, az
// with the orientation: then qw, qx, qy, qz (unit quaternion), wx, wy, wz (rad/s), alx, aly, alz (rad/s^2),
// base frame
constexpr int kSampleColumnsOriented = 20;
struct SampleTable {
  int rows = 0;
  bool oriented = false;  // every row has the orientation columns (a table has one width)
  std::array<double, kMaxSamples> t{};
  std::array<Eigen::Vector3d, kMaxSamples> p, v, a;
  std::array<Eigen::Vector4d, kMaxSamples> q;  // w x y z, unit, the sign of each nearest the previous row's
  std::array<Eigen::Vector3d, kMaxSamples> w, dw;
};
const char* to_string(TrajectoryKind);
bool parse(const std::string&, TrajectoryKind&);

struct TrajectoryConfig {
  TrajectoryKind kind = TrajectoryKind::None;
  double start = 0.0;                               // s after the time origin
  bool has_from = false;                            // else the controlled point at the first state
  Eigen::Vector3d from = Eigen::Vector3d::Zero();
  bool has_origin = false;                          // captured from the first state
  int64_t origin_utime = 0;                         // us
  // line
  Eigen::Vector3d to = Eigen::Vector3d::Zero();
  double duration = 1.0;                            // s
  // circle
  Eigen::Vector3d center = Eigen::Vector3d::Zero();
  double radius = 0.1;                              // m
  Eigen::Vector3d normal{0, 0, 1};                  // non-zero; its direction counts
  double period = 4.0;                              // s per turn at full rate
  double turns = 1.0;                               // turns at full rate
  double ramp = 0.5;                                // s of each rate ramp
  // waypoints (fixed capacity, no heap); limits per axis, libfranka's Cartesian ones by default
  int num_points = 0;
  Eigen::Vector3d points[kMaxWaypoints];
  // a point's tool orientation (w x y z, unit), if it gives one; a point without keeps the one before
  bool point_oriented[kMaxWaypoints] = {};
  Eigen::Vector4d point_orientation[kMaxWaypoints];
  double max_velocity = 3.0;                        // m/s
  double max_acceleration = 9.0;                    // m/s^2
  double max_jerk = 4500.0;                         // m/s^3
  // the rotation's limits, on the angle along each segment's geodesic; libfranka's by default
  double max_angular_velocity = 2.5;                // rad/s
  double max_angular_acceleration = 17.0;           // rad/s^2
  double max_angular_jerk = 8500.0;                 // rad/s^3
  double dwell = 0.0;                               // s at rest on each point before the next segment
  // the orientation the motion starts from (w x y z), when it has orientations: else the tool's at the first
  // state (captured like from)
  bool has_from_orientation = false;
  Eigen::Vector4d from_orientation{1, 0, 0, 0};
  // line and waypoints: the set-point's velocity and acceleration the motion starts with, linear then angular
  // (m/s, rad/s; m/s^2, rad/s^2; base frame), captured when a run-time block replaces a motion mid-way; without
  // them (every log from before they existed) the motion starts at rest
  bool has_from_rates = false;
  Eigen::Matrix<double, 6, 1> from_velocity = Eigen::Matrix<double, 6, 1>::Zero();
  Eigen::Matrix<double, 6, 1> from_acceleration = Eigen::Matrix<double, 6, 1>::Zero();
  // a run-time block that starts at rest rather than with the set-point's rates
  bool from_rest = false;
  // waypoints that start turning: the rotational limits bound |omega_d| and |omega_d'| on the first segment (each
  // rotation-vector component gets its share of them); without it (every log from before it existed) each
  // component gets the whole limit
  bool norm_limits = false;
  // samples: the file as written (relative to the scenario file) and its rows, loaded once, shared
  // read-only by every copy of the configuration
  std::string file;
  std::shared_ptr<const SampleTable> samples;
  // a start with a non-zero velocity or acceleration; the same of the angular part
  bool starts_moving() const {
    return has_from_rates && ((from_velocity.array() != 0.0).any() || (from_acceleration.array() != 0.0).any());
  }
  bool starts_turning() const {
    return has_from_rates &&
           ((from_velocity.tail<3>().array() != 0.0).any() || (from_acceleration.tail<3>().array() != 0.0).any());
  }
  // true when the motion moves the orientation too: a waypoint with an orientation, oriented samples, or
  // a line or waypoints that start turning (they come to rest from the start's omega_d)
  bool oriented() const {
    if (kind == TrajectoryKind::Samples) return samples && samples->oriented;
    if (kind == TrajectoryKind::Line) return starts_turning();  // it brings the turn it replaced to rest
    if (kind != TrajectoryKind::Waypoints) return false;
    if (starts_turning()) return true;
    for (int k = 0; k < num_points; ++k)
      if (point_oriented[k]) return true;
    return false;
  }
};

struct DisturbanceConfig {
  bool enabled = false;
  double time = 2.0;          // s
  int joint = 4;              // 1-based
  double delta_velocity = 0.5;  // rad/s added to the joint rate
};

struct Scenario {
  std::string name;
  std::string description;
  std::string robot = "robot/puma560.urdf";  // as written in the file (relative to the repository root)
  std::string robot_path;                     // resolved path
  // robot: may also be a mapping {urdf: PATH, tool_link: LINK}; the URDF's link that is the tool frame
  std::string tool_link = "tool";
  // robot.mjcf (in the mapping): an MJCF model of the same arm for the MuJoCo plant (its joints named as the
  // URDF's, tool_link a body or site of it); resolved like the URDF. Empty: MuJoCo compiles the URDF.
  std::string mjcf;
  bool robot_mapping = false;                 // written as that mapping (and written back so)
  double duration = 3.0;
  Eigen::Vector3d gravity{0, 0, -9.81};
  ControllerConfig controller;
  PlantConfig plant;
  InitialConfig initial;
  TargetConfig target;
  DisturbanceConfig disturbance;
  TrajectoryConfig trajectory;
};

}  // namespace hdrac
