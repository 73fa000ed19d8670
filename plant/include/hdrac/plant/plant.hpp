// The plant one control period at a time: the physics engine (the ODE world, world.hpp, or the MuJoCo
// world, mujoco_world.hpp, chosen by PlantSetupN::engine) plus what a real arm adds or loses
// between commands: the torque held over the period (zero-order hold), optional model mismatch (viscous
// friction, payload, torque noise with a fixed seed), the disturbance kick, and the brake. Pure simulation:
// no LCM, no clocks; the daemon and the tests drive it identically. PlantN<N> simulates an N-joint model
// from a PlantSetupN<N>; Plant, the 6-joint plant, is also built straight from a scenario.
#pragma once

#include <hdrac/config/config.hpp>
#include <hdrac/config/initial_state.hpp>  // the start joints: hdrac::initial_joints(model, scenario)
#include <hdrac/robot/model.hpp>

#include <cstdint>
#include <memory>
#include <random>
#include <string>
#include <type_traits>

#include "hdrac/plant/engine.hpp"
#include "hdrac/plant/world.hpp"

namespace hdrac::plant {

// Everything the plant reads, for N joints.
template <int N>
struct PlantSetupN {
  using Vec = robot::VecOf<N>;
  Vec3 gravity{0, 0, -9.81};
  double period = 0.003;          // control period, s
  double physics_step = 0.001;    // s; divides the period
  Vec friction = Vec::Zero();     // viscous, N m s/rad
  double payload = 0.0;           // kg at the tool point
  double torque_noise = 0.0;      // N m, standard deviation, per joint and period
  unsigned noise_seed = 1;
  bool enforce_torque_limits = false;  // the noisy torque saturates at the URDF's effort
  bool enforce_position_limits = false;  // joint stops at the URDF's lower/upper limits (step_period)
  DisturbanceConfig disturbance;  // the kick (joint 1-based)
  Vec q0 = Vec::Zero();           // start joints, rad
  Vec qd0 = Vec::Zero();          // start joint velocities, rad/s
  std::string engine = "ode";     // ode or mujoco (mujoco_world.hpp)
  std::string mjcf;               // mujoco: an MJCF model to load instead of the URDF (robot.mjcf)
  double ode_erp = WorldOptions{}.erp;  // ode: error reduction (no scenario key: tools/hdrac agree varies it)
};
using PlantSetup = PlantSetupN<6>;

// A scenario's plant: its plant, controller.period, gravity and disturbance blocks, and its start joints and
// velocities (hdrac::initial_joints, hdrac::initial_velocities). Throws ConfigError.
template <int N>
PlantSetupN<N> plant_setup(const robot::ModelN<N>& m, const Scenario& s);

template <int N>
class PlantN {
 public:
  using Vec = robot::VecOf<N>;
  PlantN(const robot::ModelN<N>& m, const PlantSetupN<N>& setup);
  PlantN(const robot::ModelN<N>& m, const Scenario& s) : PlantN(m, plant_setup(m, s)) {}

  // Back to the initial state (q0, qd0) at t = 0 (and the noise generator to its seed).
  void reset();
  void reset(const Vec& q, const Vec& qd);

  // Integrates one control period holding `tau` (N m, already validated and limited) or, with brake = true,
  // holding the joints by the brake motors (limited to the URDF's effort). Applies the disturbance kick at
  // the start of the first period beginning at or after its time. With enforce_position_limits, after each
  // physics step a joint beyond a finite URDF limit is put back on it and its velocity into the stop is
  // removed, the other joints' unchanged (an inelastic stop); every entry into a stop is a hit. Returns
  // false on an engine failure.
  bool step_period(const Vec& tau, bool brake);

  int64_t utime() const;                        // k * period, microseconds (exact integer arithmetic)
  double time() const;                          // s
  double period() const { return period_; }
  int substeps() const { return substeps_; }
  const Vec& q() const { return world_->q(); }
  const Vec& qd() const { return world_->qd(); }
  // Actuator torque over the last period: the command plus noise, or the brake's mean torque, N m.
  const Vec& torque_applied() const { return tau_applied_; }
  bool kicked() const { return kicked_; }
  EngineN<N>& world() { return *world_; }
  const EngineN<N>& world() const { return *world_; }
  const Vec& limits() const { return limits_; }
  const Vec& initial_q() const { return setup_.q0; }
  // Entries into a joint stop since the last reset, per joint (0 without enforce_position_limits).
  const Eigen::Matrix<int64_t, N, 1>& limit_hits() const { return hits_; }
  int64_t limit_hits_total() const { return hits_.sum(); }

 private:
  void stop_at_limits();
  const robot::ModelN<N>& model_;
  PlantSetupN<N> setup_;
  double period_, dt_;
  std::unique_ptr<EngineN<N>> world_;
  int64_t period_us_;
  int substeps_;
  Vec limits_, tau_applied_ = Vec::Zero();
  Vec lower_, upper_;                       // the stops, rad (+-inf: none)
  Eigen::Matrix<int64_t, N, 1> hits_ = Eigen::Matrix<int64_t, N, 1>::Zero();
  Eigen::Matrix<bool, N, 1> on_stop_ = Eigen::Matrix<bool, N, 1>::Constant(false);  // held by a stop last step
  int64_t k_ = 0;
  bool kicked_ = false;
  std::mt19937_64 rng_;
  std::normal_distribution<double> normal_{0.0, 1.0};
};
using Plant = PlantN<6>;
using Plant7 = PlantN<7>;

}  // namespace hdrac::plant
