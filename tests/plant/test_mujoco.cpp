// Check suites of the MuJoCo world: its mass matrix against the model's (PUMA 560, Panda, UR5), the URDFs
// as MuJoCo alone sees them (the PUMA's inconsistent inertias, the Panda's finger joints), the same held
// torques open loop on ODE, on MuJoCo and on an RK4 integration of the model's forward dynamics, the
// brake, the payload, the plant's engine selection, and the bad inputs (a URDF MuJoCo cannot compile, a model whose
// degrees of freedom are not the chain's, a wrong step).
#include <hdrac/config/config_io.hpp>

#include <mujoco/mujoco.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <random>
#include <string>

#include "hdrac/plant/mujoco_world.hpp"
#include "hdrac/plant/payload.hpp"
#include "hdrac/plant/plant.hpp"
#include "hdrac/plant/world.hpp"

#include "check_main.h"

using namespace hdrac;
using namespace hdrac::plant;

namespace {
std::string src(const std::string& rel) { return std::string(getenv("HDRAC_SOURCE_DIR") ? getenv("HDRAC_SOURCE_DIR") : ".") + "/" + rel; }
const Vec3 kG(0, 0, -9.81);

template <int N>
double mass_agreement(const std::string& urdf) {
  const robot::ModelN<N> m = robot::ModelN<N>::load(src(urdf));
  using Vec = robot::VecOf<N>;
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-M_PI, M_PI);
  Vec q0;
  for (int i = 0; i < N; ++i) q0[i] = u(rng);
  MujocoWorldN<N> w(m, {kG, 0.001}, q0);
  ck_assert_int_eq(w.nq(), N);
  double worst = 0;
  for (int k = 0; k < 20; ++k) {
    Vec q;
    for (int i = 0; i < N; ++i) q[i] = u(rng);
    worst = std::max(worst, w.mass_matrix_error(q));
  }
  std::printf("%s: MuJoCo's mass matrix vs the model's at 20 random configurations: max relative difference %.3g\n",
              urdf.c_str(), worst);
  ck_assert_msg(worst <= 1e-9, "%s: %.3g", urdf.c_str(), worst);
  return worst;
}
}  // namespace

START_TEST(mass_matrices_agree) {
  mass_agreement<6>("robot/puma560.urdf");
  mass_agreement<7>("robot/panda.urdf");
  mass_agreement<6>("robot/ur5.urdf");
}
END_TEST

// What MuJoCo makes of the URDFs unedited: the PUMA is refused for its inertias, the Panda has 9 joints.
START_TEST(urdfs_as_mujoco_reads_them) {
  char err[1000] = "";
  mjModel* puma = mj_loadXML(src("robot/puma560.urdf").c_str(), nullptr, err, sizeof err);
  ck_assert_ptr_null(puma);
  ck_assert_msg(std::string(err).find("A + B >= C") != std::string::npos, "%s", err);
  mjModel* panda = mj_loadXML(src("robot/panda.urdf").c_str(), nullptr, err, sizeof err);
  ck_assert_ptr_nonnull(panda);
  ck_assert_int_eq(panda->nq, 9);
  mj_deleteModel(panda);
  // The edited PUMA: links 1 and 3 shifted at compile time; the Panda's fingers fixed.
  const robot::Model pm = robot::Model::load(src("robot/puma560.urdf"));
  const MujocoUrdf pu = mujoco_urdf(pm);
  ck_assert_int_eq(int(pu.shifts.size()), 2);
  ck_assert_str_eq(pu.shifts[0].first.c_str(), "link1");
  ck_assert_str_eq(pu.shifts[1].first.c_str(), "link3");
  const robot::Model7 am = robot::Model7::load(src("robot/panda.urdf"));
  ck_assert_int_eq(int(am.locked_joints.size()), 2);
  MujocoWorldN<7> w(am, {kG, 0.001}, robot::VecOf<7>::Zero());
  ck_assert_int_eq(w.nq(), 7);
  ck_assert_str_eq(w.engine_version().c_str(), "4.2.0");
}
END_TEST

namespace {
template <int N>
using Vec = robot::VecOf<N>;

// The model's forward dynamics by classical RK4 at h, the torque held.
template <int N>
void rk4(const robot::ModelN<N>& m, Vec<N>& q, Vec<N>& qd, const Vec<N>& tau, double h) {
  auto f = [&](const Vec<N>& a, const Vec<N>& b) { return robot::forward_dynamics(m, a, b, tau, kG); };
  const Vec<N> k1q = qd, k1v = f(q, qd);
  const Vec<N> k2q = qd + h / 2 * k1v, k2v = f(q + h / 2 * k1q, qd + h / 2 * k1v);
  const Vec<N> k3q = qd + h / 2 * k2v, k3v = f(q + h / 2 * k2q, qd + h / 2 * k2v);
  const Vec<N> k4q = qd + h * k3v, k4v = f(q + h * k3q, qd + h * k3v);
  q += h / 6 * (k1q + 2 * k2q + 2 * k3q + k4q);
  qd += h / 6 * (k1v + 2 * k2v + 2 * k3v + k4v);
}

// 1 s of held torques (gravity at the start pose plus M(q0) times 2 rad/s^2 sines, a new value each 3 ms period)
// open loop on ODE, MuJoCo and the reference (RK4 at 0.1 ms); the largest state difference over the run,
// relative to the largest |state| (q in rad, qd in rad/s, one vector).
// With a payload, both engines carry it and the reference is the model with it merged (with_payload).
template <int N>
void open_loop(const std::string& urdf, double max_mj_ref, double max_ode_mj, double payload = 0) {
  const robot::ModelN<N> m0 = robot::ModelN<N>::load(src(urdf)), m = with_payload(m0, payload);
  PlantSetupN<N> s;
  s.gravity = kG;
  s.payload = payload;
  for (int i = 0; i < N; ++i) s.q0[i] = 0.3 * std::sin(1.0 + i);
  PlantSetupN<N> sm = s;
  sm.engine = "mujoco";
  PlantN<N> ode(m0, s), mj(m0, sm);
  Vec<N> q = s.q0, qd = Vec<N>::Zero();
  const Vec<N> g0 = robot::inverse_dynamics(m, s.q0, Vec<N>::Zero(), Vec<N>::Zero(), kG);
  const robot::MatOf<N> M0 = robot::mass_matrix(m, s.q0);
  double d_om = 0, d_mr = 0, d_or = 0, scale = 0;
  for (int k = 0; k < 333; ++k) {
    Vec<N> a;
    for (int i = 0; i < N; ++i) a[i] = 2.0 * std::sin(2 * M_PI * (0.7 + 0.3 * i) * k * 0.003);
    const Vec<N> tau = g0 + M0 * a;
    ck_assert(ode.step_period(tau, false));
    ck_assert(mj.step_period(tau, false));
    for (int r = 0; r < 30; ++r) rk4(m, q, qd, tau, 1e-4);
    Eigen::Matrix<double, 2 * N, 1> xo, xm, xr;
    xo << ode.q(), ode.qd();
    xm << mj.q(), mj.qd();
    xr << q, qd;
    scale = std::max(scale, xr.cwiseAbs().maxCoeff());
    d_om = std::max(d_om, (xo - xm).cwiseAbs().maxCoeff());
    d_mr = std::max(d_mr, (xm - xr).cwiseAbs().maxCoeff());
    d_or = std::max(d_or, (xo - xr).cwiseAbs().maxCoeff());
  }
  std::fprintf(stderr, "%s, payload %g kg, 1 s open loop, max state difference relative to max |state| %.3g: ODE-MuJoCo %.3g, "
              "MuJoCo-reference %.3g, ODE-reference %.3g\n",
              urdf.c_str(), payload, scale, d_om / scale, d_mr / scale, d_or / scale);
  ck_assert_msg(d_mr / scale <= max_mj_ref, "MuJoCo vs the reference: %.3g", d_mr / scale);
  ck_assert_msg(d_om / scale <= max_ode_mj, "ODE vs MuJoCo: %.3g", d_om / scale);
  // ODE's first-order step is what separates the two engines.
  ck_assert_msg(std::abs(d_or - d_om) <= 0.05 * d_om, "ODE-reference %.3g, ODE-MuJoCo %.3g", d_or / scale, d_om / scale);
}
}  // namespace

START_TEST(open_loop_agreement) {
  open_loop<6>("robot/puma560.urdf", 1e-6, 3e-3);
  open_loop<7>("robot/panda.urdf", 1e-6, 3e-3);
  open_loop<6>("robot/ur5.urdf", 1e-6, 3e-3);
}
END_TEST

// plant.mismatch.payload on MuJoCo: the point mass at the tool point, as ODE merges it. The start-up check
// (mass matrix against the model with the payload, 1e-9) passes, MuJoCo's gravity torques at rest are the
// payload model's (without the payload the arm sags), and the same held torques with 0.5 kg give ODE's and
// the reference's trajectory within the bounds without a payload (with 2 kg the PUMA's open loop reaches
// 107 rad/s, where MuJoCo's 1 ms RK4 itself is 1.8e-6 off the 0.1 ms reference).
template <int N>
void payload_n(const std::string& urdf) {
  const robot::ModelN<N> m0 = robot::ModelN<N>::load(src(urdf)), m = with_payload(m0, 2.0);
  Vec<N> q;
  for (int i = 0; i < N; ++i) q[i] = 0.4 * std::cos(0.5 + i);
  MujocoWorldN<N> w(m0, {kG, 0.001, 1e-9, "", 2.0}, q), bare(m0, {kG, 0.001}, q);
  const double e = w.mass_matrix_error(q);
  ck_assert_msg(e <= 1e-9, "%s: mass matrix with the payload vs with_payload: %.3g", urdf.c_str(), e);
  ck_assert((robot::mass_matrix(m, q) - robot::mass_matrix(m0, q)).cwiseAbs().maxCoeff() > 1e-3);
  // held at rest by the payload model's gravity torques: MuJoCo's accelerations vanish
  const Vec<N> g = robot::inverse_dynamics(m, q, Vec<N>::Zero(), Vec<N>::Zero(), kG);
  w.set_state(q, Vec<N>::Zero());
  bare.set_state(q, Vec<N>::Zero());
  ck_assert(w.step(0.001, g) && bare.step(0.001, g));
  const double held = w.qd().cwiseAbs().maxCoeff(), sags = bare.qd().cwiseAbs().maxCoeff();
  std::fprintf(stderr, "%s, 2 kg payload: mass matrix %.3g relative; after 1 ms under the payload model's gravity torques "
              "|qd| %.3g rad/s with the payload, %.3g without\n", urdf.c_str(), e, held, sags);
  ck_assert_msg(held < 1e-12, "%.3g", held);
  ck_assert_msg(sags > 1e-4, "%.3g", sags);
  open_loop<N>(urdf, 1e-6, 3e-3, 0.5);
}

START_TEST(payload) {
  payload_n<6>("robot/puma560.urdf");
  payload_n<7>("robot/panda.urdf");
  payload_n<6>("robot/ur5.urdf");
}
END_TEST

// The brake stops a moving arm within its torque limits and holds it; the plant reports the engine.
START_TEST(brake_holds) {
  const robot::Model m = robot::Model::load(src("robot/puma560.urdf"));
  PlantSetupN<6> s;
  s.engine = "mujoco";
  s.qd0 << 1, -1, 1, 2, -2, 2;
  s.q0 << 0, -0.5, 0.5, 0, 0.3, 0;
  PlantN<6> p(m, s);
  ck_assert_str_eq(p.world().engine_name().c_str(), "mujoco");
  for (int k = 0; k < 200; ++k) ck_assert(p.step_period(robot::Vec6::Zero(), true));
  std::printf("brake: |qd| after 0.6 s %.3g rad/s\n", p.qd().cwiseAbs().maxCoeff());
  ck_assert(p.qd().cwiseAbs().maxCoeff() < 1e-6);
  for (int i = 0; i < 6; ++i) ck_assert(std::abs(p.torque_applied()[i]) <= p.limits()[i] + 1e-12);
  ck_assert(p.torque_applied().cwiseAbs().maxCoeff() > 1);  // holding against gravity
}
END_TEST

// Bad input: one-line errors.
START_TEST(bad_input) {
  const std::string dir = std::string(getenv("TMPDIR") ? getenv("TMPDIR") : "/tmp");
  // A link with a negative moment: the model loads it, MuJoCo refuses it.
  std::ifstream in(src("robot/puma560.urdf"));
  std::string xml((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const std::string good = "<inertia ixx=\"0.0018\" ixy=\"0\" ixz=\"0\" iyy=\"0.0018\"";
  ck_assert(xml.find(good) != std::string::npos);
  std::string bad = xml;
  bad.replace(bad.find(good), good.size(), "<inertia ixx=\"-0.0018\" ixy=\"0\" ixz=\"0\" iyy=\"0.0018\"");
  const std::string path = dir + "/hdrac-mujoco-bad.urdf";
  std::ofstream(path) << bad;
  bool threw = false;
  try {
    const robot::Model m = robot::Model::load(path);
    MujocoWorldN<6> w(m, {kG, 0.001}, robot::Vec6::Zero());
  } catch (const MujocoError& e) {
    threw = true;
    std::printf("bad URDF: %s\n", e.what());
    ck_assert(std::string(e.what()).find('\n') == std::string::npos);
    ck_assert(std::string(e.what()).find("MuJoCo cannot compile it") != std::string::npos);
  } catch (const std::exception& e) {
    threw = true;  // the model's own check may refuse it first
    std::printf("bad URDF (model): %s\n", e.what());
  }
  ck_assert(threw);
  std::remove(path.c_str());
  // The scenario key.
  ck_assert_str_eq(parse_scenario("{plant: {engine: mujoco}}", "<t>").plant.engine.c_str(), "mujoco");
  ck_assert_str_eq(parse_scenario("{}", "<t>").plant.engine.c_str(), "ode");
  threw = false;
  try {
    parse_scenario("{plant: {engine: bullet}}", "<t>");
  } catch (const ConfigError& e) {
    threw = std::string(e.what()).find("plant.engine") != std::string::npos;
  }
  ck_assert(threw);
}
END_TEST

// robot.mjcf: the MJCF MuJoCo writes from the PUMA's URDF loads with the URDF's inertias (the mass matrix
// check passes) and simulates what the URDF does; one without the tool body, or with joints the chain
// does not have (the Panda's nine), is refused in one line.
START_TEST(mjcf_input) {
  const std::string dir = std::string(getenv("TMPDIR") ? getenv("TMPDIR") : "/tmp");
  const robot::Model pm = robot::Model::load(src("robot/puma560.urdf"));
  const std::string puma = dir + "/hdrac-puma560.xml";
  write_mjcf(pm, puma);
  std::ifstream in(puma);
  const std::string xml((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  ck_assert(xml.find("<mujoco") != std::string::npos);
  robot::Vec6 q;
  q << 0.3, -0.7, 0.9, 0.2, -0.4, 1.1;
  MujocoWorldN<6> w(pm, {kG, 0.001, 1e-9, puma}, q);
  const double e = w.mass_matrix_error(q);
  std::fprintf(stderr, "PUMA from its MJCF: mass matrix vs the model %.3g\n", e);
  ck_assert(e <= 1e-9);
  // The same held torques from the URDF and from the MJCF: the same states.
  PlantSetupN<6> s;
  s.engine = "mujoco";
  s.q0 = q;
  PlantSetupN<6> sx = s;
  sx.mjcf = puma;
  PlantN<6> a(pm, s), b(pm, sx);
  const robot::Vec6 tau = robot::inverse_dynamics(pm, q, robot::Vec6::Zero(), robot::Vec6::Zero(), kG) + robot::Vec6::Constant(1.0);
  double d = 0;
  for (int k = 0; k < 100; ++k) {
    ck_assert(a.step_period(tau, false) && b.step_period(tau, false));
    d = std::max({d, (a.q() - b.q()).cwiseAbs().maxCoeff(), (a.qd() - b.qd()).cwiseAbs().maxCoeff()});
  }
  std::fprintf(stderr, "URDF vs MJCF, 0.3 s of held torques: max state difference %.3g\n", d);
  ck_assert(d <= 1e-7);  // 3.3e-9 measured: the MJCF is a text copy of the compiled model
  // A payload on the MJCF (its tool a body of its own there, not fused into link 6): the same merge.
  MujocoWorldN<6> wp(pm, {kG, 0.001, 1e-9, puma, 1.0}, q);
  const double ep = wp.mass_matrix_error(q);
  std::fprintf(stderr, "PUMA from its MJCF with 1 kg: mass matrix vs the payload model %.3g\n", ep);
  ck_assert(ep <= 1e-9);
  // No tool body or site.
  bool threw = false;
  try {
    robot::Model other = pm;
    other.tool_link = "no_such_tool";
    MujocoWorldN<6> x(other, {kG, 0.001, 1e-9, puma}, q);
  } catch (const MujocoError& ex) {
    threw = std::string(ex.what()).find("no body or site named no_such_tool") != std::string::npos &&
            std::string(ex.what()).find('\n') == std::string::npos;
    std::fprintf(stderr, "%s\n", ex.what());
  }
  ck_assert(threw);
  // The Panda as MuJoCo alone writes it: nine joints for a chain of seven.
  char err[1000] = "";
  mjModel* raw = mj_loadXML(src("robot/panda.urdf").c_str(), nullptr, err, sizeof err);
  ck_assert_ptr_nonnull(raw);
  const std::string panda = dir + "/hdrac-panda9.xml";
  ck_assert(mj_saveLastXML(panda.c_str(), raw, err, sizeof err));
  mj_deleteModel(raw);
  robot::Model7 am = robot::Model7::load(src("robot/panda.urdf"));
  am.tool_link = am.links[6].name;  // the tool frame is fused into link 7 there
  threw = false;
  try {
    MujocoWorldN<7> x(am, {kG, 0.001, 1e-9, panda}, robot::VecOf<7>::Zero());
  } catch (const MujocoError& ex) {
    threw = std::string(ex.what()).find("9 degrees of freedom, the chain 7 joints") != std::string::npos;
    std::fprintf(stderr, "%s\n", ex.what());
  }
  ck_assert(threw);
  // A scenario names it; the ODE plant refuses it.
  const Scenario sc = parse_scenario("{robot: {urdf: robot/puma560.urdf, mjcf: " + puma + "}, plant: {engine: mujoco}}", "<t>");
  ck_assert_str_eq(sc.mjcf.c_str(), puma.c_str());
  ck_assert(to_json(sc).find("\"mjcf\": \"" + puma + "\"") != std::string::npos);
  threw = false;
  try {
    parse_scenario("{robot: {urdf: robot/puma560.urdf, mjcf: " + puma + "}}", "<t>");
  } catch (const ConfigError& ex) {
    threw = std::string(ex.what()).find("robot.mjcf needs plant.engine: mujoco") != std::string::npos;
  }
  ck_assert(threw);
  std::remove(puma.c_str());
  std::remove(panda.c_str());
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
  suite("mujoco_mass", mass_matrices_agree);
  suite("mujoco_urdf", urdfs_as_mujoco_reads_them);
  suite("mujoco_open_loop", open_loop_agreement, 240);
  suite("mujoco_payload", payload, 240);
  suite("mujoco_brake", brake_holds);
  suite("mujoco_bad_input", bad_input);
  suite("mujoco_mjcf", mjcf_input);
  return hdrac_check_main();
}
