// Experiment (--loop-experiment), reported as jitter.loop_experiment: a replica of hdrac-controller's
// real-time loop inside the bench (the same Bus, RateLoop, ControllerNode tick and three publishes, SCHED_FIFO
// and mlockall set up before the bus as the daemon now does), driven by the real hdrac-plant --realtime, run
// in two ways, alternating, several times each (so that both see the same spread of phases against the
// plant's loop):
//   serve_to_deadline   serve LCM until the deadline, then RateLoop::wait() (the daemon since 9e3896e);
//   serve_to_margin     serve LCM until 100 us before the deadline, then RateLoop::wait() sleeps on the
//                       absolute deadline (clock_nanosleep), then handle_pending() (a suggested change);
//   serve_to_deadline_slack_1ns  as the daemon, with the thread's timer slack at 1 ns (prctl
//                       PR_SET_TIMERSLACK; the default is 50 us and applies to ppoll's timeout).
// Wake-up lateness as RateLoop reports it.
#include <sched.h>
#include <sys/prctl.h>
#include <sys/mman.h>

#include <cmath>
#include <sstream>
#include <stdexcept>

#include <hdrac/common/bus.hpp>
#include <hdrac/common/clock.hpp>
#include <hdrac/common/config_io.hpp>
#include <hdrac/common/joint_codec.hpp>
#include <hdrac/common/rate_loop.hpp>
#include <hdrac/common/realtime.hpp>
#include <hdrac/controller_timing_t.hpp>

#include "bench.hpp"
#include "controller_node.hpp"
#include "proc.hpp"
#include "state_gate.hpp"
#include "stats.hpp"

namespace hdrac::bench {

namespace {
using common::mono_ns;

// One run of the replica loop for `seconds`; appends each tick's lateness (ns).
void replica(const Options& o, const Scenario& sc, double period, int64_t margin_ns, double seconds,
             std::vector<int64_t>& lateness, int64_t& overruns, int64_t& answered) {
  common::Bus bus(o.lcm_url, "");
  common::MessageQueue state_q(64, 4096);
  bus.subscribe("HDRAC_STATE", state_q);
  controller::ControllerNode node(sc);
  joint_torque_t cmd;
  controller_status_t status;
  controller_timing_t timing;
  common::prepare(cmd, 6);
  const std::string ch_cmd = "HDRAC_COMMAND", ch_status = "HDRAC_STATUS", ch_timing = "HDRAC_TIMING";
  const int64_t period_ns = int64_t(period * 1e9 + 0.5);
  common::RateLoop loop(period_ns);
  controller::GateConfig gc;
  gc.period_ns = period_ns;
  gc.lockstep = false;
  controller::StateGate gate(gc);
  loop.start();
  const int64_t end = mono_ns() + int64_t(seconds * 1e9);
  while (mono_ns() < end) {
    const int64_t serve_to = loop.deadline_ns() - margin_ns;
    while (mono_ns() < serve_to && state_q.pending() < state_q.depth())
      bus.handle_until(serve_to, state_q.depth() - state_q.pending());
    const common::RateLoop::Tick t = loop.wait();
    if (t.interrupted) continue;
    lateness.push_back(t.lateness_ns);
    bus.handle_pending(state_q.depth() - state_q.pending());
    common::Received rx;
    gate.begin_period(mono_ns(), t.missed);
    while (state_q.pop(rx)) gate.admit_state(rx, mono_ns());
    int64_t newest_mono = 0;
    const joint_state_t* st = gate.take(&newest_mono);
    if (!st) continue;
    const joint_state_t& newest = *st;
    const int64_t t0 = mono_ns();
    node.tick(newest, cmd, status);
    const int64_t t1 = mono_ns();
    bus.publish(ch_cmd, cmd);
    bus.publish(ch_status, status);
    timing.utime = newest.utime;
    timing.state_seq = newest.seq;
    timing.compute_ns = t1 - t0;
    timing.lateness_ns = t.lateness_ns;
    timing.latency_ns = mono_ns() - newest_mono;
    timing.overruns = loop.overruns();
    bus.publish(ch_timing, timing);
    ++answered;
  }
  overruns += loop.overruns();
}

}  // namespace

void loop_experiment(const Options& o, Json& j) {
  j.begin_object("loop_experiment");
  const int depth = j.depth();
  Child plant;
  try {
    j.kv("what", "a replica of the daemon's real-time loop in the bench, against hdrac-plant --realtime: serving LCM to the deadline (as the daemon did before its phase lock) vs to 100 us before it (as it does now), then clock_nanosleep to the deadline; alternating runs");
    const std::string scenario = o.source_dir + "/" + o.scenario;
    const int reps = o.quick ? 1 : 3;
    const double seconds = o.quick ? 0.5 : 3.0;
    // Real time for the replica's thread, before any Bus (LCM's receive thread inherits it).
    const common::RealtimeResult rt = common::setup_realtime("hdrac-bench", o.rt_priority);
    j.kv("fifo", rt.fifo).kv("mlockall", rt.locked);
    j.begin_array("rates");
    for (const int hz : {1000, 4000}) {
      const double period = 1.0 / hz;
      std::ostringstream ps;
      ps.precision(17);
      ps << "controller.period=" << period;
      const Scenario sc = load_scenario(scenario, {ps.str()});
      plant = spawn("hdrac-plant",
                    {o.bin_dir + "/hdrac-plant", "--realtime", "--config", scenario, "--set", ps.str(), "--lcm-url",
                     o.lcm_url},
                    o.work_dir + "/plant-loop-experiment.log");
      sleep_s(0.5);
      constexpr int kVariants = 3;
      std::vector<int64_t> late[kVariants];
      int64_t overruns[kVariants] = {0, 0, 0}, answered[kVariants] = {0, 0, 0};
      const long default_slack = prctl(PR_GET_TIMERSLACK, 0, 0, 0, 0);
      for (int r = 0; r < reps; ++r)
        for (int v = 0; v < kVariants; ++v) {
          if (poll_exit(plant)) throw std::runtime_error("hdrac-plant --realtime died: " + log_tail(plant));
          prctl(PR_SET_TIMERSLACK, v == 2 ? 1UL : 0UL, 0, 0, 0);  // 0: back to the default
          replica(o, sc, period, v == 1 ? 100000 : 0, seconds, late[v], overruns[v], answered[v]);
        }
      prctl(PR_SET_TIMERSLACK, 0UL, 0, 0, 0);
      stop(plant);
      j.begin_object().kv("rate_hz", hz).kv("default_timer_slack_ns", int64_t(default_slack));
      const char* names[kVariants] = {"serve_to_deadline", "serve_to_margin_100us", "serve_to_deadline_slack_1ns"};
      Summary s[kVariants];
      for (int v = 0; v < kVariants; ++v) {
        s[v] = summarize(late[v]);
        j.begin_object(names[v]);
        write_us(j, "lateness", s[v]);
        j.kv("overruns", overruns[v]).kv("ticks_answered", answered[v]);
        j.end_object();
      }
      write_ratios(j, "ratio_margin_over_deadline", s[1], s[0]);
      write_ratios(j, "ratio_slack_1ns_over_deadline", s[2], s[0]);
      j.end_object();
    }
    j.end_array();
    j.kv("ok", true);
  } catch (const std::exception& e) {
    if (plant.pid > 0) stop(plant);
    j.close_to(depth);
    j.kv("ok", false).kv("error", e.what());
  }
  // Back to normal scheduling for whatever follows.
  sched_param sp{};
  sched_setscheduler(0, SCHED_OTHER, &sp);
  munlockall();
  j.end_object();
}

}  // namespace hdrac::bench
