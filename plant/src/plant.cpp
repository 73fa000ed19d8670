#include "hdrac/plant/plant.hpp"

#include "hdrac/plant/mujoco_world.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

namespace hdrac::plant {

template <int N>
PlantSetupN<N> plant_setup(const robot::ModelN<N>& m, const Scenario& s) {
  PlantSetupN<N> p;
  p.gravity = s.gravity;
  p.period = s.controller.period;
  p.physics_step = s.plant.physics_step;
  p.friction = hdrac::joint_list(m, s.plant.friction, "plant.mismatch.friction");
  p.payload = s.plant.payload;
  p.torque_noise = s.plant.torque_noise;
  p.noise_seed = s.plant.noise_seed;
  p.enforce_torque_limits = s.plant.enforce_torque_limits;
  p.enforce_position_limits = s.plant.enforce_position_limits;
  p.disturbance = s.disturbance;
  p.q0 = hdrac::initial_joints(m, s);
  p.qd0 = hdrac::initial_velocities(m, s, p.q0);
  p.engine = s.plant.engine;
  p.mjcf = s.mjcf;
  return p;
}
template PlantSetupN<6> plant_setup(const robot::ModelN<6>&, const Scenario&);
template PlantSetupN<7> plant_setup(const robot::ModelN<7>&, const Scenario&);

template <int N>
PlantN<N>::PlantN(const robot::ModelN<N>& m, const PlantSetupN<N>& setup)
    : model_(m),
      setup_(setup),
      period_(setup.period),
      dt_(setup.physics_step) {
  if (!(period_ > 0) || !(dt_ > 0)) throw std::runtime_error("plant: the control period and physics step must be positive");
  substeps_ = int(std::lround(period_ / dt_));
  if (substeps_ < 1 || std::abs(substeps_ * dt_ - period_) > 1e-9 * period_)
    throw std::runtime_error("plant.physics_step must divide controller.period");
  dt_ = period_ / substeps_;
  if (setup_.engine != "mujoco" && !setup_.mjcf.empty()) throw std::runtime_error("robot.mjcf needs plant.engine: mujoco");
  if (setup_.engine == "ode") {
    WorldOptions wo{setup.gravity, setup.payload};
    wo.erp = setup.ode_erp;
    world_ = std::make_unique<WorldN<N>>(m, wo);
  } else if (setup_.engine == "mujoco") {
    world_ = std::make_unique<MujocoWorldN<N>>(m, MujocoOptions{setup.gravity, dt_, 1e-9, setup_.mjcf, setup_.payload},
                                               setup_.q0);
  } else {
    throw std::runtime_error("plant.engine must be ode or mujoco, got \"" + setup_.engine + "\"");
  }
  period_us_ = std::llround(period_ * 1e6);
  if (std::abs(period_us_ * 1e-6 - period_) > 1e-12) throw std::runtime_error("controller.period must be a whole number of microseconds");
  const DisturbanceConfig& kick = setup_.disturbance;
  if (kick.enabled && (kick.joint < 1 || kick.joint > N))
    throw std::runtime_error("disturbance.joint must be 1.." + std::to_string(N));
  limits_ = m.effort_limits();
  lower_ = Vec::Constant(-INFINITY);
  upper_ = Vec::Constant(INFINITY);
  if (setup_.enforce_position_limits)
    for (int i = 0; i < N; ++i) {
      const robot::Joint& j = m.joints[size_t(i)];
      if (std::isfinite(j.lower) && std::isfinite(j.upper) && j.lower < j.upper) {
        lower_[i] = j.lower;
        upper_[i] = j.upper;
      }
    }
  reset();
}

template <int N>
void PlantN<N>::reset() {
  reset(setup_.q0, setup_.qd0);
}

template <int N>
void PlantN<N>::reset(const Vec& q, const Vec& qd) {
  world_->set_state(q, qd);
  world_->set_brake(false, limits_);
  tau_applied_.setZero();
  hits_.setZero();
  on_stop_.setConstant(false);
  k_ = 0;
  kicked_ = false;
  rng_.seed(setup_.noise_seed);
  normal_.reset();
}

template <int N>
int64_t PlantN<N>::utime() const {
  return k_ * period_us_;
}
template <int N>
double PlantN<N>::time() const {
  return double(k_) * period_;
}

template <int N>
bool PlantN<N>::step_period(const Vec& tau_cmd, bool brake) {
  const DisturbanceConfig& kick = setup_.disturbance;
  if (kick.enabled && !kicked_ && double(k_) * period_ >= kick.time - 1e-12) {
    Vec qd = world_->qd();
    qd[kick.joint - 1] += kick.delta_velocity;
    world_->set_velocity(qd);
    kicked_ = true;
  }
  Vec tau = brake ? Vec::Zero() : tau_cmd;
  if (!brake && setup_.torque_noise > 0) {
    for (int i = 0; i < N; ++i) tau[i] += setup_.torque_noise * normal_(rng_);
    if (setup_.enforce_torque_limits)  // a drive saturates whatever the noise
      for (int i = 0; i < N; ++i) tau[i] = std::clamp(tau[i], -limits_[i], limits_[i]);
  }
  if (brake != world_->braking()) world_->set_brake(brake, limits_);
  Vec brake_sum = Vec::Zero();
  for (int s = 0; s < substeps_; ++s) {
    Vec t = tau;
    for (int i = 0; i < N; ++i) t[i] -= setup_.friction[i] * world_->qd()[i];  // viscous friction
    if (!world_->step(dt_, t)) return false;
    if (setup_.enforce_position_limits) stop_at_limits();
    brake_sum += world_->brake_torque();
  }
  tau_applied_ = brake ? Vec(brake_sum / substeps_) : tau;
  ++k_;
  return true;
}

template <int N>
void PlantN<N>::stop_at_limits() {
  Vec q = world_->q(), qd = world_->qd();
  bool moved = false;
  for (int i = 0; i < N; ++i) {
    const bool below = q[i] < lower_[i], above = q[i] > upper_[i];
    if (!below && !above) {
      on_stop_[i] = false;
      continue;
    }
    q[i] = below ? lower_[i] : upper_[i];
    if (below ? qd[i] < 0 : qd[i] > 0) qd[i] = 0;
    if (!on_stop_[i]) ++hits_[i];
    on_stop_[i] = true;
    moved = true;
  }
  if (moved) world_->set_state(q, qd);
}

template class PlantN<6>;
template class PlantN<7>;

}  // namespace hdrac::plant
