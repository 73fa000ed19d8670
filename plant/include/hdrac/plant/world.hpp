// The ODE world of a robot::ModelN (6 or 7 joints): one rigid body per link (mass, centre of mass and inertia
// from the URDF, with the links fixed to it merged in), one hinge per joint about the joint's axis, gravity,
// stepped by dWorldStep (ODE 0.16, double precision). World is the 6-joint world.
//
// Order (ODE's demos): dInitODE2 -> world -> bodies and masses at q = 0 -> hinges (anchor and axis set at
// q = 0, so dJointGetHingeAngle reads q) -> bodies moved to the start pose -> steps -> destroy -> dCloseODE.
// ODE's implicit gyroscopic term is switched off on every body and the exact explicit one, -w x (R I R^T) w,
// is added before each step (ODE's own implicit scheme is 3x less accurate at 3 rad/s: docs/plant.md).
// Joint angles are unwrapped across steps, so q is continuous beyond +-pi (the PUMA's joints 2, 3 and 6 and
// every UR5 joint but the elbow range past it).
// ODE's fatal errors and internal assertion failures print one line and exit the process with status 3
// (the plant's fault status) instead of aborting.
#pragma once

#include <hdrac/robot/model.hpp>

#include "hdrac/plant/engine.hpp"

#include <array>
#include <memory>

namespace hdrac::plant {

using robot::Mat3;
using robot::Vec3;
using robot::Vec6;
constexpr int kDof = robot::kDof;

struct WorldOptions {
  Vec3 gravity{0, 0, -9.81};
  double payload = 0.0;          // kg, a point mass at the tool point, merged into the last link
  bool ode_gyroscopic = false;   // true: ODE's own implicit gyroscopic term instead (for comparison only)
  double erp = 0.8;              // ODE error reduction (docs/plant.md)
  double cfm = 1e-10;            // ODE constraint force mixing
};

template <int N>
class WorldN final : public EngineN<N> {
 public:
  using Vec = robot::VecOf<N>;
  WorldN(const robot::ModelN<N>& model, const WorldOptions& opt = {});
  ~WorldN() override;
  WorldN(const WorldN&) = delete;
  WorldN& operator=(const WorldN&) = delete;

  // Places every body at the pose and velocity of (q, qd) (exact, no constraint error afterwards).
  void set_state(const Vec& q, const Vec& qd) override;
  // Replaces the joint rates, keeping the pose (the disturbance kick).
  void set_velocity(const Vec& qd) override;

  // One dWorldStep of `dt` s with the joint torques `tau` (N m, +tau turns the child link positively about
  // the joint axis, the reaction goes to the parent). When the brake is on, hinge motors drive every joint
  // rate to zero with at most brake_limit[i] N m and tau should be zero. Returns false when ODE fails.
  bool step(double dt, const Vec& tau) override;
  void set_brake(bool on, const Vec& brake_limit) override;
  bool braking() const override { return braking_; }

  const Vec& q() const override { return q_; }    // joint angles, rad (unwrapped)
  const Vec& qd() const override { return qd_; }  // joint rates, rad/s
  // Torque the brake motors applied in the last step about each axis, N m (0 when the brake is off).
  const Vec& brake_torque() const override { return brake_tau_; }
  // Constraint drift: the largest distance between the two anchors of a hinge (one on each body), m.
  double joint_separation() const override;
  std::string engine_name() const override { return "ode"; }
  std::string engine_version() const override;
  // The mass and inertia actually simulated for each link (payload merged into the last link).
  const robot::Link& body_link(int i) const { return links_[size_t(i)]; }

 private:
  void read_joints();
  struct Impl;
  std::unique_ptr<Impl> impl_;
  const robot::ModelN<N>& model_;
  std::array<robot::Link, N> links_;
  Vec q_ = Vec::Zero(), qd_ = Vec::Zero(), brake_tau_ = Vec::Zero();
  bool braking_ = false;
};
using World = WorldN<6>;
using World7 = WorldN<7>;

}  // namespace hdrac::plant
