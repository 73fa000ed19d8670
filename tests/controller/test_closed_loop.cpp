// The controller node closed on the ODE plant in one process, in lockstep, with each command held for several
// control periods, as a real-time plant holds it while the controller answers only every k-th state (a
// starved host).
#include <hdrac/config/config_io.hpp>
#include <hdrac/plant/plant.hpp>
#include <hdrac/runtime/joint_codec.hpp>

#include <cmath>
#include <cstdio>

#include "check_main.h"
#include "check_suite.hpp"
#include "controller_node.hpp"

using namespace hdrac;

namespace {

struct Run {
  double top = 0;       // the largest |qd| while held, rad/s
  double end_qd = 0;    // |qd| at the end
  double off = 0;       // the wrist centre's distance from where it rested, m
  bool finite = true;
};

// Example 2 at 1 kHz: 4 s answered every period (HDRAC comes to rest at the boundary), then `held` s with
// the holds of `pattern` (3, 4, or 34: alternating 3 and 4 periods).
Run run(bool measured, int pattern, double held) {
  Scenario sc = load_scenario(std::string(HDRAC_SOURCE_DIR_FOR_TESTS) + "/scenarios/example2.yaml",
                              {"controller.period=0.001", std::string("controller.sample_interval=") +
                                                              (measured ? "measured" : "period")});
  const robot::Model m = robot::Model::load(sc.robot_path);
  plant::Plant p(m, sc);
  controller::ControllerNode node(sc);
  hdrac::joint_state_t st;
  common::prepare(st, 6);
  hdrac::joint_torque_t cmd;
  common::prepare(cmd, 6);
  hdrac::controller_status_t status;
  common::prepare(status, 6);
  st.position.resize(6);
  st.velocity.resize(6);
  st.torque_applied.assign(6, 0.0);
  const auto answer = [&]() {
    st.utime = p.utime();
    st.seq = p.utime() / 1000;  // one a period, as the real-time plant counts the periods it integrates
    for (int i = 0; i < 6; ++i) {
      st.position[size_t(i)] = p.q()[i];
      st.velocity[size_t(i)] = p.qd()[i];
    }
    node.tick(st, cmd, status);
  };
  const auto hold = [&](int k) {
    const plant::Plant::Vec tau = Eigen::Map<const plant::Plant::Vec>(cmd.torque.data());
    for (int i = 0; i < k; ++i)
      if (!p.step_period(tau, false)) return false;
    return true;
  };
  Run r;
  for (int i = 0; i < 4000; ++i) {
    answer();
    ck_assert(hold(1));
  }
  const Eigen::Vector3d rest(status.wrist_center[0], status.wrist_center[1], status.wrist_center[2]);
  for (int i = 0; i < int(held / 0.0035); ++i) {
    answer();
    if (!hold(pattern == 34 ? 3 + (i & 1) : pattern) || !p.qd().allFinite()) {
      r.finite = false;
      break;
    }
    r.top = std::max(r.top, p.qd().norm());
    if (r.top > 100) break;
  }
  answer();
  r.end_qd = p.qd().norm();
  r.off = (Eigen::Vector3d(status.wrist_center[0], status.wrist_center[1], status.wrist_center[2]) - rest).norm();
  return r;
}

}  // namespace

START_TEST(t_held_at_boundary) {
  // Held 3, 4, and 3 and 4 periods in turn, for 1 s: with controller.sample_interval measured (the default)
  // HDRAC stays at rest at the boundary (|qd| < 0.1 rad/s, within 1 mm; measured 0.011-0.013 rad/s and
  // 0.24-0.27 mm, as it still creeps to the nearest point); with the fixed period its
  // deadbeat rho_r = 1/dt reverses the degenerate velocity k - 1 times over and the arm leaves the point
  // (|qd| beyond 10 rad/s; measured 115-217 rad/s).
  for (int pattern : {3, 4, 34}) {
    const Run good = run(true, pattern, 1.0), bad = run(false, pattern, 1.0);
    std::printf("holds %d: measured max |qd| %.3g rad/s, end %.3g, moved %.3g mm; period max |qd| %.3g%s\n", pattern,
                good.top, good.end_qd, good.off * 1e3, bad.top, bad.finite ? "" : " (not finite)");
    ck_assert_msg(good.finite && good.top < 0.1 && good.off < 1e-3, "holds %d: max |qd| %g, moved %g m", pattern,
                  good.top, good.off);
    ck_assert_msg(!bad.finite || bad.top > 10.0, "holds %d at the fixed period: max |qd| %g", pattern, bad.top);
  }
}
END_TEST

int main() {
  make_suite("held_command", {t_held_at_boundary});
  return hdrac_check_main();
}
