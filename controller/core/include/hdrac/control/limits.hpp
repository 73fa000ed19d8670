// The limit-aware law (controller.limits: scale). Controller::step sends the law's own command when it keeps
// every limit below (within_limits, and the approach bound where it applies); otherwise scale_to_limits.
// qdd* is linear in its parts, and so is the computed torque tau = M qdd* + f. The parts, in order of priority:
//   0 hold:  what holds the arm: the position task's PD on joints 4-6 (gravity is in f, never scaled);
//   1 brake: -Kd v, -Jdot qd and the rho_r term, through the scheme's damped solve;
//   2 pull:  Kp eps (and the desired velocity and acceleration feed-forward), through the same solve.
// Each part k gets the largest factor s_k in [0, 1] that keeps, given the parts before it,
//   |tau_i| <= effort_i             (tau = f + sum_k s_k M qdd_k)
//   |qd_i + dt qdd*_i| <= velocity_i (the joint speed at the next sample)
// for every joint. A bound already exceeded before a part admits only the share of it that does not take the
// joint farther out. Where f alone exceeds an effort (gravity and velocity terms no torque can hold) the tick
// is infeasible: the pull is dropped, the command brakes and is saturated at the efforts.
//
// Schemes with a velocity-damping rate (HDRAC, DRRAC) also keep a braking-distance bound on the approach to
// the singularity (docs/control-laws.md, "Actuator limits"): with sigma_n the task Jacobian's smallest singular value
// and r its right singular vector oriented so that moving along r raises sigma_n at `rate` per rad/s, the
// speed toward the singularity at the next sample, y = -r^T (qd + dt qdd*), is kept at or below
//   y_max = sqrt(2 a sigma_n / rate),   a = kApproachShare * min_i headroom_i(f) / |(M r)_i|,
// the speed a fraction of the deceleration the efforts allow along r can remove before sigma_n reaches 0,
// where the rho_r brake needs it removed. After hold and brake, an excess over y_max is removed along r in
// that sample (as far as the limits allow); the pull's component along r is then cut to stay within y_max.
// With controller.position_limits (PositionBoundN, docs/control-laws.md, "Joint position limits"), each joint
// with finite URDF lower/upper limits also keeps a braking bound on its next-sample speed toward each limit:
//   qd_i + dt qdd*_i <= up_i,   -(qd_i + dt qdd*_i) <= down_i,
//   up_i = -a_i dt / 2 + sqrt((a_i dt / 2)^2 + 2 a_i d_i'),   d_i' = upper_i - q_i - dt qd_i / 2
// (down_i likewise toward lower_i), the largest speed from which a constant deceleration a_i stops the joint
// at its limit, the travel over the coming sample (at the mean of this speed and the next) included. Where
// d_i' <= 0 < upper_i - q_i (a sampled stop travels up to a_i dt^2 / 8 farther than a continuous one),
// up_i = 2 d_i' / dt <= 0, the speed that lands on the limit at the next sample; at or beyond a limit
// up_i = 0: only moves back are admitted. a_i = kPositionShare * min_j headroom_j(f) / |M_ji|: a share
// of the deceleration of joint i alone that every effort allows at f (INFINITY without efforts: then
// up_i = 2 d_i' / dt, a stop within one sample). After hold and brake, a next-sample speed beyond its bound
// is brought back to it by a joint-space brake part (M times it in torque), as far as the limits allow.
// With a PartSolverN (controller.position_resolve), a brake or pull part whose factor a joint's position
// bound sets is re-solved without that joint: its share of the part is fixed at the share the bound admitted
// (0 at the limit), moved to the task's right-hand side, and the other joints solve the rest; repeated while
// another joint's position bound sets the factor (at most N passes), the candidate with the largest factor
// kept. A joint at a limit (within kResolveMargin of the bound) that the pull drives outward, its solve and its
// task force (PartSolverN::task_force) alike, is taken out of the brake and the pull alike, before their factors, whatever limit sets them; the re-solved parts are then
// taken even where their factor is lower, so the set taken out is a function of the tick's state alone.
// Allocation-free, deterministic; never clips a torque except in the infeasible case.
#pragma once

#include <hdrac/robot/model.hpp>

namespace hdrac::control {

using robot::Vec6;

// the values of controller_status_t LIMIT_*; Approach: the braking-distance bound cut the pull's component
// along the degenerated direction (the pull's factor itself was set by no other limit)
// Position: a joint's braking bound toward its position limit (controller.position_limits)
enum class LimitKind : int { None = 0, Torque = 1, Speed = 2, Approach = 3, Position = 4 };

constexpr int kLimitParts = 3;  // hold, brake, pull

// The share of the deceleration along r that the bound plans with: the rest is left to the pull's other
// components, to f changing on the way and to the plant differing from the model. Examples 1 and 2 on the
// PUMA's limits are best between 0.4 and 0.7 (docs/control-laws.md).
constexpr double kApproachShare = 0.5;
// The share of the deceleration a joint's efforts allow that the position bound plans with, for the same
// reasons.
constexpr double kPositionShare = 0.5;
// The position bound keeps this far inside each URDF limit (rad; at most a quarter of the range): a bound
// that lands a joint exactly on its limit leaves it touching the plant's stop at every rounding or model
// difference (on example-robot-data's z1, 97 hits in 5 s without it).
constexpr double kPositionMargin = 1e-3;
// controller.position_resolve: a joint this close to the bound (rad, the bound kPositionMargin inside the
// URDF's limit) that the pull drives outward (its solve and its task force) is at its limit: the brake and the
// pull are solved without it.
constexpr double kResolveMargin = 1e-3;

struct LimitReport {
  double scale[kLimitParts] = {1, 1, 1};
  int joint[kLimitParts] = {0, 0, 0};  // 1-based joint whose bound set the factor; 0: none
  LimitKind kind[kLimitParts] = {LimitKind::None, LimitKind::None, LimitKind::None};
  bool infeasible = false;             // f alone beyond an effort: saturated and braking
  bool speed_exceeded = false;         // a joint was already beyond its speed limit
  // The braking-distance bound (INFINITY and 0s where it does not apply or was not needed):
  double approach_bound = INFINITY;    // y_max, rad/s
  double approach_speed = 0;           // y of the command, rad/s (> 0 toward the singularity)
  double approach_brake = 0;           // rad/s^2 added along r to remove the excess over y_max
  double approach_cut = 1;             // factor of the pull's component along r
  double position_brake = 0;           // largest |qdd_i| the position bound's brake part added, rad/s^2
  int resolved = 0;                    // bit k: part k was re-solved without a joint (PartSolverN)
  int removed[kLimitParts] = {0, 0, 0};  // per part, bit i: joint i + 1 taken out of its solve
  bool direction_fallback = false;     // sigma_n, u_n, v_n from the eigen-solve (singular.hpp)
};

// The limits the law keeps, for N joints. A non-positive or non-finite entry means no limit on that joint.
template <int N>
struct JointLimitsN {
  using Vec = robot::VecOf<N>;
  Vec effort = Vec::Constant(INFINITY);    // N m
  Vec velocity = Vec::Constant(INFINITY);  // rad/s
  Vec lower = Vec::Constant(-INFINITY);    // rad; finite only with the position bound and a limited joint,
                                           // kPositionMargin inside the URDF's
  Vec upper = Vec::Constant(INFINITY);     // rad
  bool position = false;                   // the position bound is kept
  static JointLimitsN of(const robot::ModelN<N>& m, bool position = false);
};
using JointLimits = JointLimitsN<6>;

// The degenerated direction of this tick, for the braking-distance bound.
template <int N>
struct ApproachN {
  using Vec = robot::VecOf<N>;
  bool active = false;      // the scheme has a rho_r brake and the direction is defined
  Vec r = Vec::Zero();      // unit right singular vector of sigma_n, oriented: d sigma_n/dt = rate r^T qd
  double sigma = 0;         // sigma_n >= 0
  double rate = 0;          // |u_n^T J'(v_n) v_n| > 0
  Vec tau_r = Vec::Zero();  // M r (no velocity terms, no gravity)
};
using Approach = ApproachN<6>;

// The direction of sigma_n, the smallest task singular value, for a task of task_dof (6: the tool; 3: the
// wrist centre over joints 1-3 with wrist, else the tool point) with singular vectors u_n (task space, first
// task_dof entries) and v_n (joint space) at kinematics k: d sigma_n/dt along v_n is u_n^T J'(v_n) v_n, the
// Jdot qdot term at qdot = v_n. Inactive where that rate is 0 or not finite. tau_r is left to the caller.
template <int N>
ApproachN<N> approach_direction(const robot::ModelN<N>& m, const robot::KinematicsN<N>& k, int task_dof,
                                double sigma_n, const Vec6& u_n, const robot::VecOf<N>& v_n,
                                bool wrist = true) noexcept;

// The position bound of one tick (the header comment): -down_i <= qd_i + dt qdd*_i <= up_i.
template <int N>
struct PositionBoundN {
  using Vec = robot::VecOf<N>;
  Vec up = Vec::Constant(INFINITY), down = Vec::Constant(INFINITY);  // rad/s, >= 0
  Vec a = Vec::Constant(INFINITY);                                   // the decelerations planned with, rad/s^2
  Vec d_up = Vec::Constant(INFINITY), d_down = Vec::Constant(INFINITY);  // distance to each bound, rad
  robot::MatOf<N> M = robot::MatOf<N>::Zero();                       // mass matrix at q (the brake's torque)
};

using PositionBound = PositionBoundN<6>;

// Fills up, down and a at (q, qd) from f (tau at qdd* = 0) and the mass matrix M (stored in pb).
template <int N>
void position_bound(const JointLimitsN<N>& lim, double dt, const robot::VecOf<N>& q, const robot::VecOf<N>& qd,
                    const robot::VecOf<N>& f, const robot::MatOf<N>& M, PositionBoundN<N>& pb) noexcept;

// True when every next-sample speed qd + dt qdd keeps the position bound.
template <int N>
bool within_position(const PositionBoundN<N>& pb, double dt, const robot::VecOf<N>& qd,
                     const robot::VecOf<N>& qdd) noexcept;

// A part (kBrake = 1, kPull = 2) re-solved with some joints' shares of it fixed: solve(ctx, part, fixed,
// fixed_qdd, qdd) writes a part whose fixed joints are fixed_qdd's and whose others solve the part's task
// acceleration less what the fixed ones give; false where it has none (the caller keeps the part it has).
template <int N>
struct PartSolverN {
  using Vec = robot::VecOf<N>;
  using Mask = Eigen::Matrix<bool, N, 1>;
  bool (*solve)(const void* ctx, int part, const Mask& fixed, const Vec& fixed_qdd, Vec& qdd) noexcept = nullptr;
  const void* ctx = nullptr;
  // J^T a_pull: the pull's task acceleration on each joint's column, whose sign is the one a least-squares
  // solve with the joint held would push it (at rest, -K_P times the gradient of V = |eps|^2 / 2)
  Vec task_force = Vec::Zero();
};

// y_max of the header comment at f (INFINITY when no effort bounds the deceleration along r).
template <int N>
double approach_bound(const JointLimitsN<N>& lim, const robot::VecOf<N>& f, const ApproachN<N>& ap) noexcept;

// True when tau and the next-sample speeds qd + dt qdd keep every limit.
template <int N>
bool within_limits(const JointLimitsN<N>& lim, double dt, const robot::VecOf<N>& qd, const robot::VecOf<N>& qdd,
                   const robot::VecOf<N>& tau) noexcept;

// qdd_part[k], tau_part[k] = M qdd_part[k] (no velocity terms, no gravity); f = tau at qdd* = 0; ap active
// needs its tau_r. Writes qdd = sum s_k qdd_part[k] (+ the approach brake along r, the pull's component along
// r cut), tau = f + the same sum of torques (saturated when infeasible) and r. resolve (with pos) re-solves a
// brake or pull part that a position bound stops; a re-solved part's torque is pos->M times it.
template <int N>
void scale_to_limits(const JointLimitsN<N>& lim, double dt, const robot::VecOf<N>& qd, const robot::VecOf<N>& f,
                     const robot::VecOf<N> (&qdd_part)[kLimitParts], const robot::VecOf<N> (&tau_part)[kLimitParts],
                     robot::VecOf<N>& qdd, robot::VecOf<N>& tau, LimitReport& r,
                     const ApproachN<N>* ap = nullptr, const PositionBoundN<N>* pos = nullptr,
                     const PartSolverN<N>* resolve = nullptr) noexcept;

}  // namespace hdrac::control
