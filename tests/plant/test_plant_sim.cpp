// Check suites of hdrac_plant_sim: the ODE world against the analytic model (joint accelerations for
// random (q, qd, tau), trajectories under a held torque), constraint drift over 10 s, angle read-back,
// the plant's period-level features (kick, brake, friction, payload, noise determinism), the initial
// state from a scenario, command validation, and the cost of one physics step. HDRAC_URDF names the robot:
// the PUMA 560 (default) runs every suite, robot/ur5.urdf and robot/panda.urdf the world suites and the
// plant's features and allocation count.
#include <hdrac/config/config_io.hpp>
#include <hdrac/runtime/clock.hpp>
#include <hdrac/runtime/joint_codec.hpp>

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
const char* urdf() { return getenv("HDRAC_URDF") ? getenv("HDRAC_URDF") : HDRAC_DEFAULT_URDF; }
// The robot of HDRAC_URDF: the PUMA 560 by default, robot/ur5.urdf, robot/panda.urdf.
template <int N>
const robot::ModelN<N>& model_n() {
  static robot::ModelN<N> m = robot::ModelN<N>::load(urdf());
  return m;
}
const robot::Model& model() { return model_n<6>(); }  // the plant, scenario and validation suites: the PUMA
int dof() {
  static const int n = robot::urdf_dof(urdf());
  return n;
}
std::string robot_name() { return dof() == 7 ? model_n<7>().name : model_n<6>().name; }
std::string source_dir() { return getenv("HDRAC_SOURCE_DIR") ? getenv("HDRAC_SOURCE_DIR") : "."; }
const Vec3 kG(0, 0, -9.81);

template <int N>
robot::VecOf<N> random_q(std::mt19937_64& r) {
  robot::VecOf<N> q;
  const robot::VecOf<N> lo = model_n<N>().lower_limits(), hi = model_n<N>().upper_limits();
  for (int i = 0; i < N; ++i) q[i] = std::uniform_real_distribution<double>(lo[i], hi[i])(r);
  return q;
}
template <int N>
robot::VecOf<N> random_vec(std::mt19937_64& r, double a) {
  robot::VecOf<N> v;
  for (int i = 0; i < N; ++i) v[i] = std::uniform_real_distribution<double>(-a, a)(r);
  return v;
}
// The first N of seven numbers.
template <int N>
robot::VecOf<N> first(const std::array<double, 7>& a) {
  return Eigen::Map<const Eigen::Matrix<double, 7, 1>>(a.data()).head<N>();
}

// One RK4 step of h s of the model's forward dynamics under a constant torque.
template <int N>
void rk4(robot::VecOf<N>& q, robot::VecOf<N>& qd, const robot::VecOf<N>& tau, const Vec3& g, double h) {
  using V = robot::VecOf<N>;
  auto f = [&](const V& x, const V& v) { return robot::forward_dynamics(model_n<N>(), x, v, tau, g); };
  const V a1 = f(q, qd), v1 = qd;
  const V a2 = f(q + h / 2 * v1, qd + h / 2 * a1), v2 = qd + h / 2 * a1;
  const V a3 = f(q + h / 2 * v2, qd + h / 2 * a2), v3 = qd + h / 2 * a2;
  const V a4 = f(q + h * v3, qd + h * a3), v4 = qd + h * a3;
  q += h / 6 * (v1 + 2 * v2 + 2 * v3 + v4);
  qd += h / 6 * (a1 + 2 * a2 + 2 * a3 + a4);
}

// What each robot's checks assert: about twice what was measured on it (docs/plant.md). The PUMA's were
// measured first; the UR5's and the Panda's with the same code.
struct Bounds {
  double abs250, rel250;    // accelerations, 0.25 ms, |qd| <= 1.5
  double abs1000, rel1000;  // 1 ms
  double abs125, rel125;    // 0.125 ms, |qd| <= 3
  double gyro_ratio;        // at speed, the explicit gyroscopic term's error below this fraction of ODE's own
  double drift250, drift1000, track;  // 10 s of tracking: joint separation (m), tracking error (rad)
  double traj, energy, free_dq;       // 1 s trajectories: |dq| (rad) held torque; free motion
  std::array<double, 7> q0, q_traj, qd_free;  // postures of the drift and trajectory checks
};
const Bounds& bounds() {
  // Measured (worst |e|, worst relative) at 0.25 ms / 1 ms / 0.125 ms at speed, gyroscopic ratio:
  // PUMA 0.014, 0.45 % / 0.20, 4.8 % / 0.022, 0.5 %, 0.30; UR5 0.014, 0.29 % / 0.081, 2.4 % / 0.021, 0.4 %,
  // 0.65; Panda 0.14, 3.0 % / 0.55, 13 % / 0.23, 1.9 %, 1.0 (its error is not the gyroscopic term's).
  static const Bounds puma{0.03, 0.01, 0.4, 0.1, 0.04, 0.015, 0.5, 1e-6, 1e-5, 0.05, 2e-3, 1e-4, 2e-4,
                           {0.3, -0.8, 1.9, 0.4, 0.7, -0.5, 0}, {-0.2, -1.0, 2.2, 0.3, 0.9, 0.2, 0},
                           {1.0, 0.6, -0.4, 0.8, 0.2, 1.2, 0}};
  static const Bounds ur5{0.03, 0.006, 0.16, 0.05, 0.04, 0.008, 0.8, 1e-6, 1e-5, 0.05, 2e-3, 1.2e-4, 4e-4,
                          {0.3, -0.8, 1.9, 0.4, 0.7, -0.5, 0}, {-0.2, -1.0, 2.2, 0.3, 0.9, 0.2, 0},
                          {1.0, 0.6, -0.4, 0.8, 0.2, 1.2, 0}};
  static const Bounds panda{0.3, 0.06, 1.1, 0.26, 0.46, 0.04, 1.1, 1e-6, 1e-5, 0.05, 2e-3, 2e-4, 4e-5,
                            {0.3, -0.5, 0.2, -1.9, 0.4, 1.6, -0.5}, {-0.2, 0.3, -0.3, -2.2, 0.3, 1.9, 0.2},
                            {1.0, 0.6, -0.4, 0.8, 0.2, 1.2, 0.5}};
  const std::string n = robot_name();
  return n == "ur5" ? ur5 : n == "panda" ? panda : puma;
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
template <int N>
ErrStats compare(WorldN<N>& w, double dt, double speed, int n, unsigned seed, bool warm = true) {
  using V = robot::VecOf<N>;
  std::mt19937_64 r(seed);
  ErrStats s;
  const double T = 3e-3;
  const int steps = int(std::lround(T / dt));
  for (int k = 0; k < n; ++k) {
    const V q = random_q<N>(r), qd = random_vec<N>(r, speed), a = random_vec<N>(r, 5.0);
    const V tau = robot::inverse_dynamics(model_n<N>(), q, qd, a, kG);
    w.set_state(q, qd);
    if (warm)
      for (int i = 0; i < steps; ++i) w.step(dt, tau);
    const V q1 = w.q(), qd1 = w.qd();
    V x = q1, v = qd1;
    for (int i = 0; i < 60; ++i) rk4<N>(x, v, tau, kG, T / 60);
    const V ref = (v - qd1) / T;
    for (int i = 0; i < steps; ++i) w.step(dt, tau);
    const V got = (w.qd() - qd1) / T;
    const double e = (got - ref).cwiseAbs().maxCoeff();
    s.worst_abs = std::max(s.worst_abs, e);
    s.worst_rel = std::max(s.worst_rel, e / ref.cwiseAbs().maxCoeff());
  }
  return s;
}

// Runs body<6>() or body<7>() for the robot of HDRAC_URDF.
#define FOR_DOF(body) (dof() == 7 ? body<7>() : body<6>())
}  // namespace

// ---- world ----------------------------------------------------------------------------------------------
template <int N>
void angles_read_back_n() {
  using V = robot::VecOf<N>;
  WorldN<N> w(model_n<N>(), {kG});
  std::mt19937_64 r(1);
  for (int k = 0; k < 200; ++k) {
    const V q = random_q<N>(r), qd = random_vec<N>(r, 2.0);
    w.set_state(q, qd);
    w.step(1e-7, robot::inverse_dynamics(model_n<N>(), q, qd, V::Zero(), kG));  // a negligible step: reads ODE back
    for (int i = 0; i < N; ++i) {
      ck_assert_msg(std::abs(w.q()[i] - q[i]) < 1e-6, "joint %d: q %g read %g", i + 1, q[i], w.q()[i]);
      ck_assert_msg(std::abs(w.qd()[i] - qd[i]) < 1e-5, "joint %d: qd %g read %g", i + 1, qd[i], w.qd()[i]);
    }
    ck_assert(w.joint_separation() < 1e-12);
  }
}
START_TEST(angles_read_back) { FOR_DOF(angles_read_back_n); }
END_TEST

template <int N>
void accelerations_match_model_n() {
  const Bounds& b = bounds();
  WorldN<N> w(model_n<N>(), {kG});
  const ErrStats s1000 = compare(w, 1e-3, 1.5, 300, 7);
  const ErrStats s250 = compare(w, 2.5e-4, 1.5, 300, 7);
  const ErrStats s125 = compare(w, 1.25e-4, 1.5, 300, 7);
  const ErrStats fast250 = compare(w, 2.5e-4, 3.0, 300, 9);
  const ErrStats fast125 = compare(w, 1.25e-4, 3.0, 300, 9);
  const ErrStats cold250 = compare(w, 2.5e-4, 1.5, 300, 7, false);
  WorldN<N> ode_gyro(model_n<N>(), {kG, 0.0, true});
  const ErrStats g250 = compare(ode_gyro, 2.5e-4, 3.0, 300, 9);
  std::printf("%s: mean qdd over a 3 ms period, ODE vs model, 300 random (q, |qd|<=1.5, |qdd*|<=5): worst |e| rad/s^2 "
              "(worst |e|inf/|qdd|inf): 1 ms %.3g (%.2g%%), 0.25 ms %.3g (%.2g%%), 0.125 ms %.3g (%.2g%%); "
              "|qd|<=3: 0.25 ms %.3g (%.2g%%), 0.125 ms %.3g (%.2g%%); from a fresh state, 0.25 ms %.3g (%.2g%%); "
              "ODE's gyroscopic mode, |qd|<=3, 0.25 ms %.3g (%.2g%%)\n",
              robot_name().c_str(), s1000.worst_abs, 100 * s1000.worst_rel, s250.worst_abs, 100 * s250.worst_rel,
              s125.worst_abs, 100 * s125.worst_rel, fast250.worst_abs, 100 * fast250.worst_rel, fast125.worst_abs,
              100 * fast125.worst_rel, cold250.worst_abs, 100 * cold250.worst_rel, g250.worst_abs, 100 * g250.worst_rel);
  ck_assert_msg(s250.worst_abs < b.abs250 && s250.worst_rel < b.rel250, "0.25 ms: %g, %g", s250.worst_abs, s250.worst_rel);
  ck_assert_msg(s1000.worst_abs < b.abs1000 && s1000.worst_rel < b.rel1000, "1 ms: %g, %g", s1000.worst_abs, s1000.worst_rel);
  ck_assert_msg(fast125.worst_abs < b.abs125 && fast125.worst_rel < b.rel125, "qd 3, 0.125 ms: %g, %g",
                fast125.worst_abs, fast125.worst_rel);
  // First order in the step: halving it about halves the error.
  ck_assert(s125.worst_abs < 0.65 * s250.worst_abs && s250.worst_abs < 0.35 * s1000.worst_abs);
  // The explicit gyroscopic term beats ODE's implicit one at speed.
  ck_assert_msg(fast250.worst_abs < b.gyro_ratio * g250.worst_abs, "explicit %g vs ODE %g", fast250.worst_abs, g250.worst_abs);
}
START_TEST(accelerations_match_model) { FOR_DOF(accelerations_match_model_n); }
END_TEST

namespace {
// A smooth reference motion tracked by computed torque, integrated with the torque held per 3 ms period.
template <int N>
robot::VecOf<N> motion(double t, const robot::VecOf<N>& q0) {
  robot::VecOf<N> d;
  for (int i = 0; i < N; ++i) d[i] = 0.4 * std::sin(1.3 * t + i) - 0.4 * std::sin(double(i));
  return q0 + d;
}
template <int N>
robot::VecOf<N> tracking_torque(const robot::VecOf<N>& q, const robot::VecOf<N>& qd, double t,
                                const robot::VecOf<N>& q0) {
  const double h = 1e-4;
  const robot::VecOf<N> r = motion<N>(t, q0), rd = (motion<N>(t + h, q0) - motion<N>(t - h, q0)) / (2 * h);
  const robot::VecOf<N> rdd = (motion<N>(t + h, q0) - 2 * r + motion<N>(t - h, q0)) / (h * h);
  const robot::VecOf<N> a = rdd + 64 * (r - q) + 16 * (rd - qd);
  return robot::inverse_dynamics(model_n<N>(), q, qd, a, kG);
}
}  // namespace

template <int N>
void drift_over_10_s_n() {
  const Bounds& b = bounds();
  const robot::VecOf<N> q0 = first<N>(b.q0);
  for (double dt : {2.5e-4, 1e-3}) {
    WorldN<N> w(model_n<N>(), {kG});
    w.set_state(q0, robot::VecOf<N>::Zero());
    double worst = 0, worst_track = 0;
    const int sub = int(std::lround(3e-3 / dt));
    for (int k = 0; k < 3334; ++k) {  // 10 s of 3 ms periods
      const double t = k * 3e-3;
      const robot::VecOf<N> tau = tracking_torque<N>(w.q(), w.qd(), t, q0);
      for (int s = 0; s < sub; ++s) {
        ck_assert(w.step(dt, tau));
        worst = std::max(worst, w.joint_separation());
      }
      worst_track = std::max(worst_track, (w.q() - motion<N>(t + 3e-3, q0)).cwiseAbs().maxCoeff());
    }
    std::printf("%s: drift over 10 s tracking a 1.3 rad/s sine on all joints, physics step %.3g ms: max joint "
                "separation %.2e m, max tracking error %.2e rad\n", robot_name().c_str(), dt * 1e3, worst, worst_track);
    ck_assert_msg(worst < (dt < 5e-4 ? b.drift250 : b.drift1000), "joint separation %g m at dt %g", worst, dt);
    ck_assert_msg(worst_track < b.track, "tracking error %g", worst_track);
  }
}
START_TEST(drift_over_10_s) { FOR_DOF(drift_over_10_s_n); }
END_TEST

template <int N>
void trajectory_matches_model_n() {
  // q(t) over 1 s under the same held torques: ODE (0.25 ms) against RK4 of the model's forward dynamics
  // (0.05 ms), both from the same start; torques from the model trajectory so both see identical inputs.
  using V = robot::VecOf<N>;
  const Bounds& b = bounds();
  const V q0 = first<N>(b.q_traj);
  std::vector<V> taus;
  V q = q0, qd = V::Zero();
  std::vector<V> ref_q;
  for (int k = 0; k < 334; ++k) {
    const V tau = tracking_torque<N>(q, qd, k * 3e-3, q0);
    taus.push_back(tau);
    for (int s = 0; s < 60; ++s) rk4<N>(q, qd, tau, kG, 5e-5);
    ref_q.push_back(q);
  }
  WorldN<N> w(model_n<N>(), {kG});
  w.set_state(q0, V::Zero());
  double worst = 0;
  for (size_t k = 0; k < taus.size(); ++k) {
    for (int s = 0; s < 12; ++s) w.step(2.5e-4, taus[k]);
    worst = std::max(worst, (w.q() - ref_q[k]).cwiseAbs().maxCoeff());
  }
  std::printf("%s: q(t) over 1 s, ODE at 0.25 ms vs RK4 of the model's forward dynamics: max |dq| %.2e rad\n",
              robot_name().c_str(), worst);
  ck_assert_msg(worst < b.traj, "trajectory deviates by %g rad", worst);

  // Torque-free, gravity-free motion for 1 s: kinetic energy is conserved, and q follows the model.
  const Vec3 g0 = Vec3::Zero();
  const V qa = first<N>(b.q0), qda = first<N>(b.qd_free);
  V x = qa, v = qda;
  for (int i = 0; i < 10000; ++i) rk4<N>(x, v, V::Zero(), g0, 1e-4);
  WorldN<N> wf(model_n<N>(), {g0});
  wf.set_state(qa, qda);
  for (int i = 0; i < 4000; ++i) wf.step(2.5e-4, V::Zero());
  const double e0 = robot::kinetic_energy(model_n<N>(), qa, qda), e1 = robot::kinetic_energy(model_n<N>(), wf.q(), wf.qd());
  const double dq = (wf.q() - x).cwiseAbs().maxCoeff();
  std::printf("%s: free motion over 1 s at 0.25 ms: kinetic energy %.3e relative drift; |q - q_model| %.2e rad\n",
              robot_name().c_str(), std::abs(e1 - e0) / e0, dq);
  ck_assert_msg(std::abs(e1 - e0) / e0 < b.energy, "energy drift %g", std::abs(e1 - e0) / e0);
  ck_assert_msg(dq < b.free_dq, "free motion deviates by %g rad", dq);
}
START_TEST(trajectory_matches_model) { FOR_DOF(trajectory_matches_model_n); }
END_TEST

template <int N>
void physics_step_time_n() {
  using V = robot::VecOf<N>;
  WorldN<N> w(model_n<N>(), {kG});
  const V q0 = first<N>(bounds().q0);
  w.set_state(q0, V::Constant(0.5));
  const V tau = robot::inverse_dynamics(model_n<N>(), q0, V::Zero(), V::Zero(), kG);
  for (int i = 0; i < 1000; ++i) w.step(2.5e-4, tau);
  // The best of 20 batches of 1000 steps (the least disturbed by other load on the machine) and the median.
  std::vector<double> us;
  for (int b = 0; b < 20; ++b) {
    const int64_t t0 = common::mono_ns();
    for (int i = 0; i < 1000; ++i) w.step(2.5e-4, tau);
    us.push_back(double(common::mono_ns() - t0) / 1000 / 1e3);
  }
  std::sort(us.begin(), us.end());
  std::printf("%s: one physics step (dWorldStep + explicit gyroscopic terms + joint read-out): best %.2f us, median "
              "%.2f us; a 3 ms control period at 0.25 ms (12 steps): ~%.0f us\n", robot_name().c_str(), us[0], us[10],
              12 * us[0]);
  ck_assert_msg(us[0] < 100, "%g us per step", us[0]);
}
START_TEST(physics_step_time) { FOR_DOF(physics_step_time_n); }
END_TEST

// ---- plant ----------------------------------------------------------------------------------------------
namespace {
Scenario scenario(const std::vector<std::string>& sets = {}) {
  return load_scenario(source_dir() + "/scenarios/example2.yaml", sets);
}
std::string read_text(const char* path) {
  std::FILE* f = std::fopen(path, "rb");
  ck_assert(f != nullptr);
  std::string text;
  char buf[4096];
  for (size_t n; (n = std::fread(buf, 1, sizeof buf, f)) > 0;) text.append(buf, n);
  std::fclose(f);
  return text;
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
  // Example 5 starts on the N = 0 circle itself (|N| only the rounding of the inverse kinematics); a
  // singular_offset moves it outward, and |N| grows with the offset.
  const Scenario s5 = load_scenario(source_dir() + "/scenarios/example5.yaml");
  ck_assert(s5.initial.singular_offset == 0.0);
  const double e = std::hypot(s5.initial.position.x(), s5.initial.position.y());
  for (double off : {0.0, 1e-4}) {
    Scenario s = s5;
    s.initial.singular_offset = off;
    const Vec6 q5 = initial_joints(model(), s);
    robot::forward_kinematics(model(), q5, k);
    const double r = std::hypot(k.wrist_center.x(), k.wrist_center.y());
    ck_assert_msg(std::abs(r - (e + off)) < 1e-12, "r %g", r);
    const double N5 = robot::singularity(model().puma, q5).N;
    std::printf("example 5 start: N = %.3e m for singular_offset %g m\n", N5, off);
    if (off == 0.0)
      ck_assert(std::abs(N5) < 1e-12);
    else
      ck_assert(std::abs(N5) > 1e-3 && std::abs(N5) < 2e-2);  // sqrt(r^2 - e^2) ~ sqrt(2 e 1e-4) = 5.5 mm
  }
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
  // ... however far beyond: a real drive saturates (the paper's law asks up to ~57x on joint 1) ...
  joint_torque_t far = cmd(10);
  far.torque[0] = 60.0 * lim[0];
  far.torque[4] = -1e6;
  ck_assert(check(v, encode(far), 10, 9, tau, c) == Verdict::Apply && c);
  ck_assert(tau[0] == lim[0] && tau[4] == -lim[4]);
  // ... but 1e308 (beyond 1e7 N m, a value no law produces) is implausible: rejected in every mode,
  // answered state or not.
  joint_torque_t absurd = cmd(10);
  absurd.torque[4] = 1e308;
  ck_assert(check(v, encode(absurd), 10, 10, tau, c) == Verdict::OverLimit);
  absurd.torque[4] = -2e7;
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
  ck_assert_int_eq(k.received, 15);
  ck_assert_int_eq(k.applied, 4);
  ck_assert_int_eq(k.duplicates, 1);
  ck_assert_int_eq(k.bad_seq, 2);
  ck_assert_int_eq(k.num_joints, 1);
  ck_assert_int_eq(k.non_finite, 2);
  ck_assert_int_eq(k.undecodable, 2);
  ck_assert_int_eq(k.bad_utime, 1);
  ck_assert_int_eq(k.over_limit, 2);
  ck_assert_int_eq(k.clipped, 2);
  ck_assert_int_eq(k.rejected(), 10);
  ck_assert_int_eq(vr.counters().over_limit, 1);
  ck_assert_int_eq(vi.counters().over_limit, 1);
}
END_TEST

// Hostile numbers in the seq and utime rules: a negative state_seq within the window of a young run
// (newest 3) answers no state (it indexed the ring before its start), and a utime of INT64_MIN is far from
// its state's without the difference overflowing.
START_TEST(validation_hostile_seq_and_utime) {
  const Vec6 lim = model().effort_limits();
  CommandValidator v(lim, true, false, 32);
  for (int64_t k = 0; k <= 3; ++k) v.record_state(k, k * 3000);
  Vec6 tau;
  bool c;
  for (int64_t seq : {-1, -5, -29}) ck_assert(check(v, encode(cmd(seq)), 3, -1, tau, c) == Verdict::BadSeq);
  joint_torque_t m = cmd(2);
  for (int64_t u : {INT64_MIN, INT64_MIN + 1, INT64_MAX}) {
    m.utime = u;
    ck_assert(check(v, encode(m), 3, -1, tau, c) == Verdict::BadUtime);
  }
  m.utime = 2 * 3000 - 1000000;  // 1 s early: the tolerance, still accepted
  ck_assert(check(v, encode(m), 3, -1, tau, c) == Verdict::Apply);
  ck_assert_int_eq(v.counters().bad_seq, 3);
  ck_assert_int_eq(v.counters().bad_utime, 3);
}
END_TEST

// The validator of an N-joint robot: a command of N torques applies (clipped at the URDF's efforts when
// enforcing), one of any other count is a NumJoints rejection (6 torques to the Panda, 7 to a 6-joint arm).
template <int N>
void validation_joints_n() {
  using V = robot::VecOf<N>;
  const V lim = model_n<N>().effort_limits();
  CommandValidatorN<N> v(lim, true, false, 32);
  for (int64_t k = 0; k <= 3; ++k) v.record_state(k, k * 3000);
  V tau;
  bool c = false;
  joint_torque_t m = cmd(1, 0.5, N);
  m.torque[size_t(N - 1)] = -2.0 * lim[N - 1];
  std::vector<uint8_t> b = encode(m);
  common::Received rx{b.data(), int(b.size()), 0, 0};
  ck_assert(v.check(rx, 3, 0, tau, c) == Verdict::Apply && c);
  ck_assert(tau[0] == 0.5 && tau[N - 1] == -lim[N - 1]);
  for (int n : {N - 1, N + 1, 13 - N}) {
    b = encode(cmd(2, 0.5, n));
    common::Received other{b.data(), int(b.size()), 0, 0};
    ck_assert(v.check(other, 3, 1, tau, c) == Verdict::NumJoints);
  }
  ck_assert_int_eq(v.counters().applied, 1);
  ck_assert_int_eq(v.counters().num_joints, 3);
  ck_assert_int_eq(v.last().num_joints, N);  // the rejected counts never reached the decoder
}
START_TEST(validation_joints) { FOR_DOF(validation_joints_n); }
END_TEST

// A URDF joint without effort and velocity limits (a continuous joint with no <limit>) is unbounded for
// the plant as for the controller: never clipped when enforcing, and braked by a motor without a torque
// bound, which locks it. The PUMA with joint 1 made continuous and its <limit> removed.
START_TEST(unbounded_limit) {
  std::FILE* f = std::fopen(urdf(), "rb");
  ck_assert(f != nullptr);
  std::string xml;
  char buf[4096];
  for (size_t n; (n = std::fread(buf, 1, sizeof buf, f)) > 0;) xml.append(buf, n);
  std::fclose(f);
  const std::string from = "<joint name=\"joint1\" type=\"revolute\">";
  const size_t at = xml.find(from), lim = xml.find("<limit", at), lim_end = xml.find("/>", lim);
  ck_assert(at != std::string::npos && lim != std::string::npos && lim_end != std::string::npos);
  xml.erase(lim, lim_end + 2 - lim);
  xml.replace(at, from.size(), "<joint name=\"joint1\" type=\"continuous\">");
  const robot::Model m = robot::Model::from_urdf_string(xml, "puma560-continuous.urdf");
  ck_assert(std::isinf(m.joints[0].effort) && m.joints[0].effort > 0 && std::isinf(m.joints[0].velocity));
  ck_assert(m.joints[1].effort == model().joints[1].effort);
  Plant p(m, plant_setup(m, scenario({"plant.enforce_torque_limits=true"})));
  ck_assert(std::isinf(p.limits()[0]));
  CommandValidator v(p.limits(), true, false, 32);
  v.record_state(1, 3000);
  joint_torque_t big = cmd(1, 0.0);
  big.torque[0] = 5e4;                            // 500 x the PUMA's joint-1 effort: applied as is
  big.torque[1] = -3.0 * model().joints[1].effort;  // a bounded joint: clipped
  Vec6 tau;
  bool c = false;
  ck_assert(check(v, encode(big), 1, 0, tau, c) == Verdict::Apply && c);
  ck_assert(tau[0] == 5e4 && tau[1] == -model().joints[1].effort);
  // The brake: joint 1 turning at 2 rad/s is stopped within one period, with a finite torque.
  p.reset(p.initial_q(), Vec6::Unit(0) * 2.0);
  ck_assert(p.step_period(Vec6::Zero(), true));
  std::printf("unbounded joint 1: brake torque %g N m, speed after one braked period %g rad/s\n", p.torque_applied()[0],
              p.qd()[0]);
  ck_assert(std::isfinite(p.torque_applied()[0]) && std::abs(p.torque_applied()[0]) > 0);
  ck_assert_msg(std::abs(p.qd()[0]) < 1e-3, "joint 1 still at %g rad/s", p.qd()[0]);
}
END_TEST

// plant.enforce_position_limits: joint 1 (no gravity about it, the world without gravity) driven at 2 rad/s
// into its upper stop and pushed on stays on it, one hit; pulled off and pushed back, a second; off, or
// with joint 1 continuous, it passes the limit and nothing is counted.
static Plant stop_plant(const robot::Model& m, bool enforce) {
  PlantSetup su = plant_setup(m, scenario({enforce ? "plant.enforce_position_limits=true" : "plant.enforce_position_limits=false"}));
  su.gravity = Vec3::Zero();
  su.q0[0] = m.joints[0].upper - 0.05;
  su.qd0 = Vec6::Unit(0) * 2.0;
  return Plant(m, su);
}

START_TEST(joint_stops) {
  const robot::Model& m = model();
  const double up = m.joints[0].upper;
  Plant p = stop_plant(m, true);
  const Vec6 push = Vec6::Unit(0) * 10.0;
  double worst = -INFINITY;
  for (int k = 0; k < 100; ++k) {
    ck_assert(p.step_period(push, false));
    worst = std::max(worst, p.q()[0]);
    ck_assert_msg(p.q()[0] <= up, "period %d: joint 1 at %.17g beyond its limit %.17g", k, p.q()[0], up);
  }
  std::printf("joint stop: joint 1 at %.17g (limit %.17g), %.3g rad/s, hits %lld\n", p.q()[0], up, p.qd()[0],
              (long long)p.limit_hits_total());
  ck_assert(p.q()[0] == up && p.qd()[0] == 0.0);
  ck_assert(p.limit_hits()[0] == 1 && p.limit_hits_total() == 1);
  for (int k = 0; k < 20; ++k) ck_assert(p.step_period(-push, false));  // pulled off the stop
  ck_assert(p.q()[0] < up - 1e-3 && p.qd()[0] < 0);
  ck_assert(p.limit_hits_total() == 1);
  for (int k = 0; k < 200 && p.limit_hits_total() == 1; ++k) ck_assert(p.step_period(push * 5, false));
  ck_assert(p.limit_hits()[0] == 2 && p.q()[0] == up);
  p.reset();
  ck_assert(p.limit_hits_total() == 0);

  Plant off = stop_plant(m, false);
  for (int k = 0; k < 100; ++k) ck_assert(off.step_period(push, false));
  ck_assert_msg(off.q()[0] > up + 0.1, "without stops joint 1 at %g", off.q()[0]);
  ck_assert(off.limit_hits_total() == 0);

  std::string xml = read_text(urdf());
  const std::string from = "<joint name=\"joint1\" type=\"revolute\">";
  const size_t at = xml.find(from);
  ck_assert(at != std::string::npos);
  xml.replace(at, from.size(), "<joint name=\"joint1\" type=\"continuous\">");
  const robot::Model mc = robot::Model::from_urdf_string(xml, "puma560-continuous.urdf");
  ck_assert(std::isinf(mc.joints[0].upper));
  PlantSetup su = plant_setup(mc, scenario({"plant.enforce_position_limits=true"}));
  su.gravity = Vec3::Zero();
  su.q0[0] = up - 0.05;
  su.qd0 = Vec6::Unit(0) * 2.0;
  Plant cont(mc, su);
  for (int k = 0; k < 100; ++k) ck_assert(cont.step_period(push, false));
  ck_assert_msg(cont.q()[0] > up + 0.1, "continuous joint 1 at %g", cont.q()[0]);
  ck_assert(cont.limit_hits_total() == 0);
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

// ---- the plant's features, on every robot ----------------------------------------------------------------
// What a features check changes in the plant. For the PUMA the change goes through example 2's scenario
// keys, so that those are what is tested; another robot has no scenario of its own, and gets a PlantSetupN.
struct Changes {
  bool kick = false;  // joint 4 +0.5 rad/s at 0.03 s
  double friction1 = 0, payload = 0, noise = 0;
  unsigned seed = 1;
};
template <int N>
PlantSetupN<N> setup_with(const Changes& c) {
  if constexpr (N == 6) {
    if (robot_name() == "puma560") {
      std::vector<std::string> sets;
      if (c.kick)
        sets = {"disturbance.enabled=true", "disturbance.time=0.03", "disturbance.joint=4", "disturbance.delta_velocity=0.5"};
      if (c.friction1 != 0) sets.push_back("plant.mismatch.friction=[" + std::to_string(c.friction1) + ", 0, 0, 0, 0, 0]");
      if (c.payload != 0) sets.push_back("plant.mismatch.payload=" + std::to_string(c.payload));
      if (c.noise != 0)
        sets.insert(sets.end(), {"plant.mismatch.torque_noise=" + std::to_string(c.noise),
                                 "plant.mismatch.seed=" + std::to_string(c.seed)});
      return plant_setup(model(), scenario(sets));
    }
  }
  PlantSetupN<N> su;
  su.q0 = first<N>(bounds().q0);
  su.disturbance.enabled = c.kick;
  su.disturbance.time = 0.03;
  su.disturbance.joint = 4;
  su.disturbance.delta_velocity = 0.5;
  su.friction[0] = c.friction1;
  su.payload = c.payload;
  su.torque_noise = c.noise;
  su.noise_seed = c.seed;
  return su;
}

template <int N>
void plant_features_n() {
  using V = robot::VecOf<N>;
  const robot::ModelN<N>& m = model_n<N>();
  auto hold = [&](const PlantN<N>& pl) { return robot::inverse_dynamics(m, pl.q(), pl.qd(), V::Zero(), kG); };
  // Kick: joint 4's rate jumps by delta_velocity at the first period starting at t >= time.
  PlantN<N> p(m, setup_with<N>({true}));
  for (int k = 0; k < 10; ++k) p.step_period(hold(p), false);
  ck_assert(!p.kicked());
  ck_assert(std::abs(p.qd()[3]) < 1e-6);
  p.step_period(hold(p), false);
  ck_assert(p.kicked());
  ck_assert_msg(std::abs(p.qd()[3] - 0.5) < 0.02, "qd4 after kick %g", p.qd()[3]);
  ck_assert_int_eq(p.utime(), 33000);
  // Brake: from the kicked motion, the brake stops every joint within a few periods, within the limits.
  int periods = 0;
  while (p.qd().cwiseAbs().maxCoeff() > 1e-3 && periods < 100) {
    p.step_period(V::Zero(), true);
    ++periods;
    // A saturated brake motor reads back from ODE's joint feedback up to 6e-5 of its limit beyond it (the
    // Panda's joint 6 while the kick on joint 4 is stopped); the PUMA's never saturates here.
    for (int i = 0; i < N; ++i)
      ck_assert_msg(std::abs(p.torque_applied()[i]) <= p.limits()[i] * (1 + 1e-4), "period %d joint %d: brake %g N m, limit %g",
                    periods, i + 1, p.torque_applied()[i], p.limits()[i]);
  }
  std::printf("%s: brake: joint 4 at 0.5 rad/s stopped (|qd| < 1e-3) in %d periods\n", robot_name().c_str(), periods);
  ck_assert_int_le(periods, 3);
  const V held = p.q();
  for (int k = 0; k < 100; ++k) p.step_period(V::Zero(), true);
  ck_assert((p.q() - held).cwiseAbs().maxCoeff() < 1e-4);
  // The brake holds gravity: its mean torque is the gravity torque.
  const V gh = robot::inverse_dynamics(m, p.q(), V::Zero(), V::Zero(), kG);
  ck_assert_msg((p.torque_applied() - gh).cwiseAbs().maxCoeff() < 1e-3 * gh.cwiseAbs().maxCoeff() + 1e-3,
                "brake torque %g vs gravity %g (joint 2)", p.torque_applied()[1], gh[1]);
  // Friction: viscous b = 2 N m s/rad on joint 1, no other torque beyond gravity: qd1 decays.
  PlantN<N> pf(m, setup_with<N>({false, 2.0}));
  pf.reset(pf.initial_q(), V::Unit(0));
  for (int k = 0; k < 100; ++k) pf.step_period(robot::inverse_dynamics(m, pf.q(), V::Zero(), V::Zero(), kG), false);
  ck_assert_msg(pf.qd()[0] < 0.9 && pf.qd()[0] > 0.0, "qd1 %g", pf.qd()[0]);
  // Payload 2 kg: gravity compensation from the model (no payload) lets the arm sag.
  PlantN<N> pp(m, setup_with<N>({false, 0, 2.0}));
  const V qs = pp.q();
  for (int k = 0; k < 50; ++k) pp.step_period(robot::inverse_dynamics(m, pp.q(), V::Zero(), V::Zero(), kG), false);
  ck_assert_msg((pp.q() - qs).cwiseAbs().maxCoeff() > 1e-3, "payload moved nothing");
  ck_assert(std::abs(dynamic_cast<WorldN<N>&>(pp.world()).body_link(N - 1).mass - (m.links[N - 1].mass + 2.0)) < 1e-12);
  // Noise: same seed, same bits; another seed, other bits; applied torque = command + noise.
  const V g0 = robot::inverse_dynamics(m, p.initial_q(), V::Zero(), V::Zero(), kG);
  auto run = [&](unsigned seed) {
    PlantN<N> pn(m, setup_with<N>({false, 0, 0, 0.5, seed}));
    for (int k = 0; k < 30; ++k) pn.step_period(g0, false);
    return std::make_pair(pn.q(), pn.torque_applied());
  };
  const auto a = run(1), b = run(1), c = run(2);
  ck_assert(a.first == b.first && a.second == b.second);
  ck_assert(!(a.first == c.first));
  ck_assert((a.second - g0).cwiseAbs().maxCoeff() > 1e-3 && (a.second - g0).cwiseAbs().maxCoeff() < 5.0);
}
START_TEST(plant_features) { FOR_DOF(plant_features_n); }
END_TEST

// The PUMA's no_alloc suite also counts the validator's checks; this one the plant alone.
template <int N>
void plant_no_allocation_n() {
  using V = robot::VecOf<N>;
  PlantSetupN<N> su = setup_with<N>({});
  su.friction = V::Constant(0.05);
  su.payload = 1.0;
  su.torque_noise = 0.1;
  su.enforce_torque_limits = true;
  su.disturbance.enabled = true;
  su.disturbance.time = 0.3;
  PlantN<N> p(model_n<N>(), su);
  auto period = [&](int k) {
    const V g = robot::inverse_dynamics(model_n<N>(), p.q(), p.qd(), -5.0 * p.qd(), kG);
    ck_assert(p.step_period(g, k % 50 >= 40));
  };
  for (int k = 0; k < 60; ++k) period(k);  // warm-up: ODE sizes its step arena once
  const long before = g_allocs.load();
  for (int k = 60; k < 400; ++k) period(k);
  const long n = g_allocs.load() - before;
  std::printf("%s: heap allocations in 340 periods (4080 physics steps, brake on and off, kick, noise, friction): %ld\n",
              robot_name().c_str(), n);
  ck_assert(p.kicked());
  ck_assert_int_eq(n, 0);
}
START_TEST(plant_no_allocation) { FOR_DOF(plant_no_allocation_n); }
END_TEST

static Suite* suite(const char* name, const TTest* t, int timeout = 120) {
  Suite* s = hdrac_suite_create(name);
  TCase* tc = tcase_create("core");
  tcase_set_timeout(tc, timeout);
  tcase_add_test(tc, t);
  suite_add_tcase(s, tc);
  return s;
}

// The PUMA (the default HDRAC_URDF) runs every suite; another robot the world suites, and the plant's
// features and allocation count built from a PlantSetupN (the scenarios are the PUMA's).
int main() {
  dSetAllocHandler(ode_alloc);
  dSetReallocHandler(ode_realloc);
  dSetFreeHandler(ode_free);
  const bool puma = robot_name() == "puma560";
  suite("angles", angles_read_back);
  suite("accuracy", accelerations_match_model);
  suite("drift", drift_over_10_s, 240);
  suite("trajectory", trajectory_matches_model);
  suite("step_time", physics_step_time);
  if (puma) {
    suite("initial", initial_state_from_scenarios);
    Suite* v = suite("validate", validation_rules);
    suite_add_tcase(v, [] {
      TCase* tc = tcase_create("hostile");
      tcase_add_test(tc, validation_hostile_seq_and_utime);
      return tc;
    }());
    suite("unbounded_limit", unbounded_limit);
    suite("joint_stops", joint_stops);
    suite("no_alloc", no_allocation_per_period);
  } else {
    suite("no_alloc", plant_no_allocation);
  }
  suite("validate_joints", validation_joints);
  suite("features", plant_features);
  return hdrac_check_main();
}
