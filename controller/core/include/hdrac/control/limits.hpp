// The limit-aware law (controller.limits: scale). qdd* is linear in its parts, and so is the computed torque
// tau = M qdd* + f. The parts, in order of priority:
//   0 hold:  what holds the arm: the position task's PD on joints 4-6 (gravity is in f, never scaled);
//   1 brake: -Kd v, -Jdot qd and the rho_r term, through the scheme's damped solve;
//   2 pull:  Kp eps (and the desired velocity and acceleration feed-forward), through the same solve.
// Each part k gets the largest factor s_k in [0, 1] that keeps, given the parts before it,
//   |tau_i| <= effort_i             (tau = f + sum_k s_k M qdd_k)
//   |qd_i + dt qdd*_i| <= velocity_i (the joint speed at the next sample)
// for every joint. A bound already exceeded before a part admits only the share of it that does not take
// the joint farther out. Where f alone exceeds an effort (gravity and velocity terms no torque can hold)
// the tick is infeasible: the pull is dropped, the command brakes and is saturated at the efforts.
// Allocation-free, deterministic; never clips a torque except in that infeasible case.
#pragma once

#include <hdrac/robot/model.hpp>

namespace hdrac::control {

using robot::Vec6;

enum class LimitKind : int { None = 0, Torque = 1, Speed = 2 };  // the values of controller_status_t LIMIT_*

constexpr int kLimitParts = 3;  // hold, brake, pull

struct LimitReport {
  double scale[kLimitParts] = {1, 1, 1};
  int joint[kLimitParts] = {0, 0, 0};  // 1-based joint whose bound set the factor; 0: none
  LimitKind kind[kLimitParts] = {LimitKind::None, LimitKind::None, LimitKind::None};
  bool infeasible = false;             // f alone beyond an effort: saturated and braking
  bool speed_exceeded = false;         // a joint was already beyond its speed limit
};

// The limits the law keeps. A non-positive or non-finite entry means no limit on that joint.
struct JointLimits {
  Vec6 effort = Vec6::Constant(INFINITY);    // N m
  Vec6 velocity = Vec6::Constant(INFINITY);  // rad/s
  static JointLimits of(const robot::Model& m);
};

// qdd_part[k], tau_part[k] = M qdd_part[k] (no velocity terms, no gravity); f = tau at qdd* = 0.
// Writes qdd = sum s_k qdd_part[k], tau = f + sum s_k tau_part[k] (saturated when infeasible) and r.
void scale_to_limits(const JointLimits& lim, double dt, const Vec6& qd, const Vec6& f,
                     const Vec6 (&qdd_part)[kLimitParts], const Vec6 (&tau_part)[kLimitParts], Vec6& qdd,
                     Vec6& tau, LimitReport& r) noexcept;

}  // namespace hdrac::control
