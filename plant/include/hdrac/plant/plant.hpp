// The plant one control period at a time: the ODE world (world.hpp) plus what a real arm adds or loses
// between commands: the torque held over the period (zero-order hold), optional model mismatch (viscous
// friction, payload, torque noise with a fixed seed), the disturbance kick, and the brake. Pure simulation:
// no LCM, no clocks; the daemon and the tests drive it identically.
#pragma once

#include <hdrac/common/config.hpp>
#include <hdrac/common/initial_state.hpp>  // the start joints: hdrac::initial_joints(model, scenario)
#include <hdrac/robot/model.hpp>

#include <cstdint>
#include <random>
#include <string>

#include "hdrac/plant/world.hpp"

namespace hdrac::plant {

class Plant {
 public:
  Plant(const robot::Model& m, const Scenario& s);

  // Back to the initial state at t = 0 (and the noise generator to its seed).
  void reset();
  void reset(const Vec6& q, const Vec6& qd);

  // Integrates one control period holding `tau` (N m, already validated and limited) or, with brake = true,
  // holding the joints by the brake motors (limited to the URDF's effort). Applies the disturbance kick at
  // the start of the first period beginning at or after its time. Returns false on an ODE failure.
  bool step_period(const Vec6& tau, bool brake);

  int64_t period_index() const { return k_; }   // periods integrated since reset
  int64_t utime() const;                        // k * period, microseconds (exact integer arithmetic)
  double time() const;                          // s
  double period() const { return period_; }
  int substeps() const { return substeps_; }
  const Vec6& q() const { return world_.q(); }
  const Vec6& qd() const { return world_.qd(); }
  // Actuator torque over the last period: the command plus noise, or the brake's mean torque, N m.
  const Vec6& torque_applied() const { return tau_applied_; }
  bool kicked() const { return kicked_; }
  World& world() { return world_; }
  const Vec6& limits() const { return limits_; }
  const Vec6& initial_q() const { return q0_; }

 private:
  const robot::Model& model_;
  PlantConfig cfg_;
  DisturbanceConfig kick_;
  World world_;
  double period_, dt_;
  int64_t period_us_;
  int substeps_;
  Vec6 limits_, q0_, tau_applied_ = Vec6::Zero();
  int64_t k_ = 0;
  bool kicked_ = false;
  std::mt19937_64 rng_;
  std::normal_distribution<double> normal_{0.0, 1.0};
};

}  // namespace hdrac::plant
