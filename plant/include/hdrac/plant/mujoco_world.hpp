// The MuJoCo world of a robot::ModelN (6 or 7 joints): the model's URDF compiled by MuJoCo's own URDF
// compiler (inertias as the URDF gives them, no inertia from geometry), every joint off the chain (gripper
// fingers) made fixed, as the model locks them at 0; no joint damping, friction, armature, stiffness or
// range limits; contacts disabled; gravity from the options; stepped by mj_step with RK4 (docs/plant.md).
// The torque is MuJoCo's qfrc_applied, held over the step.
//
// MuJoCo's compiler refuses a body whose principal moments break A + B >= C, and the PUMA's URDF has two
// (link 1, whose moments about x and y do not enter its dynamics, and link 3, whose do: 0.066 + 0.0125 <
// 0.086 kg m^2). The dynamics need no such rule, only positive moments, so each such link is compiled with
// c E added to its inertia (c the smallest shift that satisfies the rule, plus 1 % of the trace), which keeps
// its principal axes, and c is taken off the compiled principal moments again: MuJoCo simulates the URDF's
// inertia exactly. The constructor checks that MuJoCo's mass matrix at q = 0 and at `check_q` equals
// robot::mass_matrix to `mass_tolerance` relative (max-norm), and throws MujocoError (one line) otherwise,
// or when MuJoCo cannot compile the model. A payload is merged into the compiled body of the last joint
// (with_payload's point mass, placed by the tool point's position at q = 0), and the check is then against the
// model with the same payload.
#pragma once

#include <hdrac/robot/model.hpp>

#include <memory>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "hdrac/plant/engine.hpp"

namespace hdrac::plant {

struct MujocoError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

struct MujocoOptions {
  robot::Vec3 gravity{0, 0, -9.81};
  double timestep = 0.001;       // s; the step() dt must equal it
  double mass_tolerance = 1e-9;  // relative, max-norm
  // An MJCF file to load instead of the model's URDF: its hinges named as the model's joints, the model's
  // tool_link a body or site of it, no other degree of freedom.
  std::string mjcf{};
  double payload = 0.0;  // kg at the tool point, merged into the last link (plant.mismatch.payload)
};

// The URDF text MuJoCo compiles for a model (the model's file with the joints off the chain fixed and the
// shifted inertias), and each shifted link with its shift c, kg m^2.
struct MujocoUrdf {
  std::string xml;
  std::vector<std::pair<std::string, double>> shifts;
};
template <int N>
MujocoUrdf mujoco_urdf(const robot::ModelN<N>& model);
// Writes the MJCF MuJoCo makes of that URDF (mj_loadXML, the shifted moments restored, mj_saveLastXML) to
// `path`: the form robot.mjcf reads. Throws MujocoError.
template <int N>
void write_mjcf(const robot::ModelN<N>& model, const std::string& path);

template <int N>
class MujocoWorldN final : public EngineN<N> {
 public:
  using Vec = robot::VecOf<N>;
  MujocoWorldN(const robot::ModelN<N>& model, const MujocoOptions& opt, const Vec& check_q);
  ~MujocoWorldN() override;
  MujocoWorldN(const MujocoWorldN&) = delete;
  MujocoWorldN& operator=(const MujocoWorldN&) = delete;

  void set_state(const Vec& q, const Vec& qd) override;
  void set_velocity(const Vec& qd) override;
  bool step(double dt, const Vec& tau) override;
  void set_brake(bool on, const Vec& limit) override;
  bool braking() const override { return braking_; }
  const Vec& q() const override { return q_; }
  const Vec& qd() const override { return qd_; }
  const Vec& brake_torque() const override { return brake_tau_; }
  double joint_separation() const override { return 0.0; }
  std::string engine_name() const override { return "mujoco"; }
  std::string engine_version() const override;

  // MuJoCo's joint-space mass matrix at q (the state is restored afterwards).
  robot::MatOf<N> mass_matrix(const Vec& q);
  // max|M_mujoco(q) - robot::mass_matrix(q)| / max|robot::mass_matrix(q)|, the model's payload merged
  double mass_matrix_error(const Vec& q);
  int nq() const;

 private:
  void read();
  void add_payload(int body, double kg);
  struct Impl;
  std::unique_ptr<Impl> impl_;
  const robot::ModelN<N> model_;  // with the payload
  Vec q_ = Vec::Zero(), qd_ = Vec::Zero(), brake_tau_ = Vec::Zero(), brake_limit_ = Vec::Zero();
  bool braking_ = false;
};
using MujocoWorld = MujocoWorldN<6>;
using MujocoWorld7 = MujocoWorldN<7>;

}  // namespace hdrac::plant
