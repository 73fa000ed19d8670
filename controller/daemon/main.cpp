// hdrac-controller: the fixed-rate controller daemon. Lockstep (default): answers each HDRAC_STATE as it
// arrives. Real-time: its own loop on absolute deadlines at 1/controller.period, using the newest state, its
// phase locked to the states' arrival (controller.phase_lag after it).
// Publishes HDRAC_COMMAND and HDRAC_STATUS per tick, HDRAC_CONFIG at start, on every change and once a
// second. Watchdog: no fresh state for watchdog_periods periods -> FAULT_STALE_STATE, no commands (the plant
// brakes); a fresh state resumes control, whose torque is a function of that state alone (no jump beyond
// what the state itself implies).
// --replay: plant-less live replay. The configuration comes from the controller's HDRAC_CONFIG on the bus
// (as lcm-logplayer plays it from a log) instead of a file, and is rebuilt whenever its text changes; the
// daemon answers the played states on HDRAC_COMMAND and publishes no HDRAC_CONFIG of its own.
#include <cmath>
#include <cstdio>
#include <cstring>
#include <exception>

#include <hdrac/config_t.hpp>
#include <hdrac/controller_timing_t.hpp>

#include <algorithm>
#include <memory>

#include "controller_node.hpp"
#include "hdrac/common/bus.hpp"
#include "hdrac/common/cli.hpp"
#include "hdrac/common/clock.hpp"
#include "hdrac/common/joint_codec.hpp"
#include "hdrac/common/rate_loop.hpp"
#include "hdrac/common/realtime.hpp"
#include "hdrac/common/shutdown.hpp"

using namespace hdrac;
using namespace hdrac::common;
using hdrac::controller::ControllerNode;
using hdrac::controller::Reject;

namespace {

const char* kProgram = "hdrac-controller";

struct Daemon {
  Bus& bus;
  std::unique_ptr<ControllerNode>& node_ptr;
  ControllerNode* nodep;
  bool replay;
  const std::string ch_state, ch_target, ch_command, ch_status, ch_config, ch_timing;
  MessageQueue state_q{64, 4096}, target_q{32, 1024}, config_q{8, 65536};
  std::string replay_text;
  int64_t replay_waiting = 0;  // states that came before any configuration (replay mode)
  hdrac::joint_state_t state, newest;
  hdrac::joint_torque_t cmd;
  hdrac::controller_status_t status;
  hdrac::cartesian_target_t target;
  hdrac::config_t config;
  hdrac::controller_timing_t timing;
  bool lockstep = true;
  int64_t lateness_ns = 0;
  int64_t overruns = 0;
  int64_t undecodable = 0;
  int64_t last_config_utime = 0;
  int64_t last_config_mono = 0;
  int64_t last_fresh_mono = 0;  // receive time of the last state used
  int64_t last_used_seq = -1;
  int64_t last_used_utime = 0;  // utime of the last state used
  int64_t period_ns = 3'000'000;
  int64_t non_finite_commands = 0;  // commands not sent because a torque was not finite
  int64_t resync_until = 0;         // real time: states are discarded until then (after a stall)
  bool have_newest = false;
  bool stale = false;

  ControllerNode& node() { return *nodep; }

  Daemon(Bus& b, std::unique_ptr<ControllerNode>& n, bool replay_mode)
      : bus(b), node_ptr(n), nodep(n.get()), replay(replay_mode), ch_state(b.channel("HDRAC_STATE")), ch_target(b.channel("HDRAC_TARGET")),
        ch_command(b.channel("HDRAC_COMMAND")), ch_status(b.channel("HDRAC_STATUS")),
        ch_config(b.channel("HDRAC_CONFIG")), ch_timing(b.channel("HDRAC_TIMING")) {
    prepare(state, robot::kDof);
    prepare(newest, robot::kDof);
    prepare(cmd, robot::kDof);
    prepare(status, robot::kDof);
    if (nodep) label_status();
    config.source = "controller";
    bus.subscribe("HDRAC_STATE", state_q);
    bus.subscribe("HDRAC_TARGET", target_q);
    if (replay) bus.subscribe("HDRAC_CONFIG", config_q);
  }

  void label_status() {
    const ControllerConfig& c = node().scenario().controller;
    status.scheme = to_string(c.scheme);
    status.variant = to_string(c.variant);
    status.damping = to_string(c.damping);
    status.task = to_string(c.task);
    status.limits = to_string(c.limits);
  }

  // Replay mode: a changed controller configuration from the bus rebuilds the node (outside any tick).
  void drain_configs() {
    Received rx;
    while (config_q.pop(rx)) {
      if (config.decode(rx.data, 0, rx.size) != rx.size) {
        ++undecodable;
        continue;
      }
      if (config.source != "controller" || config.text == replay_text) continue;
      try {
        node_ptr = std::make_unique<ControllerNode>(parse_scenario(config.text, "HDRAC_CONFIG"));
        nodep = node_ptr.get();
        replay_text = config.text;
        label_status();
      } catch (const std::exception& e) {
        std::fprintf(stderr, "%s: warning: a played configuration does not load: %s\n", kProgram, e.what());
      }
    }
  }

  // Free entries in the receive queues: the most packets one handle_until() may dispatch without a drop.
  int free_slots() const {
    int f = std::min(state_q.depth() - state_q.pending(), target_q.depth() - target_q.pending());
    if (replay) f = std::min(f, config_q.depth() - config_q.pending());
    return f;  // callers serve only while it is > 0 (it is the full depth right after a drain)
  }

  int64_t rejected() { return node().rejected() + undecodable + state_q.dropped_oversize() + target_q.dropped_oversize(); }

  void publish_config(int64_t utime) {
    if (replay || !nodep) return;
    config.utime = utime;
    config.source = "controller";
    config.text = node().config_json();  // outside the tick: once a second or on a change
    bus.publish(ch_config, config);
    last_config_utime = utime;
    last_config_mono = mono_ns();
  }

  void drain_targets() {
    Received rx;
    while (target_q.pop(rx)) {
      if (target.decode(rx.data, 0, rx.size) != rx.size) {
        ++undecodable;
        continue;
      }
      if (nodep) node().accept_target(target);
    }
  }

  // Decodes one state packet; true when it is valid and newer than or as new as the last one used.
  bool decode_state(const Received& rx, hdrac::joint_state_t& out) {
    if (!nodep) {
      ++replay_waiting;
      return false;
    }
    switch (decode_joint_state(rx, robot::kDof, out)) {
      case DecodeResult::Ok: break;
      case DecodeResult::WrongNumJoints: node().count_rejected(Reject::WrongNumJoints); return false;
      default: ++undecodable; return false;
    }
    if (node().check_state(out) != Reject::None) return false;
    // A state from far ahead of the last one used is not believed: its seq may exceed the last by the
    // periods that passed plus kSeqSlack, its utime the last by the time that passed (one period per seq
    // step, since simulation time in lockstep runs faster than the wall) plus kFutureSlackUs. Otherwise one
    // such packet would make every genuine state look old (and, in lockstep, stop the config republishing).
    if (last_used_seq >= 0) {
      constexpr double kSeqSlack = 1000, kFutureSlackUs = 10e6;
      const double elapsed_ns = double(mono_ns() - last_fresh_mono);
      const double steps = out.seq > last_used_seq ? double(out.seq) - double(last_used_seq) : 1.0;
      if (double(out.seq) > double(last_used_seq) + elapsed_ns / double(period_ns) + kSeqSlack) {
        node().count_rejected(Reject::OutOfOrder);
        return false;
      }
      if (double(out.utime) > double(last_used_utime) + steps * double(period_ns) * 1e-3 + elapsed_ns * 1e-3 + kFutureSlackUs) {
        node().count_rejected(Reject::FutureUtime);
        return false;
      }
    }
    return true;
  }

  void answer(const hdrac::joint_state_t& st, int64_t recv_mono) {
    const int64_t t0 = mono_ns();
    node().tick(st, cmd, status);
    const int64_t t1 = mono_ns();
    if (node().take_config_changed()) publish_config(st.utime);
    // The last check before sending (as libfranka's checkFinite): a non-finite torque is never sent; the
    // status says why, and the plant, without a command, holds (lockstep) or brakes (real time).
    bool finite = true;
    for (int i = 0; i < robot::kDof; ++i) finite = finite && std::isfinite(cmd.torque[size_t(i)]);
    if (finite) {
      bus.publish(ch_command, cmd);
    } else {
      ++non_finite_commands;
      status.faults |= hdrac::controller_status_t::FAULT_CORE_ERROR;
    }
    // lockstep keeps wall-clock figures off HDRAC_STATUS (they go to HDRAC_TIMING) so that it replays
    // byte for byte
    status.compute_ns = lockstep ? 0 : t1 - t0;
    status.overruns = overruns;
    status.rejected = rejected();
    bus.publish(ch_status, status);
    timing.utime = st.utime;
    timing.state_seq = st.seq;
    timing.compute_ns = t1 - t0;
    timing.lateness_ns = lateness_ns;
    timing.latency_ns = mono_ns() - recv_mono;
    timing.overruns = overruns;
    bus.publish(ch_timing, timing);
    last_fresh_mono = recv_mono;
    last_used_seq = st.seq;
    last_used_utime = st.utime;
    stale = false;
  }

  // Watchdog: a status with FAULT_STALE_STATE, no command.
  void report_stale() {
    stale = true;
    status.faults |= hdrac::controller_status_t::FAULT_STALE_STATE;
    status.overruns = overruns;
    status.rejected = rejected();
    status.compute_ns = 0;
    bus.publish(ch_status, status);
    status.faults &= ~hdrac::controller_status_t::FAULT_STALE_STATE;
  }

  int run_lockstep(double period) {
    lockstep = true;
    period_ns = int64_t(period * 1e9 + 0.5);
    const int64_t watchdog_ns = int64_t((nodep ? node().scenario().controller.watchdog_periods : 3) * period * 1e9);
    // In lockstep the plant waits for us, so silence means it is gone; wall time stands in for its clock,
    // with at least 100 ms so that a slow plant is not taken for a dead one.
    const int64_t silence_ns = std::max<int64_t>(watchdog_ns, 100'000'000);
    last_fresh_mono = mono_ns();
    while (!stop_requested()) {
      const int64_t now = mono_ns();
      const int64_t wake = last_fresh_mono + silence_ns * (stale ? 2 : 1);
      bus.handle_until(std::max(wake, now + 1'000'000), free_slots());
      if (stop_requested()) break;
      if (replay) drain_configs();
      drain_targets();
      Received rx;
      while (state_q.pop(rx)) {
        if (!decode_state(rx, state)) continue;
        answer(state, rx.recv_mono_ns);
        if (state.utime - last_config_utime >= 1'000'000) publish_config(state.utime);
      }
      if (last_used_seq >= 0 && mono_ns() - last_fresh_mono > silence_ns) {
        report_stale();
        last_fresh_mono = mono_ns() - silence_ns;  // report again after another silence_ns
      }
    }
    return 0;
  }

  int run_realtime(double period) {
    lockstep = false;
    period_ns = int64_t(period * 1e9 + 0.5);
    const int64_t watchdog_ns = node().scenario().controller.watchdog_periods * period_ns;
    RateLoop loop(period_ns);
    // The loop's phase follows the plant's clock: when the state lands near the tick, arrival jitter puts
    // two states into one period now and then (the older goes unanswered: 0.2-19 % with free-running
    // loops, by their start phase), and a state that waits most of a period for its tick makes the command
    // miss the plant's next step.
    const PhaseLock lock(period_ns, int64_t(node().scenario().controller.phase_lag * 1e9));
    loop.start();
    last_fresh_mono = mono_ns();
    while (!stop_requested()) {
      // Copy packets in until shortly before the deadline: handle_until returns after the first batch, and
      // a loop that then slept to the deadline left LCM's own subscription queue (64) to overflow, silently,
      // under a burst (seen with the fault injector: 15 % of the hostile states never counted, the watchdog
      // firing). Batches never exceed the free entries of our queues, so nothing is dropped on the way in;
      // what does not fit waits in LCM's queue (4096) for the tick. The last 100 us are slept (see
      // serve_until_ns); the phase lock puts the state's arrival before them, and what arrives in them is
      // taken below.
      while (mono_ns() < loop.serve_until_ns() && !stop_requested() && free_slots() > 0)
        bus.handle_until(loop.serve_until_ns(), free_slots());
      const RateLoop::Tick t = loop.wait();
      if (stop_requested() || t.interrupted) continue;
      overruns = loop.overruns();
      lateness_ns = t.lateness_ns;
      Received rx;
      int64_t newest_mono = 0;
      // After a stall of the loop itself (SIGSTOP, a long preemption) longer than the watchdog, the kernel
      // and LCM hold a backlog of states long gone, delivered over the next ticks (LCM stamps them when it
      // reads them, so their age is not visible); answering them made a burst of commands for old states.
      // Discard every state for one watchdog interval, then resume on the newest.
      if (t.missed >= node().scenario().controller.watchdog_periods) resync_until = mono_ns() + watchdog_ns;
      const bool resyncing = mono_ns() < resync_until;
      // Take everything waiting (our queues, then LCM's backlog, a queue's worth at a time).
      for (int round = 0; round < 64; ++round) {
        drain_targets();
        while (state_q.pop(rx)) {
          if (resyncing) {  // still validated, so every bad one is counted; a good one is history
            decode_state(rx, state);
            continue;
          }
          if (!decode_state(rx, state) || state.seq == last_used_seq) continue;
          // Several states in one period: each must also be newer than the newest so far (seq 0: a restart).
          if (have_newest && state.seq <= newest.seq && state.seq != 0) {
            node().count_rejected(state.seq == newest.seq ? Reject::Duplicate : Reject::OutOfOrder);
            continue;
          }
          std::swap(state, newest);
          have_newest = true;
          newest_mono = rx.recv_mono_ns;
        }
        if (bus.handle_pending(free_slots()) == 0) break;
      }
      if (have_newest) {
        have_newest = false;
        answer(newest, newest_mono);
        if (!resyncing) loop.shift(lock.correction(t.deadline_ns, newest_mono));
      } else if (last_used_seq >= 0 && mono_ns() - last_fresh_mono > watchdog_ns) {
        report_stale();
      }
      if (mono_ns() - last_config_mono >= kNsPerSec) publish_config(last_used_seq >= 0 ? newest.utime : wall_utime());
    }
    return 0;
  }
};

}  // namespace

int main(int argc, char** argv) {
  install_stop_handlers();
  CommonOptions opt;
  std::string err;
  std::vector<CliOption> extra = {
      {"--replay", "", "plant-less live replay: take the configuration from HDRAC_CONFIG on the bus (as\n"
                       "                          lcm-logplayer plays it) and answer the played states; publish no HDRAC_CONFIG", "", false}};
  if (!parse_cli(argc, argv, opt, err, &extra)) exit_usage_error(kProgram, err);
  const bool replay = extra[0].given;
  if (replay && opt.mode == Mode::Realtime) exit_usage_error(kProgram, "--replay answers each played state: it excludes --realtime");
  if (opt.help) {
    std::fputs(usage(kProgram,
                     "The HDRAC controller daemon: answers HDRAC_STATE with HDRAC_COMMAND (computed torque of the\n"
                     "configured resolved-acceleration law) and HDRAC_STATUS; publishes HDRAC_CONFIG. Lockstep\n"
                     "(default) answers each state as it comes; --realtime runs its own fixed-rate loop at\n"
                     "1/controller.period on absolute deadlines and uses the newest state.",
                     &extra)
                   .c_str(),
               stdout);
    return 0;
  }
  std::unique_ptr<ControllerNode> node;
  if (!replay) try {
    Scenario s = opt.config_file.empty() ? parse_scenario("", "(defaults)", opt.sets)
                                         : load_scenario(opt.config_file, opt.sets);
    node = std::make_unique<ControllerNode>(std::move(s));
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: error: %s\n", kProgram, e.what());
    return 2;
  }
  try {
    // before the bus: LCM's receive thread inherits the scheduling policy of the thread that creates it
    if (opt.mode == Mode::Realtime) setup_realtime(kProgram);
    Bus bus(opt.lcm_url, opt.channel_prefix);
    Daemon d(bus, node, replay);
    d.publish_config(opt.mode == Mode::Realtime ? wall_utime() : 0);
    const double period = node ? node->scenario().controller.period : 0.003;
    return opt.mode == Mode::Realtime ? d.run_realtime(period) : d.run_lockstep(period);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: error: %s\n", kProgram, e.what());
    return 1;
  }
}
