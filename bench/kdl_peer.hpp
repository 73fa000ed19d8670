// The benchmark's peer of the controller tick: the core's own law (hdrac/control/law.hpp: task errors,
// damping, the SVD or closed-form Table I solve), as hdrac::control::Controller::step calls it, but with
// every model routine taken from Orocos KDL on a KDL chain built from the same robot::Model: forward kinematics
// (ChainFkSolverPos_recursive), the Jacobian (ChainJntToJacSolver), Jdot qdot (ChainJntToJacDotSolver) and
// computed torque (ChainIdSolver_RNE). The ratio hdrac / peer therefore measures hdrac's model library
// against KDL's for one whole tick.
#pragma once

#include <kdl/chain.hpp>
#include <kdl/chainfksolverpos_recursive.hpp>
#include <kdl/chainidsolver_recursive_newton_euler.hpp>
#include <kdl/chainjnttojacdotsolver.hpp>
#include <kdl/chainjnttojacsolver.hpp>
#include <kdl/jntarrayvel.hpp>

#include <memory>
#include <vector>

#include <hdrac/control/controller.hpp>

namespace hdrac::bench {

using control::Mat3;
using control::Mat6;
using control::Vec3;
using control::Vec6;

// A KDL chain of the model, as kdl_parser builds one from a URDF: segment i has joint i (a rotation about the
// z axis of its origin frame) and tip frame = link i; a last fixed segment carries the tool frame. Each
// segment's inertia is its link's (mass, centre of mass, inertia about it, link frame).
template <int N>
KDL::Chain kdl_chain(const robot::ModelN<N>& m);

// KDL's solvers on one chain (Jdot qdot in the hybrid representation, RNE with gravity) and their work
// arrays, sized by the chain.
class KdlSolvers {
 protected:
  KdlSolvers(KDL::Chain chain, const Vec3& gravity);
  KDL::Chain chain_;
  std::unique_ptr<KDL::ChainFkSolverPos_recursive> fk_;
  std::unique_ptr<KDL::ChainJntToJacSolver> jac_;
  std::unique_ptr<KDL::ChainJntToJacDotSolver> jacdot_;
  std::unique_ptr<KDL::ChainIdSolver_RNE> rne_;
  KDL::JntArray q_, qd_, qdd_, tau_;
  KDL::JntArrayVel qv_;
  KDL::Jacobian J_;
  KDL::Twist jdqd_;
  KDL::Wrenches f_ext_;
  std::vector<KDL::Frame> frames_;
};

class KdlPeer : private KdlSolvers {
 public:
  KdlPeer(const robot::Model& m, const ControllerConfig& c, const Vec3& gravity);
  // The tick of Controller::step with KDL's model routines; same Input, same Output fields.
  control::Status step(const control::Input& in, control::Output& out);

  // Component calls, for the component table (each on this peer's chain, q/qd set by set_state).
  void set_state(const robot::Vec6& q, const robot::Vec6& qd);
  void fk_all();       // all segment frames
  void jacobian();     // tool Jacobian
  void jdot_qdot();    // tool Jdot qdot
  void rne(const robot::Vec6& qdd);
  const KDL::JntArray& torque() const { return tau_; }
  const KDL::Jacobian& jac() const { return J_; }
  const std::vector<KDL::Frame>& frames() const { return frames_; }
  const KDL::Twist& jdqd() const { return jdqd_; }

 private:
  robot::Model model_;
  ControllerConfig c_;
  Vec3 g_;
};

// The peer of the N-joint law's tick (arm_task_law: svd/dlsm, the tool frame or the tool point) for any arm
// (the bench's 7-joint rows): KDL's forward kinematics, tool Jacobian, Jdot qdot and RNE.
template <int N>
class KdlArmPeer : private KdlSolvers {
 public:
  KdlArmPeer(const robot::ModelN<N>& m, const ControllerConfig& c, const Vec3& gravity);
  control::Status step(const control::InputN<N>& in, control::OutputN<N>& out);

 private:
  ControllerConfig c_;
};

}  // namespace hdrac::bench
