// controller.position_resolve: the brake or the pull re-solved without the joints a position bound stops
// (limits.hpp, PartSolverN), by the damped SVD solve of the task Jacobian with those joints' columns taken out.
#pragma once

#include <hdrac/control/law.hpp>
#include <hdrac/control/limits.hpp>

namespace hdrac::control {

template <int N>
struct PartResolveContext {
  const ControllerConfig& c;
  const LawPartsN<N>& parts;
  const robot::VecOf<N>& qd;
  const robot::ModelN<N>& m;
  const robot::KinematicsN<N>& k;
  bool wrist;  // the task is the wrist centre (the PUMA's position task): its J'(v) v for the arrival rate
};

// PartSolverN<N>::solve over a PartResolveContext<N>: rhs = a_task[part] - J fixed_qdd, solved by the free
// joints in svd_law.hpp's form (the brake with its rho_r terms on the free joints' velocities, the pull
// without) and the scheme's damping (svd: each singular value its own; dlsm and dddlsm: one, from the smallest
// of the free joints' min(task_dof, free) singular values; RAC: none, and false when that value is below
// kRacSingularTolerance). The brake's rho_r is the scheme's for that smallest value sigma_k, the reduced
// Jacobian's own degenerated direction (HDRAC: (29), or with controller.arrival_rate the arrival rate along
// its v_k). The fixed joints get fixed_qdd.
template <int N>
bool resolve_without(const void* ctx, int part, const typename PartSolverN<N>::Mask& fixed,
                     const robot::VecOf<N>& fixed_qdd, robot::VecOf<N>& qdd) noexcept;

// The solver of a tick, or nullptr where the option is off or the law solved no task (RAC at a singularity).
template <int N>
const PartSolverN<N>* part_solver(const PartResolveContext<N>& ctx, PartSolverN<N>& storage) noexcept {
  if (!ctx.c.position_resolve || ctx.parts.task_dof == 0) return nullptr;
  storage.solve = &resolve_without<N>;
  storage.ctx = &ctx;
  storage.task_force.setZero();
  for (int r = 0; r < ctx.parts.task_dof; ++r)
    storage.task_force += ctx.parts.a_task[kPull][r] * ctx.parts.J.row(r).transpose();
  return &storage;
}

}  // namespace hdrac::control
