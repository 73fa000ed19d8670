// Check suites of hdrac_plant_sim: the ODE world against the analytic model (joint accelerations for
// random (q, qd, tau), trajectories under a held torque), constraint drift over 10 s, angle read-back,
// the plant's period-level features (kick, brake, friction, payload, noise determinism), the initial
// state from a scenario, command validation, and the cost of one physics step.
#include <hdrac/common/config_io.hpp>
#include <hdrac/common/clock.hpp>
#include <hdrac/common/joint_codec.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <string>
#include <vector>

#include "hdrac/plant/plant.hpp"
#include "hdrac/plant/validate.hpp"
#include "hdrac/plant/world.hpp"

#include <ode/ode.h>

#include <atomic>
#include <new>

#include "check_main.h"  // (check.h) last: it defines macros (fail) that clash with the standard library

using namespace hdrac;
using namespace hdrac::plant;
using robot::Vec6;

// Heap accounting for the no_alloc suite: every C++ allocation of this process and every ODE allocation.
static std::atomic<long> g_allocs{0}, g_ode_allocs{0};
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
void* operator new(std::size_t n) {
  ++g_allocs;
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
static void* ode_alloc(dsizeint n) { ++g_allocs; ++g_ode_allocs; return std::malloc(n); }
static void* ode_realloc(void* p, dsizeint, dsizeint n) { ++g_allocs; ++g_ode_allocs; return std::realloc(p, n); }
static void ode_free(void* p, dsizeint) { std::free(p); }

namespace {
const robot::Model& model() {
  static robot::Model m = robot::Model::load(getenv("HDRAC_URDF") ? getenv("HDRAC_URDF") : HDRAC_DEFAULT_URDF);
  return m;
}
std::string source_dir() { return getenv("HDRAC_SOURCE_DIR") ? getenv("HDRAC_SOURCE_DIR") : "."; }
const Vec3 kG(0, 0, -9.81);

Vec6 random_q(std::mt19937_64& r) {
  Vec6 q;
  const Vec6 lo = model().lower_limits(), hi = model().upper_limits();
  for (int i = 0; i < 6; ++i) q[i] = std::uniform_real_distribution<double>(lo[i], hi[i])(r);
  return q;
}
Vec6 random_vec(std::mt19937_64& r, double a) {
  Vec6 v;
  for (int i = 0; i < 6; ++i) v[i] = std::uniform_real_distribution<double>(-a, a)(r);
  return v;
}

struct ErrStats {
  double worst_abs = 0;  // max over samples and joints of |ODE - model|, rad/s^2
  double worst_rel = 0;  // max over samples of |ODE - model|_inf / |model|_inf
};
// The realized mean joint acceleration over one 3 ms control period, (qd(t + T) - qd(t)) / T, as the
// controller sees it between two states, against the model's: RK4 (60 steps) of its forward dynamics from
// the same state under the same held torque. Torques are computed torques: RNEA for a random qdd* in
// +-5 rad/s^2 (the accelerations the paper's gains ask for), random q within the limits, |qd| <= speed.
// The ODE state is first run for one period (`warm`), so the comparison starts from a running state: from a
// freshly placed, exactly consistent state ODE's velocity-level hinge constraints apply the centripetal
// constraint forces one physics step late, a one-off transient of ~1/n of them (see docs/plant.md).
ErrStats compare(World& w, double dt, double speed, int n, unsigned seed, bool warm = true) {
  std::mt19937_64 r(seed);
  ErrStats s;
  const double T = 3e-3;
  const int steps = int(std::lround(T / dt));
  for (int k = 0; k < n; ++k) {
    const Vec6 q = random_q(r), qd = random_vec(r, speed), a = random_vec(r, 5.0);
    const Vec6 tau = robot::inverse_dynamics(model(), q, qd, a, kG);
    w.set_state(q, qd);
    if (warm)
      for (int i = 0; i < steps; ++i) w.step(dt, tau);
    const Vec6 q1 = w.q(), qd1 = w.qd();
    // Model: RK4 over the period.
    Vec6 x = q1, v = qd1;
    const double h = T / 60;
    for (int i = 0; i < 60; ++i) {
      auto f = [&](const Vec6& xx, const Vec6& vv) { return robot::forward_dynamics(model(), xx, vv, tau, kG); };
      const Vec6 a1 = f(x, v), v1 = v;
      const Vec6 a2 = f(x + h / 2 * v1, v + h / 2 * a1), v2 = v + h / 2 * a1;
      const Vec6 a3 = f(x + h / 2 * v2, v + h / 2 * a2), v3 = v + h / 2 * a2;
      const Vec6 a4 = f(x + h * v3, v + h * a3), v4 = v + h * a3;
      x += h / 6 * (v1 + 2 * v2 + 2 * v3 + v4);
      v += h / 6 * (a1 + 2 * a2 + 2 * a3 + a4);
    }
    const Vec6 ref = (v - qd1) / T;
    for (int i = 0; i < steps; ++i) w.step(dt, tau);
    const Vec6 got = (w.qd() - qd1) / T;
    const double e = (got - ref).cwiseAbs().maxCoeff();
    s.worst_abs = std::max(s.worst_abs, e);
    s.worst_rel = std::max(s.worst_rel, e / ref.cwiseAbs().maxCoeff());
  }
  return s;
}
}  // namespace

// ---- world ----------------------------------------------------------------------------------------------
START_TEST(angles_read_back) {
  World w(model(), {kG});
  std::mt19937_64 r(1);
  for (int k = 0; k < 200; ++k) {
    const Vec6 q = random_q(r), qd = random_vec(r, 2.0);
    w.set_state(q, qd);
    w.step(1e-7, robot::inverse_dynamics(model(), q, qd, Vec6::Zero(), kG));  // a negligible step: reads ODE back
    for (int i = 0; i < 6; ++i) {
      ck_assert_msg(std::abs(w.q()[i] - q[i]) < 1e-6, "joint %d: q %g read %g", i + 1, q[i], w.q()[i]);
      ck_assert_msg(std::abs(w.qd()[i] - qd[i]) < 1e-5, "joint %d: qd %g read %g", i + 1, qd[i], w.qd()[i]);
    }
    ck_assert(w.joint_separation() < 1e-12);
  }
}
END_TEST

START_TEST(accelerations_match_model) {
  World w(model(), {kG});
  const ErrStats s1000 = compare(w, 1e-3, 1.5, 300, 7);
  const ErrStats s250 = compare(w, 2.5e-4, 1.5, 300, 7);
  const ErrStats s125 = compare(w, 1.25e-4, 1.5, 300, 7);
  const ErrStats fast250 = compare(w, 2.5e-4, 3.0, 300, 9);
  const ErrStats fast125 = compare(w, 1.25e-4, 3.0, 300, 9);
  const ErrStats cold250 = compare(w, 2.5e-4, 1.5, 300, 7, false);
  World ode_gyro(model(), {kG, 0.0, true});
  const ErrStats g250 = compare(ode_gyro, 2.5e-4, 3.0, 300, 9);
  std::printf("mean qdd over a 3 ms period, ODE vs model, 300 random (q, |qd|<=1.5, |qdd*|<=5): worst |e| rad/s^2 "
              "(worst |e|inf/|qdd|inf): 1 ms %.3g (%.2g%%), 0.25 ms %.3g (%.2g%%), 0.125 ms %.3g (%.2g%%); "
              "|qd|<=3: 0.25 ms %.3g (%.2g%%), 0.125 ms %.3g (%.2g%%); from a fresh state, 0.25 ms %.3g (%.2g%%); "
              "ODE's gyroscopic mode, |qd|<=3, 0.25 ms %.3g (%.2g%%)\n",
              s1000.worst_abs, 100 * s1000.worst_rel, s250.worst_abs, 100 * s250.worst_rel, s125.worst_abs,
              100 * s125.worst_rel, fast250.worst_abs, 100 * fast250.worst_rel, fast125.worst_abs,
              100 * fast125.worst_rel, cold250.worst_abs, 100 * cold250.worst_rel, g250.worst_abs, 100 * g250.worst_rel);
  // Tolerances: about twice the measured worst case (0.25 ms: 0.014 rad/s^2, 0.45 %; 1 ms: 0.20, 4.8 %;
  // qd <= 3 at 0.125 ms: 0.022, 0.5 %; see docs/plant.md).
  ck_assert_msg(s250.worst_abs < 0.03 && s250.worst_rel < 0.01, "0.25 ms: %g, %g", s250.worst_abs, s250.worst_rel);
  ck_assert_msg(s1000.worst_abs < 0.4 && s1000.worst_rel < 0.1, "1 ms: %g, %g", s1000.worst_abs, s1000.worst_rel);
  ck_assert_msg(fast125.worst_abs < 0.04 && fast125.worst_rel < 0.015, "qd 3, 0.125 ms: %g", fast125.worst_abs);
  // First order in the step: halving it about halves the error.
  ck_assert(s125.worst_abs < 0.65 * s250.worst_abs && s250.worst_abs < 0.35 * s1000.worst_abs);
  // The explicit gyroscopic term beats ODE's implicit one at speed.
  ck_assert_msg(fast250.worst_abs < 0.5 * g250.worst_abs, "explicit %g vs ODE %g", fast250.worst_abs, g250.worst_abs);
}
END_TEST

namespace {
// A smooth reference motion tracked by computed torque, integrated with the torque held per 3 ms period.
struct Motion {
  static Vec6 q(double t, const Vec6& q0) {
    Vec6 d;
    for (int i = 0; i < 6; ++i) d[i] = 0.4 * std::sin(1.3 * t + i);
    return q0 + d - Vec6::NullaryExpr([](int i) { return 0.4 * std::sin(double(i)); });
  }
};
Vec6 tracking_torque(const Vec6& q, const Vec6& qd, double t, const Vec6& q0) {
  const double h = 1e-4;
  const Vec6 r = Motion::q(t, q0), rd = (Motion::q(t + h, q0) - Motion::q(t - h, q0)) / (2 * h);
  const Vec6 rdd = (Motion::q(t + h, q0) - 2 * r + Motion::q(t - h, q0)) / (h * h);
  const Vec6 a = rdd + 64 * (r - q) + 16 * (rd - qd);
  return robot::inverse_dynamics(model(), q, qd, a, kG);
}
}  // namespace

START_TEST(drift_over_10_s) {
  const Vec6 q0 = (Vec6() << 0.3, -0.8, 1.9, 0.4, 0.7, -0.5).finished();
  for (double dt : {2.5e-4, 1e-3}) {
    World w(model(), {kG});
    w.set_state(q0, Vec6::Zero());
    double worst = 0, worst_track = 0;
    const int sub = int(std::lround(3e-3 / dt));
    for (int k = 0; k < 3334; ++k) {  // 10 s of 3 ms periods
      const double t = k * 3e-3;
      const Vec6 tau = tracking_torque(w.q(), w.qd(), t, q0);
      for (int s = 0; s < sub; ++s) {
        ck_assert(w.step(dt, tau));
        worst = std::max(worst, w.joint_separation());
      }
      worst_track = std::max(worst_track, (w.q() - Motion::q(t + 3e-3, q0)).cwiseAbs().maxCoeff());
    }
    std::printf("drift over 10 s tracking a 1.3 rad/s sine on all joints, physics step %.3g ms: max joint separation "
                "%.2e m, max tracking error %.2e rad\n", dt * 1e3, worst, worst_track);
    ck_assert_msg(worst < (dt < 5e-4 ? 1e-6 : 1e-5), "joint separation %g m at dt %g", worst, dt);
    ck_assert_msg(worst_track < 0.05, "tracking error %g", worst_track);
  }
}
END_TEST

START_TEST(trajectory_matches_model) {
  // q(t) over 1 s under the same held torques: ODE (0.25 ms) against RK4 of the model's forward dynamics
  // (0.05 ms), both from the same start; torques from the model trajectory so both see identical inputs.
  const Vec6 q0 = (Vec6() << -0.2, -1.0, 2.2, 0.3, 0.9, 0.2).finished();
  std::vector<Vec6> taus;
  Vec6 q = q0, qd = Vec6::Zero();
  std::vector<Vec6> ref_q;
  for (int k = 0; k < 334; ++k) {
    const Vec6 tau = tracking_torque(q, qd, k * 3e-3, q0);
    taus.push_back(tau);
    const double h = 5e-5;
    for (int s = 0; s < 60; ++s) {
      auto f = [&](const Vec6& x, const Vec6& v) { return robot::forward_dynamics(model(), x, v, tau, kG); };
      const Vec6 a1 = f(q, qd), v1 = qd;
      const Vec6 a2 = f(q + h / 2 * v1, qd + h / 2 * a1), v2 = qd + h / 2 * a1;
      const Vec6 a3 = f(q + h / 2 * v2, qd + h / 2 * a2), v3 = qd + h / 2 * a2;
      const Vec6 a4 = f(q + h * v3, qd + h * a3), v4 = qd + h * a3;
      q += h / 6 * (v1 + 2 * v2 + 2 * v3 + v4);
      qd += h / 6 * (a1 + 2 * a2 + 2 * a3 + a4);
    }
    ref_q.push_back(q);
  }
  World w(model(), {kG});
  w.set_state(q0, Vec6::Zero());
  double worst = 0;
  for (size_t k = 0; k < taus.size(); ++k) {
    for (int s = 0; s < 12; ++s) w.step(2.5e-4, taus[k]);
    worst = std::max(worst, (w.q() - ref_q[k]).cwiseAbs().maxCoeff());
  }
  std::printf("q(t) over 1 s, ODE at 0.25 ms vs RK4 of the model's forward dynamics: max |dq| %.2e rad\n", worst);
  ck_assert_msg(worst < 2e-3, "trajectory deviates by %g rad", worst);

  // Torque-free, gravity-free motion for 1 s: kinetic energy is conserved, and q follows the model.
  const Vec3 g0 = Vec3::Zero();
  const Vec6 qa = (Vec6() << 0.3, -0.8, 1.9, 0.4, 0.7, -0.5).finished();
  const Vec6 qda = (Vec6() << 1.0, 0.6, -0.4, 0.8, 0.2, 1.2).finished();
  Vec6 x = qa, v = qda;
  const double h = 1e-4;
  for (int i = 0; i < 10000; ++i) {
    auto f = [&](const Vec6& xx, const Vec6& vv) { return robot::forward_dynamics(model(), xx, vv, Vec6::Zero(), g0); };
    const Vec6 a1 = f(x, v), v1 = v;
    const Vec6 a2 = f(x + h / 2 * v1, v + h / 2 * a1), v2 = v + h / 2 * a1;
    const Vec6 a3 = f(x + h / 2 * v2, v + h / 2 * a2), v3 = v + h / 2 * a2;
    const Vec6 a4 = f(x + h * v3, v + h * a3), v4 = v + h * a3;
    x += h / 6 * (v1 + 2 * v2 + 2 * v3 + v4);
    v += h / 6 * (a1 + 2 * a2 + 2 * a3 + a4);
  }
  World wf(model(), {g0});
  wf.set_state(qa, qda);
  for (int i = 0; i < 4000; ++i) wf.step(2.5e-4, Vec6::Zero());
  const double e0 = robot::kinetic_energy(model(), qa, qda), e1 = robot::kinetic_energy(model(), wf.q(), wf.qd());
  const double dq = (wf.q() - x).cwiseAbs().maxCoeff();
  std::printf("free motion over 1 s at 0.25 ms: kinetic energy %.3e relative drift; |q - q_model| %.2e rad\n",
              std::abs(e1 - e0) / e0, dq);
  ck_assert(std::abs(e1 - e0) / e0 < 1e-4);
  ck_assert(dq < 2e-4);
}
END_TEST

START_TEST(physics_step_time) {
  World w(model(), {kG});
  const Vec6 q0 = (Vec6() << 0.3, -0.8, 1.9, 0.4, 0.7, -0.5).finished();
  w.set_state(q0, Vec6::Constant(0.5));
  const Vec6 tau = robot::inverse_dynamics(model(), q0, Vec6::Zero(), Vec6::Zero(), kG);
  for (int i = 0; i < 1000; ++i) w.step(2.5e-4, tau);
  // The best of 20 batches of 1000 steps (the least disturbed by other load on the machine) and the median.
  std::vector<double> us;
  for (int b = 0; b < 20; ++b) {
    const int64_t t0 = common::mono_ns();
    for (int i = 0; i < 1000; ++i) w.step(2.5e-4, tau);
    us.push_back(double(common::mono_ns() - t0) / 1000 / 1e3);
  }
  std::sort(us.begin(), us.end());
  std::printf("one physics step (dWorldStep + explicit gyroscopic terms + joint read-out): best %.2f us, median %.2f us; "
              "a 3 ms control period at 0.25 ms (12 steps): ~%.0f us\n", us[0], us[10], 12 * us[0]);
  ck_assert_msg(us[0] < 100, "%g us per step", us[0]);
}
END_TEST

// ---- plant ----------------------------------------------------------------------------------------------
namespace {
Scenario scenario(const std::vector<std::string>& sets = {}) {
  return load_scenario(source_dir() + "/scenarios/example2.yaml", sets);
}
}  // namespace

START_TEST(initial_state_from_scenarios) {
  const Scenario s2 = scenario();
  const Vec6 q = initial_joints(model(), s2);
  robot::Kinematics k;
  robot::forward_kinematics(model(), q, k);
  ck_assert((k.wrist_center - s2.initial.position).norm() < 1e-9);
  ck_assert((k.tool.R - robot::Mat3::Identity()).norm() < 1e-9);  // tool along +z
  const robot::Singularity sg = robot::singularity(model().puma, q);
  ck_assert(sg.N < 0 && sg.M > 0);  // right arm, elbow up: the paper's branch
  // Example 3 (pose task): initial.position is the tool point.
  const Scenario s3 = load_scenario(source_dir() + "/scenarios/example3.yaml");
  const Vec6 q3 = initial_joints(model(), s3);
  robot::forward_kinematics(model(), q3, k);
  ck_assert((k.tool.p - s3.initial.position).norm() < 1e-9);
  // Example 5: on the N = 0 circle, moved singular_offset off it (outward); |N| grows with the offset.
  const Scenario s5 = load_scenario(source_dir() + "/scenarios/example5.yaml");
  const Vec6 q5 = initial_joints(model(), s5);
  robot::forward_kinematics(model(), q5, k);
  const double r = std::hypot(k.wrist_center.x(), k.wrist_center.y());
  ck_assert_msg(std::abs(r - (std::hypot(s5.initial.position.x(), s5.initial.position.y()) + 1e-4)) < 1e-9, "r %g", r);
  const double N5 = robot::singularity(model().puma, q5).N;
  std::printf("example 5 start: N = %.3e m for singular_offset 1e-4 m\n", N5);
  ck_assert(std::abs(N5) > 1e-3 && std::abs(N5) < 2e-2);  // sqrt(r^2 - e^2) ~ sqrt(2 e 1e-4) = 5.5 mm
  // Joints win over position; out of reach is a one-line error.
  const Vec6 qj = initial_joints(model(), scenario({"initial.joints=[0.1, -0.2, 0.3, 0.4, 0.5, 0.6]"}));
  ck_assert(std::abs(qj[5] - 0.6) < 1e-15);
  bool threw = false;
  try {
    initial_joints(model(), scenario({"initial.position=[2.0, 2.0, 2.0]"}));
  } catch (const std::exception& e) {
    threw = std::string(e.what()).find("out of reach") != std::string::npos;
  }
  ck_assert(threw);
}
END_TEST

START_TEST(kick_brake_friction_payload_noise) {
  // Kick: joint 4's rate jumps by delta_velocity at the first period starting at t >= time.
  Scenario s = scenario({"disturbance.enabled=true", "disturbance.time=0.03", "disturbance.joint=4",
                         "disturbance.delta_velocity=0.5"});
  Plant p(model(), s);
  const Vec6 g0 = robot::inverse_dynamics(model(), p.q(), Vec6::Zero(), Vec6::Zero(), s.gravity);
  for (int k = 0; k < 10; ++k) p.step_period(robot::inverse_dynamics(model(), p.q(), p.qd(), Vec6::Zero(), s.gravity), false);
  ck_assert(!p.kicked());
  ck_assert(std::abs(p.qd()[3]) < 1e-6);
  p.step_period(robot::inverse_dynamics(model(), p.q(), p.qd(), Vec6::Zero(), s.gravity), false);
  ck_assert(p.kicked());
  ck_assert_msg(std::abs(p.qd()[3] - 0.5) < 0.02, "qd4 after kick %g", p.qd()[3]);
  ck_assert_int_eq(p.utime(), 33000);
  // Brake: from the kicked motion, the brake stops every joint within a few periods, within the limits.
  int periods = 0;
  while (p.qd().cwiseAbs().maxCoeff() > 1e-3 && periods < 100) {
    p.step_period(Vec6::Zero(), true);
    ++periods;
    for (int i = 0; i < 6; ++i) ck_assert(std::abs(p.torque_applied()[i]) <= p.limits()[i] * (1 + 1e-9));
  }
  std::printf("brake: joint 4 at 0.5 rad/s stopped (|qd| < 1e-3) in %d periods\n", periods);
  ck_assert_int_le(periods, 3);
  const Vec6 held = p.q();
  for (int k = 0; k < 100; ++k) p.step_period(Vec6::Zero(), true);
  ck_assert((p.q() - held).cwiseAbs().maxCoeff() < 1e-4);
  // The brake holds gravity: its mean torque is the gravity torque.
  const Vec6 gh = robot::inverse_dynamics(model(), p.q(), Vec6::Zero(), Vec6::Zero(), s.gravity);
  ck_assert_msg((p.torque_applied() - gh).cwiseAbs().maxCoeff() < 1e-3 * gh.cwiseAbs().maxCoeff() + 1e-3,
                "brake torque %g vs gravity %g (joint 2)", p.torque_applied()[1], gh[1]);
  (void)g0;

  // Friction: viscous b = 2 N m s/rad on joint 1, no other torque beyond gravity: qd1 decays.
  Plant pf(model(), scenario({"plant.mismatch.friction=[2, 0, 0, 0, 0, 0]"}));
  pf.reset(pf.initial_q(), (Vec6() << 1, 0, 0, 0, 0, 0).finished());
  for (int k = 0; k < 100; ++k) pf.step_period(robot::inverse_dynamics(model(), pf.q(), Vec6::Zero(), Vec6::Zero(), kG), false);
  ck_assert_msg(pf.qd()[0] < 0.9 && pf.qd()[0] > 0.0, "qd1 %g", pf.qd()[0]);
  // Payload 2 kg: gravity compensation from the model (no payload) lets the arm sag.
  Plant pp(model(), scenario({"plant.mismatch.payload=2.0"}));
  const Vec6 qs = pp.q();
  for (int k = 0; k < 50; ++k) pp.step_period(robot::inverse_dynamics(model(), pp.q(), Vec6::Zero(), Vec6::Zero(), kG), false);
  ck_assert_msg((pp.q() - qs).cwiseAbs().maxCoeff() > 1e-3, "payload moved nothing");
  ck_assert(std::abs(pp.world().body_link(5).mass - (model().links[5].mass + 2.0)) < 1e-12);
  // Noise: same seed, same bits; another seed, other bits; applied torque = command + noise.
  auto run = [&](unsigned seed) {
    Plant pn(model(), scenario({"plant.mismatch.torque_noise=0.5", "plant.mismatch.seed=" + std::to_string(seed)}));
    for (int k = 0; k < 30; ++k) pn.step_period(g0, false);
    return std::make_pair(pn.q(), pn.torque_applied());
  };
  const auto a = run(1), b = run(1), c = run(2);
  ck_assert(a.first == b.first && a.second == b.second);
  ck_assert(!(a.first == c.first));
  ck_assert((a.second - g0).cwiseAbs().maxCoeff() > 1e-3 && (a.second - g0).cwiseAbs().maxCoeff() < 5.0);
}
END_TEST

// ---- validate -------------------------------------------------------------------------------------------
namespace {
std::vector<uint8_t> encode(const joint_torque_t& m) {
  std::vector<uint8_t> b(size_t(m.getEncodedSize()));
  m.encode(b.data(), 0, int(b.size()));
  return b;
}
joint_torque_t cmd(int64_t seq, double t = 1.0, int n = 6) {
  joint_torque_t m;
  common::prepare(m, n);
  m.state_seq = seq;
  m.utime = seq * 3000;  // echoes its state's utime
  for (auto& x : m.torque) x = t;
  return m;
}
Verdict check(CommandValidator& v, const std::vector<uint8_t>& b, int64_t newest, int64_t answered, Vec6& tau, bool& c) {
  common::Received rx{b.data(), int(b.size()), 0, 0};
  return v.check(rx, newest, answered, tau, c);
}
}  // namespace

START_TEST(validation_rules) {
  const Vec6 lim = model().effort_limits();
  CommandValidator v(lim, true, false, 32), vr(lim, true, true, 32), vi(lim, false, false, 32);
  for (int64_t k = 0; k <= 10; ++k)
    for (CommandValidator* x : {&v, &vr, &vi}) x->record_state(k, k * 3000);
  Vec6 tau;
  bool c;
  ck_assert(check(v, encode(cmd(10)), 10, 9, tau, c) == Verdict::Apply && !c && tau[0] == 1.0);
  ck_assert(check(v, encode(cmd(10)), 10, 10, tau, c) == Verdict::Duplicate);
  ck_assert(check(v, encode(cmd(11)), 10, 9, tau, c) == Verdict::BadSeq);        // answers a future state
  ck_assert(check(v, encode(cmd(10 - 33)), 10, 9, tau, c) == Verdict::BadSeq);   // older than the window
  ck_assert(check(v, encode(cmd(10, 1.0, 5)), 10, 9, tau, c) == Verdict::NumJoints);
  joint_torque_t nan = cmd(10);
  nan.torque[3] = NAN;
  ck_assert(check(v, encode(nan), 10, 9, tau, c) == Verdict::NonFinite);
  nan.torque[3] = INFINITY;
  ck_assert(check(v, encode(nan), 10, 9, tau, c) == Verdict::NonFinite);
  std::vector<uint8_t> junk = encode(cmd(10));
  junk[3] ^= 0x55;  // fingerprint
  ck_assert(check(v, junk, 10, 9, tau, c) == Verdict::Undecodable);
  const std::vector<uint8_t> whole = encode(cmd(10));
  ck_assert(check(v, std::vector<uint8_t>(whole.begin(), whole.begin() + 50), 10, 9, tau, c) == Verdict::Undecodable);
  // utime: the answered state's within 1 s; 10^12 us ahead is rejected, even for an answered state.
  joint_torque_t fut = cmd(10);
  fut.utime += 1000000000000LL;
  ck_assert(check(v, encode(fut), 10, 10, tau, c) == Verdict::BadUtime);
  fut.utime = 10 * 3000 + 999999;
  ck_assert(check(v, encode(fut), 10, 9, tau, c) == Verdict::Apply);
  // Over the limit: clipped (sign kept) when clipping ...
  joint_torque_t big = cmd(10);
  for (int i = 0; i < 6; ++i) big.torque[size_t(i)] = -1.5 * lim[i];
  ck_assert(check(v, encode(big), 10, 9, tau, c) == Verdict::Apply && c);
  for (int i = 0; i < 6; ++i) ck_assert(tau[i] == -lim[i]);
  // ... but ten times beyond, or 1e308, is implausible: rejected in every mode, answered state or not.
  joint_torque_t absurd = cmd(10);
  absurd.torque[4] = 1e308;
  ck_assert(check(v, encode(absurd), 10, 10, tau, c) == Verdict::OverLimit);
  absurd.torque[4] = -10.5 * lim[4];
  ck_assert(check(v, encode(absurd), 10, 9, tau, c) == Verdict::OverLimit);
  // Rejected when rejecting; left alone when limits are not enforced, up to 1e7 N m.
  ck_assert(check(vr, encode(big), 10, 9, tau, c) == Verdict::OverLimit);
  joint_torque_t ideal = cmd(10, -1e4);
  ck_assert(check(vi, encode(ideal), 10, 9, tau, c) == Verdict::Apply && !c && tau[0] == -1e4);
  ideal.torque[0] = 2e7;
  ck_assert(check(vi, encode(ideal), 10, 9, tau, c) == Verdict::OverLimit);
  // A state_seq whose utime was never recorded (no such state) is a utime mismatch.
  CommandValidator fresh(lim, true, false, 32);
  ck_assert(check(fresh, encode(cmd(0)), 0, -1, tau, c) == Verdict::BadUtime);
  const CommandCounters& k = v.counters();
  ck_assert_int_eq(k.received, 14);
  ck_assert_int_eq(k.applied, 3);
  ck_assert_int_eq(k.duplicates, 1);
  ck_assert_int_eq(k.bad_seq, 2);
  ck_assert_int_eq(k.num_joints, 1);
  ck_assert_int_eq(k.non_finite, 2);
  ck_assert_int_eq(k.undecodable, 2);
  ck_assert_int_eq(k.bad_utime, 1);
  ck_assert_int_eq(k.over_limit, 2);
  ck_assert_int_eq(k.clipped, 1);
  ck_assert_int_eq(k.rejected(), 10);
  ck_assert_int_eq(vr.counters().over_limit, 1);
  ck_assert_int_eq(vi.counters().over_limit, 1);
}
END_TEST

START_TEST(no_allocation_per_period) {
  // A plant with every feature on, and the validator, run after a warm-up with the heap counted.
  Scenario s = scenario({"plant.mismatch.friction=[0.1, 0.1, 0.1, 0.01, 0.01, 0.01]", "plant.mismatch.payload=1.0",
                         "plant.mismatch.torque_noise=0.1", "disturbance.enabled=true", "disturbance.time=0.3",
                         "plant.enforce_torque_limits=true"});
  Plant p(model(), s);
  CommandValidator v(p.limits(), true, false, 32);
  joint_torque_t m;
  common::prepare(m, 6);
  std::vector<uint8_t> good(80), big(80);
  m.state_seq = 5;
  m.encode(good.data(), 0, 80);
  for (auto& t : m.torque) t = 1e5;
  m.encode(big.data(), 0, 80);
  const common::Received rg{good.data(), 80, 0, 0}, rb{big.data(), 80, 0, 0};
  v.record_state(5, 0);
  Vec6 tau;
  bool c;
  auto period = [&](int k) {
    v.check(rg, 5, 4, tau, c);
    v.check(rb, 5, 4, tau, c);
    const Vec6 g = robot::inverse_dynamics(model(), p.q(), p.qd(), -5.0 * p.qd(), s.gravity);
    ck_assert(p.step_period(g, k % 50 >= 40));
  };
  for (int k = 0; k < 60; ++k) period(k);  // warm-up: ODE sizes its step arena once
  const long before = g_allocs.load();
  for (int k = 60; k < 400; ++k) period(k);
  const long n = g_allocs.load() - before;
  std::printf("heap allocations in 340 periods (4080 physics steps, brake on and off, kick, noise, friction, "
              "680 validations): %ld\n", n);
  ck_assert(p.kicked());
  ck_assert_int_eq(n, 0);
  ck_assert_int_gt(g_ode_allocs.load(), 0);  // the handlers do see ODE's allocations (during set-up)
}
END_TEST

static Suite* suite(const char* name, const TTest* t, int timeout = 120) {
  Suite* s = hdrac_suite_create(name);
  TCase* tc = tcase_create("core");
  tcase_set_timeout(tc, timeout);
  tcase_add_test(tc, t);
  suite_add_tcase(s, tc);
  return s;
}

int main() {
  dSetAllocHandler(ode_alloc);
  dSetReallocHandler(ode_realloc);
  dSetFreeHandler(ode_free);
  suite("angles", angles_read_back);
  suite("accuracy", accelerations_match_model);
  suite("drift", drift_over_10_s, 240);
  suite("trajectory", trajectory_matches_model);
  suite("step_time", physics_step_time);
  suite("initial", initial_state_from_scenarios);
  suite("features", kick_brake_friction_payload_noise);
  suite("validate", validation_rules);
  suite("no_alloc", no_allocation_per_period);
  return hdrac_check_main();
}
