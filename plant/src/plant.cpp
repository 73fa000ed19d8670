#include "hdrac/plant/plant.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

namespace hdrac::plant {

Plant::Plant(const robot::Model& m, const Scenario& s)
    : model_(m),
      cfg_(s.plant),
      kick_(s.disturbance),
      world_(m, WorldOptions{s.gravity, s.plant.payload}),
      period_(s.controller.period),
      dt_(s.plant.physics_step) {
  if (!(period_ > 0) || !(dt_ > 0)) throw std::runtime_error("plant: the control period and physics step must be positive");
  substeps_ = int(std::lround(period_ / dt_));
  if (substeps_ < 1 || std::abs(substeps_ * dt_ - period_) > 1e-9 * period_)
    throw std::runtime_error("plant.physics_step must divide controller.period");
  dt_ = period_ / substeps_;
  period_us_ = std::llround(period_ * 1e6);
  if (std::abs(period_us_ * 1e-6 - period_) > 1e-12) throw std::runtime_error("controller.period must be a whole number of microseconds");
  if (kick_.enabled && (kick_.joint < 1 || kick_.joint > kDof)) throw std::runtime_error("disturbance.joint must be 1..6");
  limits_ = m.effort_limits();
  q0_ = hdrac::initial_joints(m, s);
  reset();
}

void Plant::reset() { reset(q0_, Vec6::Zero()); }

void Plant::reset(const Vec6& q, const Vec6& qd) {
  world_.set_state(q, qd);
  world_.set_brake(false, limits_);
  tau_applied_.setZero();
  k_ = 0;
  kicked_ = false;
  rng_.seed(cfg_.noise_seed);
  normal_.reset();
}

int64_t Plant::utime() const { return k_ * period_us_; }
double Plant::time() const { return double(k_) * period_; }

bool Plant::step_period(const Vec6& tau_cmd, bool brake) {
  if (kick_.enabled && !kicked_ && double(k_) * period_ >= kick_.time - 1e-12) {
    Vec6 qd = world_.qd();
    qd[kick_.joint - 1] += kick_.delta_velocity;
    world_.set_velocity(qd);
    kicked_ = true;
  }
  Vec6 tau = brake ? Vec6::Zero() : tau_cmd;
  if (!brake && cfg_.torque_noise > 0) {
    for (int i = 0; i < kDof; ++i) tau[i] += cfg_.torque_noise * normal_(rng_);
    if (cfg_.enforce_torque_limits)  // a drive saturates whatever the noise
      for (int i = 0; i < kDof; ++i) tau[i] = std::clamp(tau[i], -limits_[i], limits_[i]);
  }
  if (brake != world_.braking()) world_.set_brake(brake, limits_);
  Vec6 brake_sum = Vec6::Zero();
  for (int s = 0; s < substeps_; ++s) {
    Vec6 t = tau;
    for (int i = 0; i < kDof; ++i) t[i] -= cfg_.friction[i] * world_.qd()[i];  // viscous friction
    if (!world_.step(dt_, t)) return false;
    brake_sum += world_.brake_torque();
  }
  tau_applied_ = brake ? Vec6(brake_sum / substeps_) : tau;
  ++k_;
  return true;
}

}  // namespace hdrac::plant
