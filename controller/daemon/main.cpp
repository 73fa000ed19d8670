// hdrac-controller: the fixed-rate controller daemon. Lockstep (default): answers each HDRAC_STATE as it
// arrives. Real-time: its own loop on absolute deadlines at 1/controller.period, using the newest state, its
// phase locked to the states' arrival (controller.phase_lag after it).
// Publishes HDRAC_COMMAND and HDRAC_STATUS per tick, HDRAC_CONFIG at start, on every change and once a
// second. Which input is used, and the watchdog, are the StateGate's (state_gate.hpp): no fresh state for
// watchdog_periods periods -> FAULT_STALE_STATE, no commands (the plant brakes); a fresh state resumes
// control, whose torque is a function of that state alone (no jump beyond what the state itself implies).
// --replay: plant-less live replay. The configuration comes from the controller's HDRAC_CONFIG on the bus
// (as lcm-logplayer plays it from a log) instead of a file, and is rebuilt whenever its text changes; the
// daemon answers the played states on HDRAC_COMMAND and publishes no HDRAC_CONFIG of its own.
#include <cmath>
#include <cstdio>
#include <cstring>
#include <exception>

#include <hdrac/channels.hpp>
#include <hdrac/config/config_schema.hpp>
#include <hdrac/config_t.hpp>
#include <hdrac/controller_timing_t.hpp>

#include <algorithm>
#include <memory>

#include "controller_node.hpp"
#include "state_gate.hpp"
#include "hdrac/runtime/bus.hpp"
#include "hdrac/runtime/cli.hpp"
#include "hdrac/runtime/clock.hpp"
#include "hdrac/runtime/joint_codec.hpp"
#include "hdrac/runtime/rate_loop.hpp"
#include "hdrac/runtime/realtime.hpp"
#include "hdrac/runtime/shutdown.hpp"

using namespace hdrac;
using namespace hdrac::common;
using hdrac::controller::ControllerNode;
using hdrac::controller::StateGate;
using hdrac::controller::Verdict;

namespace {

const char* kProgram = "hdrac-controller";

struct Daemon {
  Bus& bus;
  std::unique_ptr<ControllerNode>& node_ptr;
  ControllerNode* nodep;
  bool replay;
  const std::string ch_state, ch_target, ch_command, ch_status, ch_config, ch_timing;
  MessageQueue state_q{64, 4096}, target_q{32, 1024}, trajectory_q{8, 4096}, config_q{8, 65536};
  std::string replay_text;
  int64_t replay_waiting = 0;  // states that came before any configuration (replay mode)
  controller::GateConfig gate_config;
  StateGate gate;
  hdrac::joint_torque_t cmd;
  hdrac::controller_status_t status;
  hdrac::cartesian_target_t target;
  hdrac::trajectory_t trajectory;
  std::string trajectory_why;
  hdrac::config_t config;
  hdrac::controller_timing_t timing;
  int64_t lateness_ns = 0;
  int64_t overruns = 0;
  int64_t last_config_utime = 0;
  int64_t last_config_mono = 0;
  int64_t commands_withheld = 0;  // commands not sent because a torque was not finite

  ControllerNode& node() { return *nodep; }

  Daemon(Bus& b, std::unique_ptr<ControllerNode>& n, bool replay_mode, const controller::GateConfig& g)
      : bus(b), node_ptr(n), nodep(n.get()), replay(replay_mode), ch_state(b.channel(channels::kState)), ch_target(b.channel(channels::kTarget)),
        ch_command(b.channel(channels::kCommand)), ch_status(b.channel(channels::kStatus)),
        ch_config(b.channel(channels::kConfig)), ch_timing(b.channel(channels::kTiming)), gate_config(g), gate(g) {
    prepare(cmd, g.num_joints);
    prepare(status, g.num_joints);
    if (nodep) label_status();
    config.source = "controller";
    bus.subscribe(channels::kState, state_q);
    bus.subscribe(channels::kTarget, target_q);
    bus.subscribe(channels::kTrajectory, trajectory_q);
    if (replay) bus.subscribe(channels::kConfig, config_q);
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
      if (gate.admit_config(rx, config) != Verdict::Use) continue;
      if (config.source != "controller" || config.text == replay_text) continue;
      try {
        node_ptr = std::make_unique<ControllerNode>(parse_scenario(config.text, channels::kConfig));
        nodep = node_ptr.get();
        replay_text = config.text;
        if (nodep->num_joints() != gate_config.num_joints) {  // another robot: states and messages resized
          gate_config.num_joints = nodep->num_joints();
          gate = StateGate(gate_config);
          prepare(cmd, gate_config.num_joints);
          prepare(status, gate_config.num_joints);
        }
        label_status();
      } catch (const std::exception& e) {
        std::fprintf(stderr, "%s: warning: a played configuration does not load: %s\n", kProgram, e.what());
      }
    }
  }

  // Free entries in the receive queues: the most packets one handle_until() may dispatch without a drop.
  int free_slots() const {
    int f = std::min({state_q.depth() - state_q.pending(), target_q.depth() - target_q.pending(),
                      trajectory_q.depth() - trajectory_q.pending()});
    if (replay) f = std::min(f, config_q.depth() - config_q.pending());
    return f;  // callers serve only while it is > 0 (it is the full depth right after a drain)
  }

  // The counters of HDRAC_STATUS: the gate's, and what the queues dropped before it.
  void fill_counters() {
    const controller::GateCounters& c = gate.counters();
    status.overruns = overruns;
    status.states_received = c.states;
    status.states_used = c.used;
    status.targets_received = c.targets;
    status.targets_used = c.targets_used;
    status.trajectories_received = c.trajectories;
    status.trajectories_used = c.trajectories_used;
    status.rejected_undecodable = c.undecodable;
    status.rejected_num_joints = c.num_joints;
    status.rejected_non_finite = c.non_finite;
    status.rejected_out_of_range = c.out_of_range;
    status.rejected_quaternion = c.bad_quaternion;
    status.rejected_seq = c.bad_seq;
    status.rejected_duplicate = c.duplicate;
    status.rejected_utime = c.bad_utime;
    status.dropped_oversize = state_q.dropped_oversize() + target_q.dropped_oversize() +
                              trajectory_q.dropped_oversize() + config_q.dropped_oversize();
    status.dropped = status.dropped_oversize + state_q.dropped_full() + target_q.dropped_full() +
                     trajectory_q.dropped_full() + config_q.dropped_full();
    status.rejected = c.rejected() + status.dropped_oversize;
    status.superseded = c.superseded;
    status.repeats = c.repeats;
    status.discarded_resync = c.resyncing;
    status.stale_events = c.stale_events;
    status.commands_withheld = commands_withheld;
    status.publish_errors = bus.publish_errors();
  }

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
    while (target_q.pop(rx))
      if (gate.admit_target(rx, target) == Verdict::Use && nodep) node().set_target(target);
    // (a trajectory's block is parsed here, between ticks: an event, not part of the tick)
    while (trajectory_q.pop(rx))
      if (gate.admit_trajectory(rx, trajectory) == Verdict::Use && nodep) {
        const bool ok = node().set_trajectory(trajectory.text, trajectory_why);
        gate.trajectory_applied(ok);
        if (!ok) std::fprintf(stderr, "%s: HDRAC_TRAJECTORY rejected: %s\n", kProgram, trajectory_why.c_str());
      }
  }

  // One packet from HDRAC_STATE to the gate; true when admitted (then the gate's newest until take()).
  bool admit(const Received& rx) {
    if (!nodep) {
      ++replay_waiting;
      return false;
    }
    return gate.admit_state(rx, mono_ns()) == Verdict::Use;
  }

  void answer(const hdrac::joint_state_t& st, int64_t recv_mono) {
    const int64_t t0 = mono_ns();
    node().tick(st, cmd);
    const int64_t t1 = mono_ns();
    // The last check before sending (as libfranka's checkFinite): a non-finite torque is never sent; the
    // status says why, and the plant, without a command, holds (lockstep) or brakes (real time).
    bool finite = true;
    for (double t : cmd.torque) finite = finite && std::isfinite(t);
    // A changed configuration (the first state's captures, a new target) goes out before the command computed
    // under it, so that a replay applies it to that command; on every other tick the command is first.
    if (node().take_config_changed()) publish_config(st.utime);
    if (finite) bus.publish(ch_command, cmd);
    const int64_t t_sent = mono_ns();
    node().fill_status(status);
    if (!finite) {
      ++commands_withheld;
      status.faults |= hdrac::controller_status_t::FAULT_CORE_ERROR;
    }
    // lockstep keeps wall-clock figures off HDRAC_STATUS (they go to HDRAC_TIMING) so that it replays
    // byte for byte
    status.compute_ns = gate.config().lockstep ? 0 : t1 - t0;
    fill_counters();
    bus.publish(ch_status, status);
    timing.utime = st.utime;
    timing.state_seq = st.seq;
    timing.compute_ns = t1 - t0;
    timing.lateness_ns = lateness_ns;
    timing.latency_ns = t_sent - recv_mono;
    timing.overruns = overruns;
    bus.publish(ch_timing, timing);
  }

  // Watchdog: a status with FAULT_STALE_STATE, no command.
  void report_stale() {
    status.faults |= hdrac::controller_status_t::FAULT_STALE_STATE;
    fill_counters();
    status.compute_ns = 0;
    bus.publish(ch_status, status);
    status.faults &= ~hdrac::controller_status_t::FAULT_STALE_STATE;
  }

  // Lockstep: each admitted state is answered at once. In lockstep the plant waits for us, so silence means
  // it is gone: the gate's watchdog waits max(watchdog, 100 ms) of wall time for the plant's clock.
  int run_lockstep() {
    while (!stop_requested()) {
      const int64_t now = mono_ns();
      // one packet at a time: the state is answered as soon as it is in, without a second poll for more
      // (anything else waiting is served on the next turn, at once)
      bus.handle_until(std::max(gate.watchdog_deadline_ns(), now + 1'000'000), 1);
      if (stop_requested()) break;
      if (replay) drain_configs();
      drain_targets();
      Received rx;
      while (state_q.pop(rx)) {
        if (!admit(rx)) continue;
        int64_t recv = 0;
        const hdrac::joint_state_t& st = *gate.take(&recv);
        answer(st, recv);
        if (st.utime - last_config_utime >= 1'000'000) publish_config(st.utime);
      }
      if (gate.stale_due(mono_ns())) report_stale();
    }
    return 0;
  }

  int run_realtime() {
    const int64_t period_ns = gate.config().period_ns;
    RateLoop loop(period_ns);
    // The loop's phase follows the plant's clock: when the state lands near the tick, arrival jitter puts
    // two states into one period now and then (the older goes unanswered: 0.2-19 % with free-running
    // loops, by their start phase), and a state that waits most of a period for its tick makes the command
    // miss the plant's next step.
    const PhaseLock lock(period_ns, int64_t(node().scenario().controller.phase_lag * 1e9));
    loop.start();
    while (!stop_requested()) {
      // Copy packets in until shortly before the deadline: handle_until returns after the first batch, and a
      // loop that then slept to the deadline let a burst pile up unread (docs/reliability.md). Batches never
      // exceed the free entries of our queues, so nothing is dropped on the way in; what does not fit waits
      // in the socket's buffer for the tick. The last 100 us are slept (see
      // serve_until_ns); the phase lock puts the state's arrival before them, and what arrives in them is
      // taken below.
      while (mono_ns() < loop.serve_until_ns() && !stop_requested() && free_slots() > 0)
        bus.handle_until(loop.serve_until_ns(), free_slots());
      const RateLoop::Tick t = loop.wait();
      if (stop_requested() || t.interrupted) continue;
      overruns = loop.overruns();
      lateness_ns = t.lateness_ns;
      // After a stall of the loop itself (SIGSTOP, a long preemption) the socket holds a backlog of states
      // long gone (the queues stamp them when they are read, so their age is not visible): the gate
      // discards states for one watchdog interval, then resumes on the newest.
      gate.begin_period(mono_ns(), t.missed);
      // Take everything waiting (our queues, then the socket's backlog, a queue's worth at a time).
      Received rx;
      for (int round = 0; round < 64; ++round) {
        drain_targets();
        while (state_q.pop(rx)) admit(rx);
        if (bus.handle_pending(free_slots()) == 0) break;
      }
      int64_t recv = 0;
      if (const hdrac::joint_state_t* st = gate.take(&recv)) {
        answer(*st, recv);
        loop.shift(lock.correction(t.deadline_ns, recv));
      } else if (gate.stale_due(mono_ns())) {
        report_stale();
      }
      if (mono_ns() - last_config_mono >= kNsPerSec) publish_config(gate.has_used() ? gate.last_utime() : wall_utime());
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
  if (opt.print_schema) {
    std::fputs(schema_json().c_str(), stdout);
    return 0;
  }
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
    if (opt.mode != Mode::Realtime) apply_lockstep(s);
    node = std::make_unique<ControllerNode>(std::move(s));
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: error: %s\n", kProgram, e.what());
    return 2;
  }
  if (opt.print_config) {  // what HDRAC_CONFIG carries (--replay: the configuration comes from the bus)
    if (!node) exit_usage_error(kProgram, "--print-config: with --replay the configuration comes from the bus");
    std::printf("%s\n", node->config_json().c_str());
    return 0;
  }
  try {
    // before the bus: its buffers are locked with the rest
    if (opt.mode == Mode::Realtime) setup_realtime(kProgram);
    Bus bus(opt.lcm_url, opt.channel_prefix, opt.transport);
    controller::GateConfig g;
    g.num_joints = node ? node->num_joints() : robot::kDof;  // --replay: until a configuration names the robot
    g.lockstep = opt.mode != Mode::Realtime;
    if (node) {
      const ControllerConfig& c = node->scenario().controller;
      g.period_ns = int64_t(c.period * 1e9 + 0.5);
      g.watchdog_periods = c.watchdog_periods;
    }
    Daemon d(bus, node, replay, g);
    d.publish_config(g.lockstep ? 0 : wall_utime());
    // its own packets and other channels than its subscriptions no longer wake the loop (best effort)
    if (!replay) bus.filter_received();
    return g.lockstep ? d.run_lockstep() : d.run_realtime();
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: error: %s\n", kProgram, e.what());
    return 1;
  }
}
