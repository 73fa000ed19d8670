// One control tick split at its seam with the model routines. Controller::step feeds the law with the
// model library's kinematics and computed torque; the benchmark's peer feeds the same law with Orocos
// KDL's, so the two ticks differ only in the model routines. All of it allocates nothing and throws nothing.
//
//   Vec4 q_d;  if (check_input(in, q_d) != Status::Ok) ...    // finite inputs, normalised target quaternion
//   TaskKinematics k = ...;                                    // from any kinematics provider, at in.q
//   Status s = task_law(model, config, in, q_d, k, qdd, out.diag);  // qdd* (the brake on a bad status)
//   s = finish_tick(s, qdd, tau_of(qdd), out);                 // tau = M qdd* + f from any RNEA
// The limit-aware law passes a LawParts to task_law and scales the parts (limits.hpp) before finish_tick.
#pragma once

#include <hdrac/control/controller.hpp>

namespace hdrac::control {

// What the law reads from the kinematics at q, base frame.
struct TaskKinematics {
  Vec3 tool_p = Vec3::Zero();
  Mat3 tool_R = Mat3::Identity();
  Vec3 wrist_center = Vec3::Zero();
  Mat3 R03 = Mat3::Identity(), R05 = Mat3::Identity();  // frames 3 and 5: the rotations of J^s (39)
  // Pose task: the tool Jacobian and Jdot qdot. Position task: J.topLeftCorner<3, 3>() holds the wrist
  // centre's Jacobian over joints 1-3 and jdqd.head<3>() its Jdot qdot; the rest is not read.
  Mat6 J = Mat6::Zero();
  Vec6 jdqd = Vec6::Zero();
  // controller.arrival_rate: J'(v) v for a joint velocity v (the Jdot qdot term at qdot = v; the position
  // task reads its first three rows), from the same provider; null: the paper's rho_r.
  void (*jdot_along)(const void* ctx, const Vec6& v, Vec6& jv) = nullptr;
  const void* jdot_ctx = nullptr;
};

// qdd* = hold + brake + pull (limits.hpp): the parts the limit-aware law scales.
enum LawPart { kHold = 0, kBrake = 1, kPull = 2 };
template <int N>
struct LawPartsN {
  using Vec = robot::VecOf<N>;
  Vec qdd[3] = {Vec::Zero(), Vec::Zero(), Vec::Zero()};
  // The task Jacobian's smallest (task) singular value and its singular vectors (task space, first task_dof
  // entries; joint space), in every variant.
  double sigma_n = 0;
  Vec6 u_n = Vec6::Zero();
  Vec v_n = Vec::Zero();
  bool direction_fallback = false;  // dddlsm pose task: the direct form failed its check; from the eigen-solve
  // controller.position_resolve: the task Jacobian (the first task_dof rows; the PUMA's position task: the wrist
  // centre's over joints 1-3), the task accelerations of the brake and the pull parts (first task_dof entries)
  // and the brake's velocity-damping rate of the null directions (the task directions' come from the re-solve's
  // own sigma_k); else 0.
  int task_dof = 0;
  robot::JacobianOf<N> J = robot::JacobianOf<N>::Zero();
  Vec6 a_task[3] = {Vec6::Zero(), Vec6::Zero(), Vec6::Zero()};
  double rho_r0 = 0;
};
using LawParts = LawPartsN<6>;

// BadInput on a non-finite input or a target quaternion of (near) zero norm; else Ok and q_d normalised.
template <int N>
Status check_input(const InputN<N>& in, Vec4& q_d) noexcept;

// The task error, a* of (7) and the scheme's solve in the configured form; the position task's joints 4-6
// by their PD. Writes qdd* (on a bad status the brake -kd qd) and every diagnostic except ee_position,
// ee_orientation, wrist_center, qdd, torque and the limit fields. With parts, also writes qdd* split into
// its parts (on a bad status all of the brake in parts->qdd[kBrake]); qdd is then their sum. Without, qdd
// is the paper's law as one expression (bit for bit what the goldens hold).
Status task_law(const robot::Model& m, const ControllerConfig& c, const Input& in, const Vec4& q_d,
                const TaskKinematics& k, Vec6& qdd, Diagnostics& d, LawParts* parts = nullptr) noexcept;

// The dddlsm form of the pose task leaves Diagnostics::singular_values at 0: they need a 6x6 SVD, which costs
// more than the rest of the tick, and nothing of the command depends on them. deferred_singular_values
// computes them (the tool Jacobian's at q, descending; Eigen's JacobiSVD, values only) for a caller that runs
// it once the command is out. True for the configurations that defer them.
bool singular_values_deferred(const ControllerConfig& c) noexcept;
void deferred_singular_values(const robot::Model& m, const Vec6& q, double (&singular_values)[6]) noexcept;

// What a tick of c at joints q with status s deferred, filled into d (the PUMA's dddlsm pose task only; a
// rejected input has nothing to complete).
template <int N>
void complete_deferred(const ControllerN<N>& c, const robot::VecOf<N>& q, Status s, DiagnosticsN<N>& d) noexcept {
  if constexpr (N == 6) {
    if (s != Status::BadInput && singular_values_deferred(c.config()))
      deferred_singular_values(c.model(), q, d.singular_values);
  }
}

// With the computed torque of qdd: a non-finite torque zeroes the command (NonFiniteOutput); fills out's
// qdd, tau and their diagnostics. Returns the tick's status.
template <int N>
Status finish_tick(Status s, robot::VecOf<N>& qdd, robot::VecOf<N> tau, OutputN<N>& out) noexcept;

// What the N-joint law reads from the kinematics at q, base frame: the tool's Jacobian and Jdot qdot (the
// position task reads their linear rows, the tool point's).
template <int N>
struct ArmKinematics {
  Vec3 tool_p = Vec3::Zero();
  Mat3 tool_R = Mat3::Identity();
  robot::JacobianOf<N> J = robot::JacobianOf<N>::Zero();
  Vec6 jdqd = Vec6::Zero();
  // controller.arrival_rate: J'(v) v, as in TaskKinematics; null: the paper's rho_r.
  void (*jdot_along)(const void* ctx, const robot::VecOf<N>& v, Vec6& jv) = nullptr;
  const void* jdot_ctx = nullptr;
};

// The law of any N-joint arm in the svd or dlsm form (controller.hpp), the controlled point the tool point
// in both tasks. Writes qdd* (on a bad status the brake -kd qd) and the diagnostics task_law writes.
// With parts, as task_law (hold is 0: no joint is held).
template <int N>
Status arm_task_law(const ControllerConfig& c, const InputN<N>& in, const Vec4& q_d, const ArmKinematics<N>& k,
                    robot::VecOf<N>& qdd, DiagnosticsN<N>& d, LawPartsN<N>* parts = nullptr) noexcept;

}  // namespace hdrac::control
