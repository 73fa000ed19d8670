#include <hdrac/control/simulate.hpp>
#include <hdrac/control/law.hpp>

#include <cmath>

namespace hdrac::control {

template <int N>
std::vector<IdealSimSampleN<N>> simulate_ideal(const ControllerN<N>& c, const IdealSimSetupN<N>& s) {
  const double dt = s.dt > 0.0 ? s.dt : c.config().period;
  const long n = std::lround(s.duration / dt);
  std::vector<IdealSimSampleN<N>> out;
  out.reserve(static_cast<size_t>(n + 1));
  InputN<N> in = s.target;
  if (s.hold_from_start) in.hold_q456 = s.q0.template tail<3>();
  robot::VecOf<N> q = s.q0, qd = s.qd0;
  bool kicked = false;
  OutputN<N> y;
  for (long i = 0; i <= n; ++i) {
    const double t = static_cast<double>(i) * dt;
    if (s.kick.enabled && !kicked && t >= s.kick.time - 0.5 * dt && s.kick.joint >= 1 && s.kick.joint <= N) {
      qd[s.kick.joint - 1] += s.kick.delta_velocity;
      kicked = true;
    }
    in.q = q;
    in.qd = qd;
    IdealSimSampleN<N> smp;
    smp.t = t;
    smp.q = q;
    smp.qd = qd;
    smp.status = c.step(in, y);
    smp.diag = y.diag;
    complete_deferred(c, q, smp.status, smp.diag);
    out.push_back(smp);
    q += dt * qd + 0.5 * dt * dt * y.qdd;
    qd += dt * y.qdd;
  }
  return out;
}

template std::vector<IdealSimSampleN<6>> simulate_ideal(const ControllerN<6>&, const IdealSimSetupN<6>&);
template std::vector<IdealSimSampleN<7>> simulate_ideal(const ControllerN<7>&, const IdealSimSetupN<7>&);

}  // namespace hdrac::control
