// Section "lockstep": example 2 through the real daemons, started by tools/hdrac launch as every run is
// (hdrac-logger, hdrac-controller, hdrac-plant, lockstep, unpaced; both daemons under the counting allocator
// by way of HDRAC_CONTROLLER_BIN / HDRAC_PLANT_BIN), then from the recorded log:
//   - speed: simulated seconds per wall second, with where each period's wall time goes (the controller leg
//     state -> command and the plant leg command -> next state, as the logger saw them; the controller's own
//     compute_ns from HDRAC_TIMING; the physics of each period timed in the bench on the same scenario and
//     the logged commands), against two bounds: no LCM at all (compute + physics) and raw LCM (the raw
//     ping-pong p50 of section round_trip + compute + physics);
//   - replay: hdrac-replay --json on the log, against the ControllerNode tick alone on the same states;
//   - memory: peak RSS of each daemon (the launcher's wait4 of it, in its --summary-json) against a bare LCM
//     process, and the heap allocations of each daemon's loop thread between two snapshots (0.3 s and
//     duration - 0.2 s, SIGUSR1 to the launcher's children).
#include <lcm/eventlog.h>
#include <lcm/lcm.h>
#include <poll.h>
#include <sched.h>
#include <signal.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <stdexcept>

#include <hdrac/channels.hpp>
#include <hdrac/runtime/clock.hpp>
#include <hdrac/config/config_io.hpp>
#include <hdrac/runtime/joint_codec.hpp>
#include <hdrac/runtime/udpm_receiver.hpp>
#include <hdrac/config_t.hpp>
#include <hdrac/controller_timing_t.hpp>
#include <hdrac/joint_state_t.hpp>
#include <hdrac/joint_torque_t.hpp>
#include <hdrac/plant/plant.hpp>

#include <nlohmann/json.hpp>

#include "bench.hpp"
#include "controller_node.hpp"
#include "lcm_util.hpp"
#include "stats.hpp"

namespace hdrac::bench {

RoundTripReference g_rtt_reference;

namespace {

using common::mono_ns;

using nlohmann::json;

// A JSON text, or a discarded value (is_discarded()) when it is not JSON.
json parse_json(const std::string& text) { return json::parse(text, nullptr, false); }

// A number at j[k0][k1]..., NaN when any key is missing or the value is not a number.
double number_at(const json& j, std::initializer_list<const char*> keys) {
  const json* at = &j;
  for (const char* k : keys) {
    if (!at->is_object() || !at->contains(k)) return std::nan("");
    at = &(*at)[k];
  }
  return at->is_number() ? at->get<double>() : std::nan("");
}

// tools/hdrac launch with the bench's LCM URL and build tree; `daemon_env` replaces the daemons' command lines.
Child launch(const Options& o, const std::string& name, const std::vector<std::string>& flags,
             const std::vector<std::string>& daemon_env) {
  std::vector<std::string> argv = {o.source_dir + "/tools/hdrac", "launch", o.source_dir + "/" + o.scenario,
                                   "--lockstep", "--lcm-url", o.lcm_url, "--transport", o.transport, "-q"};
  argv.insert(argv.end(), flags.begin(), flags.end());
  std::vector<std::string> env = {"HDRAC_BUILD_DIR=" + o.bin_dir + "/.."};
  env.insert(env.end(), daemon_env.begin(), daemon_env.end());
  return spawn(name, argv, o.work_dir + "/" + name + ".log", env);
}


struct LogData {
  std::map<int64_t, int64_t> state_ts, cmd_ts;   // seq -> logger timestamp (us), first sighting
  std::vector<joint_state_t> states;               // in log order (first sighting of each seq)
  std::map<int64_t, robot::Vec6> commands;         // state_seq -> torque
  std::vector<int64_t> compute_ns, latency_ns;
  std::string controller_config;
  int64_t first_state_ts = -1, last_state_ts = -1, first_utime = -1, last_utime = -1;
  int64_t resends = 0;
};

LogData read_log(const std::string& path) {
  LogData d;
  lcm_eventlog_t* log = lcm_eventlog_create(path.c_str(), "r");
  if (!log) throw std::runtime_error("cannot read the log " + path);
  while (lcm_eventlog_event_t* ev = lcm_eventlog_read_next_event(log)) {
    const std::string ch(ev->channel, size_t(ev->channellen));
    common::Received rx;
    rx.data = static_cast<const uint8_t*>(ev->data);
    rx.size = ev->datalen;
    if (ch == channels::kState) {
      joint_state_t st;
      common::prepare(st, 6);
      if (common::decode_joint_state(rx, 6, st) == common::DecodeResult::Ok) {
        if (d.state_ts.count(st.seq)) {
          ++d.resends;
        } else {
          d.state_ts[st.seq] = ev->timestamp;
          d.states.push_back(st);
          if (d.first_state_ts < 0) {
            d.first_state_ts = ev->timestamp;
            d.first_utime = st.utime;
          }
          d.last_state_ts = ev->timestamp;
          d.last_utime = st.utime;
        }
      }
    } else if (ch == channels::kCommand) {
      joint_torque_t c;
      common::prepare(c, 6);
      if (common::decode_joint_torque(rx, 6, c) == common::DecodeResult::Ok && !d.cmd_ts.count(c.state_seq)) {
        d.cmd_ts[c.state_seq] = ev->timestamp;
        robot::Vec6 t;
        for (int i = 0; i < 6; ++i) t[i] = c.torque[size_t(i)];
        d.commands[c.state_seq] = t;
      }
    } else if (ch == channels::kTiming) {
      controller_timing_t t;
      if (t.decode(ev->data, 0, ev->datalen) == ev->datalen) {
        d.compute_ns.push_back(t.compute_ns);
        d.latency_ns.push_back(t.latency_ns);
      }
    } else if (ch == channels::kConfig && d.controller_config.empty()) {
      config_t c;
      if (c.decode(ev->data, 0, ev->datalen) == ev->datalen && c.source == "controller") d.controller_config = c.text;
    }
    lcm_eventlog_free_event(ev);
  }
  lcm_eventlog_destroy(log);
  return d;
}


// A watcher of the states on the bus that costs a run little: it reads the socket itself every few
// milliseconds and takes the kernel's receive timestamps, which do not depend on when it reads.
struct StateTimes {
  std::string channel = channels::kState;
  int64_t first_utime = -1, last_utime = -1, first_rx = -1, last_rx = -1, states = 0;
};

void on_timed_state(void* user, const common::LcmMessage& m) {
  auto* w = static_cast<StateTimes*>(user);
  if (m.size < 16 || w->channel.size() != size_t(m.channel_len) || w->channel.compare(0, w->channel.size(), m.channel) != 0)
    return;
  w->last_utime = get_i64_be(m.data + 8);
  w->last_rx = m.recv_utime;
  if (w->first_rx < 0) {
    w->first_rx = w->last_rx;
    w->first_utime = w->last_utime;
  }
  ++w->states;
}

// Waits up to wait_ms for the socket, then takes every state waiting.
void take_states(common::UdpmReceiver& rx, StateTimes& w, int wait_ms) {
  pollfd p{rx.fd(), POLLIN, 0};
  if (poll(&p, 1, wait_ms) > 0) rx.receive(1 << 20, on_timed_state, &w);
}

common::UdpmReceiver state_receiver(const Options& o) {
  common::UdpmEndpoint ep;
  std::string why;
  if (!common::parse_udpm_url(o.lcm_url, ep, why)) throw std::runtime_error(why);
  return common::UdpmReceiver(ep, 1 << 16, 64, 16 << 20);
}

// One unpaced lockstep run of the scenario for `duration` simulated seconds, with the logger (`log` not
// empty) or without: simulated s per wall s between the first and the last state. NaN on a failure (why).
double timed_run(const Options& o, const std::string& name, double duration, const std::string& log, std::string& why,
                 const std::vector<std::string>& extra = {}) {
  common::UdpmReceiver rx = state_receiver(o);
  StateTimes w;
  char dur[32];
  std::snprintf(dur, sizeof dur, "%g", duration);
  std::vector<std::string> flags = {"--lockstep-rate", "0", "--duration", dur, "--logger", log.empty() ? "none" : o.logger};
  if (!log.empty()) flags.insert(flags.end(), {"--log", log});
  flags.insert(flags.end(), extra.begin(), extra.end());
  Child run = launch(o, name, flags, {});
  const int64_t t_end = mono_ns() + int64_t((60.0 + 20 * duration) * 1e9);
  while (!poll_exit(run) && mono_ns() < t_end) {
    take_states(rx, w, 5);
    const timespec nap{0, 3'000'000};
    nanosleep(&nap, nullptr);
  }
  take_states(rx, w, 0);
  if (!run.exited) {
    stop(run);
    why = "tools/hdrac launch did not finish";
  } else if (!(WIFEXITED(run.status) && WEXITSTATUS(run.status) == 0)) {
    why = "tools/hdrac launch ended with " + how_ended(run) + ": " + log_tail(run);
  } else if (w.states > 1 && w.last_rx > w.first_rx) {
    return (double(w.last_utime - w.first_utime) / 1e6) / (double(w.last_rx - w.first_rx) / 1e6);
  } else {
    why = "no states received";
  }
  return std::nan("");
}

}  // namespace

void section_lockstep(const Options& o, Json& j) {
  j.begin_object("lockstep");
  const int depth = j.depth();
  Child run;
  try {
    const std::string scenario = o.source_dir + "/" + o.scenario;
    const Scenario sc = load_scenario(scenario);
    const double duration = sc.duration;
    const std::string log = o.work_dir + "/example2.lcmlog", summary_path = o.work_dir + "/launch-summary.json";
    const std::string shim = o.lib_dir + "/libhdrac_alloc_shim.so";
    const std::string ctl_alloc = o.work_dir + "/controller-lockstep-alloc.txt",
                      plant_alloc = o.work_dir + "/plant-lockstep-alloc.txt";
    auto with_shim = [&](const std::string& daemon, const std::string& out) {
      return "env LD_PRELOAD=" + shim + " HDRAC_ALLOC_SHIM_OUT=" + out + " HDRAC_ALLOC_SHIM_TRACE=" + o.work_dir + "/" +
             daemon + "-lockstep-alloc-trace.txt " + o.bin_dir + "/" + daemon;
    };

    common::UdpmReceiver rx = state_receiver(o);
    StateTimes w;
    const int64_t t_start = mono_ns();
    run = launch(o, "launch", {"--lockstep-rate", "0", "--logger", o.logger, "--log", log, "--summary-json", summary_path},
                 {"HDRAC_CONTROLLER_BIN=" + with_shim("hdrac-controller", ctl_alloc),
                  "HDRAC_PLANT_BIN=" + with_shim("hdrac-plant", plant_alloc)});
    // Snapshots of both daemons' allocation counters at 0.3 s and at duration - 0.2 s (simulated).
    const int64_t snap_us[2] = {300000, int64_t((duration - 0.2) * 1e6)};
    int64_t snap_at[2] = {-1, -1};
    int snaps = 0;
    const int64_t end = mono_ns() + int64_t((60.0 + 20 * duration) * 1e9);
    while (!poll_exit(run)) {
      if (mono_ns() > end) throw std::runtime_error("tools/hdrac launch did not finish example 2 in time");
      take_states(rx, w, 2);
      if (snaps < 2 && w.last_utime >= snap_us[snaps]) {
        const pid_t ctl = child_named(run.pid, "hdrac-controller"), plant = child_named(run.pid, "hdrac-plant");
        if (ctl <= 0 || plant <= 0) throw std::runtime_error("the launcher's daemons were not found for the snapshot");
        kill(ctl, SIGUSR1);
        kill(plant, SIGUSR1);
        snap_at[snaps++] = w.last_utime;
      }
    }
    const double run_wall = double(mono_ns() - t_start) / 1e9;
    if (!(WIFEXITED(run.status) && WEXITSTATUS(run.status) == 0))
      throw std::runtime_error("tools/hdrac launch ended with " + how_ended(run) + ": " + log_tail(run));
    const json summary = parse_json(read_file(summary_path));
    const json* rt = summary.is_object() && summary.contains("logger_stats") ? &summary["logger_stats"] : nullptr;
    const bool logger_fifo = rt && rt->is_object() && rt->contains("realtime") && (*rt)["realtime"].value("sched_fifo", false);

    const LogData d = read_log(log);
    if (d.states.size() < 2) throw std::runtime_error("the log holds fewer than 2 states");
    const double sim_s = double(d.last_utime - d.first_utime) / 1e6;
    const double wall_s = double(d.last_state_ts - d.first_state_ts) / 1e6;
    const double period = sc.controller.period;
    std::vector<int64_t> ctl_leg, plant_leg, whole;
    for (size_t i = 0; i + 1 < d.states.size(); ++i) {
      const int64_t s = d.states[i].seq;
      auto c = d.cmd_ts.find(s);
      auto n = d.state_ts.find(s + 1);
      if (c == d.cmd_ts.end() || n == d.state_ts.end()) continue;
      ctl_leg.push_back((c->second - d.state_ts.at(s)) * 1000);
      plant_leg.push_back((n->second - c->second) * 1000);
      whole.push_back((n->second - d.state_ts.at(s)) * 1000);
    }
    // The physics of each period, in the bench: the same scenario, the logged commands, in log order.
    std::vector<int64_t> physics;
    {
      const robot::Model m = robot::Model::load(sc.robot_path);
      plant::Plant p(m, sc);
      for (const joint_state_t& st : d.states) {
        auto c = d.commands.find(st.seq);
        if (c == d.commands.end()) continue;
        const int64_t t0 = mono_ns();
        p.step_period(c->second, false);
        physics.push_back(mono_ns() - t0);
      }
    }
    const Summary s_ctl = summarize(ctl_leg), s_plant = summarize(plant_leg), s_whole = summarize(whole),
                  s_comp = summarize(d.compute_ns), s_lat = summarize(d.latency_ns), s_phys = summarize(physics);

    j.begin_object("speed");
    j.kv("scenario", o.scenario).kv("periods", int64_t(d.states.size())).kv("resends", d.resends);
    // The speed: rounds of one run with the logger and one without, alternating, longer than example 2 so
    // that starting and stopping weigh little, no counting allocator; the medians.
    const int rounds = o.quick ? 2 : 3;
    const double timed_s = 4 * duration;
    std::vector<double> logged, alone;
    std::string why;
    for (int r = 0; r < rounds && why.empty(); ++r) {
      const double v = timed_run(o, "launch-logged-" + std::to_string(r), timed_s, o.work_dir + "/timed.lcmlog", why);
      if (!why.empty()) break;
      logged.push_back(v);
      const double u = timed_run(o, "launch-alone-" + std::to_string(r), timed_s, "", why);
      if (why.empty()) alone.push_back(u);
    }
    const auto median = [](const std::vector<double>& v) { return v.empty() ? std::nan("") : summarize(v).p50; };
    const double speed = median(logged), speed_alone = median(alone);
    j.kv("sim_s_per_wall_s", speed).kv("sim_s_per_wall_s_without_logger", speed_alone);
    j.kv("logger_cost_ratio", ratio(speed, speed_alone));
    j.begin_object("rounds").kv("simulated_s", timed_s);
    j.begin_array("with_logger");
    for (double v : logged) j.value(v);
    j.end_array().begin_array("without_logger");
    for (double v : alone) j.value(v);
    j.end_array();
    if (!why.empty()) j.kv("error", why);
    j.kv("what", "unpaced lockstep runs of the scenario for the simulated time above (tools/hdrac launch, --logger "
                 "hdrac and --logger none alternating, no counting allocator): simulated time between the first and "
                 "the last HDRAC_STATE over their kernel receive times at the bench's socket; sim_s_per_wall_s and "
                 "..._without_logger are the medians");
    j.end_object();
    j.kv("logger", o.logger == "hdrac" ? "hdrac-logger" : o.logger);
    if (o.logger == "hdrac") j.kv("logger_sched_fifo", logger_fifo);
    j.begin_object("allocation_run")
        .kv("simulated_s", sim_s)
        .kv("wall_s", wall_s)
        .kv("sim_s_per_wall_s", ratio(sim_s, wall_s))
        .kv("wall_s_including_start", run_wall)
        .kv("what", "the run the per-period figures below come from: example 2 under the counting allocator, with "
                    "the logger, watched through LCM for the two allocation snapshots; first to last HDRAC_STATE "
                    "in the log, simulated time over the logger's receive time")
        .end_object();
    j.kv("states_without_logged_command", int64_t(d.states.size()) - int64_t(d.commands.size()));
    j.begin_object("per_period");
    write_us(j, "whole_period", s_whole);
    write_us(j, "controller_leg_state_to_command", s_ctl);
    write_us(j, "plant_leg_command_to_next_state", s_plant);
    write_us(j, "controller_compute", s_comp);
    write_us(j, "controller_arrival_to_publish", s_lat);
    write_us(j, "physics_step_period", s_phys);
    j.kv("physics_substeps", int64_t(std::llround(period / sc.plant.physics_step)));
    {
      // The slowest physics periods and where they fall in the run (a preemption is random; a cost is not).
      std::vector<std::pair<int64_t, size_t>> slow;
      for (size_t i = 0; i < physics.size(); ++i) slow.push_back({physics[i], i});
      std::sort(slow.rbegin(), slow.rend());
      j.begin_array("physics_slowest_periods");
      for (size_t i = 0; i < std::min<size_t>(8, slow.size()); ++i)
        j.begin_object().kv("period", int64_t(slow[i].second)).kv("us", double(slow[i].first) / 1e3).end_object();
      j.end_array();
    }
    const double lcm_mean = s_whole.mean - s_comp.mean - s_phys.mean;
    j.kv("lcm_and_rest_mean_us", lcm_mean / 1e3);
    j.begin_object("share_of_mean_period")
        .kv("physics", ratio(s_phys.mean, s_whole.mean))
        .kv("controller_compute", ratio(s_comp.mean, s_whole.mean))
        .kv("lcm_messaging_and_rest", ratio(lcm_mean, s_whole.mean))
        .end_object();
    // The same with medians (robust to the preemptions of a loaded machine; medians do not add exactly).
    j.begin_object("share_of_p50_period")
        .kv("physics", ratio(s_phys.p50, s_whole.p50))
        .kv("controller_compute", ratio(s_comp.p50, s_whole.p50))
        .kv("lcm_messaging_and_rest", ratio(s_whole.p50 - s_phys.p50 - s_comp.p50, s_whole.p50))
        .end_object();
    j.end_object();
    const double bound_nolcm = ratio(period * 1e9, s_comp.p50 + s_phys.p50);
    j.begin_object("bounds_sim_s_per_wall_s");
    j.kv("no_lcm_compute_plus_physics_p50", bound_nolcm);
    j.kv("ratio_achieved_over_no_lcm", ratio(speed, bound_nolcm));
    if (g_rtt_reference.valid) {
      const double bound_raw = ratio(period * 1e9, g_rtt_reference.raw_p50_ns + s_comp.p50 + s_phys.p50);
      j.kv("raw_lcm_round_trip_p50_us", g_rtt_reference.raw_p50_ns / 1e3);
      j.kv("raw_lcm_plus_compute_plus_physics", bound_raw);
      j.kv("ratio_achieved_over_raw_lcm_bound", ratio(speed, bound_raw));
      j.kv("ratio_without_logger_over_raw_lcm_bound", ratio(speed_alone, bound_raw));
    } else {
      j.null("raw_lcm_plus_compute_plus_physics");
    }
    j.end_object();
    j.end_object();

    // Replay throughput.
    j.begin_object("replay");
    {
      // The longest log at hand (the last timed run with the logger, else example 2's): a replay of example 2
      // alone takes about 2 ms, where a fresh process's first touches of its code and data weigh.
      const std::string timed_log = o.work_dir + "/timed.lcmlog";
      const bool use_timed = !logged.empty() && access(timed_log.c_str(), R_OK) == 0;
      const std::string replay_log = use_timed ? timed_log : log;
      const LogData dr = use_timed ? read_log(timed_log) : LogData();
      const LogData& lr = use_timed ? dr : d;
      std::string out;
      int rc = 0;
      std::vector<double> replay_rates, rates;
      bool f1 = false;
      double compared = 0;
      json replayed;
      joint_torque_t cmd;
      common::prepare(cmd, 6);
      // Rounds of one replay and four in-process passes of the bare tick, alternating.
      for (int r = 0; r < (o.quick ? 1 : 5); ++r) {
        rc = run_capture({o.bin_dir + "/hdrac-replay", replay_log, "--json"}, out, o.work_dir + "/replay.err");
        replayed = parse_json(out);
        const double v = number_at(replayed, {"states_per_s"});
        if (std::isnan(v) || rc != 0) break;
        replay_rates.push_back(v);
        compared = number_at(replayed, {"compared"});
        // Baseline: the same ticks in-process (ControllerNode on the decoded states), no log reading.
        for (int k = 0; k < (o.quick ? 2 : 4); ++k) {
          controller::ControllerNode n2(parse_scenario(lr.controller_config, "logged HDRAC_CONFIG"));
          const int64_t t0 = mono_ns();
          for (const joint_state_t& st : lr.states) n2.tick(st, cmd);
          rates.push_back(double(lr.states.size()) / (double(mono_ns() - t0) / 1e9));
        }
      }
      f1 = !replay_rates.empty();
      const double sps = f1 ? summarize(replay_rates).p50 : 0.0;
      j.kv("log", use_timed ? "the last timed run with the logger" : "example 2's");
      j.kv("states", int64_t(lr.states.size()));
      j.kv("exit_code", rc).kv("bit_identical", replayed.is_object() && replayed.value("bit_identical", false));
      j.kv("compared", int64_t(compared));
      j.kv("runs", int64_t(replay_rates.size()));
      if (f1) j.kv("hdrac_replay_states_per_s", sps); else j.null("hdrac_replay_states_per_s");
      const double node_rate = rates.empty() ? 0.0 : summarize(rates).p50;
      j.kv("node_tick_only_states_per_s", node_rate);
      j.kv("ratio_replay_over_node_tick", f1 ? ratio(sps, node_rate) : std::nan(""));
      j.kv("what", "hdrac-replay's own states/s (log read, decode, tick, compare; configuration loading excluded, reported as config_load_ms; p50 of 5 runs) vs the bare tick, ControllerNode::tick(state, command), alone on the same decoded states (p50 of 4 passes after each replay)");
    }
    j.end_object();

    // Memory.
    j.begin_object("memory");
    const double ctl_rss = number_at(summary, {"children", "controller", "max_rss_kb"}),
                 plant_rss = number_at(summary, {"children", "plant", "max_rss_kb"}),
                 logger_rss = number_at(summary, {"children", "logger", "max_rss_kb"});
    j.begin_object("peak_rss_kb")
        .kv("hdrac_controller", int64_t(ctl_rss))
        .kv("hdrac_plant", int64_t(plant_rss))
        .kv("logger", int64_t(logger_rss));
    if (g_rtt_reference.pong_rss_kb > 0) {
      j.kv("bare_lcm_process", int64_t(g_rtt_reference.pong_rss_kb))
          .kv("ratio_controller_over_bare", ratio(ctl_rss, double(g_rtt_reference.pong_rss_kb)))
          .kv("ratio_plant_over_bare", ratio(plant_rss, double(g_rtt_reference.pong_rss_kb)));
    }
    j.kv("what", "ru_maxrss of the daemon as the launcher reaped it (lockstep example 2, under the counting allocator); the logger's includes its 64 MiB ring, locked");
    j.end_object();
    auto alloc = [&](const char* key, const std::string& file) {
      std::vector<AllocSnapshot> s;
      j.begin_object(key);
      if (snaps == 2 && alloc_snapshots(file, 2, 1.0, s)) {
        const double window_s = double(snap_at[1] - snap_at[0]) / 1e6;
        j.kv("window_simulated_s", window_s)
            .kv("window_periods_approx", int64_t(std::llround(window_s / period)))
            .kv("main_thread", int64_t(s[1].main - s[0].main))
            .kv("other_threads", int64_t(s[1].other - s[0].other))
            .kv("ok", true);
      } else {
        j.kv("ok", false).kv("error", "no allocation snapshots");
      }
      j.end_object();
    };
    j.begin_object("steady_state_allocations");
    j.kv("what", "heap allocations between snapshots at 0.3 s and duration - 0.2 s of simulated time (LD_PRELOAD counting allocator; main_thread is the daemon's loop)");
    alloc("hdrac_controller", ctl_alloc);
    alloc("hdrac_plant", plant_alloc);
    j.end_object();
    j.end_object();
    j.kv("ok", true);
  } catch (const std::exception& e) {
    stop(run);
    j.close_to(depth);
    j.kv("ok", false).kv("error", e.what());
  }
  j.end_object();
}

// Section "engines": each physics engine alone (the plant on the scenario holding the gravity torque of its
// start pose, period by period, no LCM) and lockstep through both daemons (unpaced, no logger), simulated
// seconds per wall second each, in the same run.
void section_engines(const Options& o, Json& j) {
  j.begin_object("engines");
  bool all_ok = true;
  const Scenario sc0 = load_scenario(o.source_dir + "/" + o.scenario);
  const robot::Model m = robot::Model::load(sc0.robot_path);
  const double alone_s = o.quick ? 0.3 : 10.0, lockstep_s = o.quick ? 0.5 : 12.0;
  j.kv("scenario", o.scenario).kv("alone_simulated_s", alone_s).kv("lockstep_simulated_s", lockstep_s);
  for (const char* engine : {"ode", "mujoco"}) {
    Scenario sc = sc0;
    sc.plant.engine = engine;
    plant::Plant p(m, sc);
    const robot::Vec6 tau = robot::inverse_dynamics(m, p.q(), robot::Vec6::Zero(), robot::Vec6::Zero(), sc.gravity);
    const int64_t n = std::llround(alone_s / sc.controller.period);
    bool ok = true;
    const int64_t t0 = mono_ns();
    for (int64_t k = 0; k < n && ok; ++k) ok = p.step_period(tau, false);
    const double wall = double(mono_ns() - t0) / 1e9;
    j.begin_object(engine).kv("version", p.world().engine_version());
    all_ok = all_ok && ok;
    if (ok)
      j.kv("alone_sim_s_per_wall_s", alone_s / wall);
    else
      j.null("alone_sim_s_per_wall_s");
    std::string why;
    const double v = timed_run(o, std::string("engines-") + engine, lockstep_s, "", why, {"--engine", engine});
    if (why.empty()) {
      j.kv("lockstep_sim_s_per_wall_s", v);
    } else {
      j.null("lockstep_sim_s_per_wall_s").kv("lockstep_error", why);
      all_ok = false;
    }
    j.end_object();
  }
  j.kv("ok", all_ok);
  j.end_object();
}

}  // namespace hdrac::bench
