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

template <int N>
struct IdealSimSetupN {
  using Vec = robot::VecOf<N>;
  Vec q0 = Vec::Zero();
  Vec qd0 = Vec::Zero();
  InputN<N> target;                 // target, desired velocity/acceleration, hold_q456; q, qd are overwritten
  bool hold_from_start = true;  // hold_q456 = q0's joints 4-6 (what the daemon does)
  double duration = 3.0;        // s
  double dt = 0.0;              // s; 0 means the controller's period
  Kick kick;
};
using IdealSimSetup = IdealSimSetupN<6>;

template <int N>
struct IdealSimSampleN {
  using Vec = robot::VecOf<N>;
  double t = 0;
  Vec q = Vec::Zero(), qd = Vec::Zero();
  Status status = Status::Ok;
  DiagnosticsN<N> diag;  // of the command computed at t (qdd*, tau, errors, damping)
};
using IdealSimSample = IdealSimSampleN<6>;

// One sample per tick, t = 0, dt, ..., including the state at `duration` (its command computed too).
template <int N>
std::vector<IdealSimSampleN<N>> simulate_ideal(const ControllerN<N>& c, const IdealSimSetupN<N>& setup);

}  // namespace hdrac::control
