// The controller core: one immutable Controller (model + configuration, validated once), one pure call per
// control tick. step() allocates nothing, does no I/O, keeps no state and throws nothing: the same Input
// gives a bit-identical Output.
//
// Laws (equation numbers of Lin and Wu 1997), with a* of (7) and rho_r the velocity-damping rate:
//   RAC    (6)   qdd* = J^-1 a*
//   DARAC  (14)  qdd* = (J^T J + rho^2 I)^-1 J^T a*
//   HDRAC  (23)  qdd* = (J^T J + rho^2 I)^-1 (J^T a* - rho_r rho^2 qd), rho_r from (29)
//   DRRAC  (31)  as printed, (31) weighs rho^2 |qd|^2 (a velocity) against accelerations. The reading that
//                reproduces the paper's example 4 damps the next-sample velocity qd + dt qdd*:
//                min |J qdd* - a*|^2 + rho^2 |qd/dt + qdd*|^2, i.e. HDRAC with rho_r = 1/dt everywhere.
// Variants: svd (SVD of the task Jacobian, each sigma_i damped by rho(sigma_i)); dlsm (one rho(sigma_min) for
// all); dddlsm (44)-(52), the closed form of Table I with rho_M, rho_N, rho_S5, sigma_min = min(|M|,|N|,|S5|)
// (min(|M|,|N|) in the position task, whose 3x3 problem has no S5).
// Tasks: pose (tool frame, 6 x N); position: the wrist centre by joints 1-3 (joints 4-6 held by a PD on
// hold_q456 with the task's gains kp, kd) on a 6-joint arm with a spherical wrist, else the tool point by
// every joint (3 x N).
// Redundant directions (N > task rows): the null space of J has sigma = 0 at every q, so it counts as a
// degenerated direction at all times (section 4.2): svd/dlsm damp it with rho(0) and, in HDRAC and DRRAC,
// with rho_r = 1/dt, which removes the null-space velocity in one sample without touching the task; RAC
// and DARAC leave it alone (the pseudo-inverse). rho_r of the task directions comes from the smallest task
// singular value as for N = 6. dddlsm is for the PUMA only.
// Computed torque (4): tau = M(q) qdd* + f(q, qd), by the model's Newton-Euler routine.
// Limits (controller.limits): ignore, the paper's law as above; scale, the same law with qdd*'s parts scaled
// to keep the URDF's effort and velocity limits (limits.hpp): tau = f + sum_k s_k M qdd_k.
#pragma once

#include <Eigen/Dense>
#include <hdrac/config/config.hpp>
#include <hdrac/control/limits.hpp>
#include <hdrac/robot/model.hpp>
#include <stdexcept>
#include <string>

namespace hdrac::control {

using robot::Mat3;
using robot::Mat6;
using robot::Vec3;
using robot::Vec6;
using Vec4 = Eigen::Vector4d;

// A bad configuration, found once at construction. One line, names the field.
struct ConfigError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

enum class Status : int {
  Ok = 0,
  BadInput = 1,             // a non-finite input, or a target quaternion of (near) zero norm; outputs are 0
  Singular = 2,             // RAC at a singular configuration (sigma_min or min(|M|,|N|,|S5|) < 1e-9):
                            // the command brakes, qdd* = -kd qd, tau = M qdd* + f
  OrientationUndefined = 3, // tan(theta/2) error at theta = pi: braking command as for Singular
  NonFiniteOutput = 4,      // the law gave a non-finite value: braking command (or 0 if that is non-finite)
};
const char* to_string(Status);

// One tick's inputs, for an arm of N joints. Units: rad, rad/s, m, m/s, m/s^2, rad/s^2; all vectors in the
// base frame.
template <int N>
struct InputN {
  using Vec = robot::VecOf<N>;
  Vec q = Vec::Zero();
  Vec qd = Vec::Zero();
  Vec3 target_position = Vec3::Zero();   // the controlled point's target: tool point (pose), wrist centre or
                                         // tool point (position, see Controller::wrist_task)
  Vec4 target_orientation{1, 0, 0, 0};   // tool orientation target, w x y z (normalised here); pose task only
  bool use_orientation = false;          // pose task: false leaves the orientation free (eps_e = 0)
  Vec6 desired_velocity = Vec6::Zero();      // [r_d'; omega_d]; the position task reads the linear part
  Vec6 desired_acceleration = Vec6::Zero();  // [r_d''; alpha_d]
  Vec3 hold_q456 = Vec3::Zero();         // wrist-centre position task: the posture joints 4-6 are held at, rad
  // The law's sampling interval Delta t, s: how long this tick's command will be held. Not positive (or not
  // finite): the configured period. The daemon passes the time since the last state it answered
  // (controller.sample_interval: measured).
  double sample_interval = 0.0;
};
using Input = InputN<6>;

// The fields of lcmtypes/controller_status_t.lcm that the core computes, plus the Lyapunov function (32).
template <int Dof>  // not N: the singularity parameter N of (41) is a field
struct DiagnosticsN {
  using Vec = robot::VecOf<Dof>;
  Vec3 ee_position = Vec3::Zero();       // tool point
  Vec4 ee_orientation{1, 0, 0, 0};       // tool orientation, w x y z
  Vec3 wrist_center = Vec3::Zero();
  Vec3 controlled_point = Vec3::Zero();  // tool point (pose) or wrist centre / tool point (position)
  Vec3 target_position = Vec3::Zero();
  Vec4 target_orientation{1, 0, 0, 0};
  double position_error = 0;             // |target - controlled point|, m
  double orientation_error = 0;          // rad; 0 in the position task or without use_orientation
  double singular_values[6] = {0, 0, 0, 0, 0, 0};  // task Jacobian, descending; unused entries 0
  int task_dof = 0;                      // 6 (pose) or 3 (position)
  double M = 0, N = 0, S5 = 0;           // (40)-(42); 0 on a non-PUMA model
  double sigma_min = 0;                  // what drives rho_r: sigma_n (svd/dlsm) or min(|M|,|N|[,|S5|]) (dddlsm)
  double rho = 0;                        // svd/dlsm: rho(sigma_min); dddlsm: max(rho_M, rho_N, rho_S5)
  double rho_M = 0, rho_N = 0, rho_S5 = 0;  // dddlsm; svd/dlsm put rho(sigma_min) in rho_M
  double rho_r = 0;                      // 1/s
  double lyapunov = 0;                   // (32) with the reported rho, over the task joints
  Vec qdd = Vec::Zero();                 // = Output::qdd
  Vec torque = Vec::Zero();              // = Output::tau
  LimitReport limits;                    // the limit-aware law's factors (1, 1, 1 with limits ignore)
};
using Diagnostics = DiagnosticsN<6>;

template <int N>
struct OutputN {
  using Vec = robot::VecOf<N>;
  Vec qdd = Vec::Zero();  // commanded joint accelerations qdd*, rad/s^2
  Vec tau = Vec::Zero();  // commanded joint torques, N m
  DiagnosticsN<N> diag;
};
using Output = OutputN<6>;

// Empty when (model, config, gravity) is usable, else a one-line reason.
template <int N>
std::string validate(const robot::ModelN<N>& model, const ControllerConfig& config, const Vec3& gravity);

// The controller of an N-joint arm (N = 6 or 7, from the URDF).
template <int N>
class ControllerN {
 public:
  // Throws ConfigError (see validate).
  ControllerN(robot::ModelN<N> model, const ControllerConfig& config, const Vec3& gravity = Vec3(0, 0, -9.81));

  Status step(const InputN<N>& in, OutputN<N>& out) const noexcept;

  const robot::ModelN<N>& model() const { return model_; }
  const ControllerConfig& config() const { return config_; }
  const Vec3& gravity() const { return gravity_; }
  // The position task's controlled point: the wrist centre (joints 1-3, joints 4-6 held; a 6-joint arm
  // whose wrist centre joints 4-6 do not move, e.g. the PUMA) or the tool point (every joint).
  bool wrist_task() const { return wrist_task_; }

 private:
  robot::ModelN<N> model_;
  ControllerConfig config_;
  Vec3 gravity_;
  JointLimitsN<N> limits_;
  bool wrist_task_ = false;
};
using Controller = ControllerN<6>;
using Controller7 = ControllerN<7>;

// Threshold below which RAC reports Status::Singular instead of dividing.
constexpr double kRacSingularTolerance = 1e-9;

}  // namespace hdrac::control
