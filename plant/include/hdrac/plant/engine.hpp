// What the plant needs of a physics engine for an N-joint arm: the ODE world (world.hpp) and the MuJoCo
// world (mujoco_world.hpp) both provide it, and PlantN drives either through it, one physics step at a time.
#pragma once

#include <hdrac/robot/model.hpp>

#include <string>

namespace hdrac::plant {

template <int N>
class EngineN {
 public:
  using Vec = robot::VecOf<N>;
  virtual ~EngineN() = default;
  virtual void set_state(const Vec& q, const Vec& qd) = 0;
  virtual void set_velocity(const Vec& qd) = 0;
  // One physics step of dt s with the joint torques tau held over it; false when the engine fails.
  virtual bool step(double dt, const Vec& tau) = 0;
  // While on, every joint rate is driven to zero with at most limit[i] N m.
  virtual void set_brake(bool on, const Vec& limit) = 0;
  virtual bool braking() const = 0;
  virtual const Vec& q() const = 0;
  virtual const Vec& qd() const = 0;
  virtual const Vec& brake_torque() const = 0;
  // Constraint drift, m (0 for an engine in joint coordinates).
  virtual double joint_separation() const = 0;
  virtual std::string engine_name() const = 0;     // "ode" or "mujoco"
  virtual std::string engine_version() const = 0;  // the library's version
};

}  // namespace hdrac::plant
