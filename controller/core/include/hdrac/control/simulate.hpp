// The ideal computed-torque closed loop of the paper's analysis: the plant realises qdd = qdd* exactly,
// held over each period dt (q += dt qd + dt^2/2 qdd*, qd += dt qdd*). For tests, benchmarks and results.
#pragma once

#include <hdrac/control/controller.hpp>
#include <vector>

namespace hdrac::control {

struct Kick {
  bool enabled = false;
  double time = 2.0;            // s; applied at the first tick with t >= time - dt/2
  int joint = 4;                // 1-based
  double delta_velocity = 0.5;  // rad/s added to that joint's rate
};

struct IdealSimSetup {
  Vec6 q0 = Vec6::Zero();
  Vec6 qd0 = Vec6::Zero();
  Input target;                 // target, desired velocity/acceleration, hold_q456; q, qd are overwritten
  bool hold_from_start = true;  // hold_q456 = q0's joints 4-6 (what the daemon does)
  double duration = 3.0;        // s
  double dt = 0.0;              // s; 0 means the controller's period
  Kick kick;
};

struct IdealSimSample {
  double t = 0;
  Vec6 q = Vec6::Zero(), qd = Vec6::Zero();
  Status status = Status::Ok;
  Diagnostics diag;  // of the command computed at t (qdd*, tau, errors, damping)
};

// One sample per tick, t = 0, dt, ..., including the state at `duration` (its command computed too).
std::vector<IdealSimSample> simulate_ideal(const Controller& c, const IdealSimSetup& setup);

}  // namespace hdrac::control
