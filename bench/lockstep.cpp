// Section "lockstep": example 2 through the real daemons (lcm-logger, hdrac-controller, hdrac-plant, all in
// lockstep, both daemons under the counting allocator), then from the recorded log:
//   - speed: simulated seconds per wall second, with where each period's wall time goes (the controller leg
//     state -> command and the plant leg command -> next state, as the logger saw them; the controller's own
//     compute_ns from HDRAC_TIMING; the physics of each period timed in the bench on the same scenario and
//     the logged commands), against two bounds: no LCM at all (compute + physics) and raw LCM (the raw
//     ping-pong p50 of section round_trip + compute + physics);
//   - replay: hdrac-replay --json on the log, against the ControllerNode tick alone on the same states;
//   - memory: peak RSS of each daemon (getrusage of the reaped child) against a bare LCM process, and the
//     heap allocations of each daemon's loop thread between two snapshots (0.3 s and duration - 0.2 s).
#include <lcm/eventlog.h>
#include <lcm/lcm.h>
#include <poll.h>
#include <sched.h>
#include <signal.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <stdexcept>

#include <hdrac/common/clock.hpp>
#include <hdrac/common/config_io.hpp>
#include <hdrac/common/joint_codec.hpp>
#include <hdrac/config_t.hpp>
#include <hdrac/controller_timing_t.hpp>
#include <hdrac/joint_state_t.hpp>
#include <hdrac/joint_torque_t.hpp>
#include <hdrac/plant/plant.hpp>

#include "bench.hpp"
#include "controller_node.hpp"
#include "lcm_util.hpp"
#include "stats.hpp"

namespace hdrac::bench {

RoundTripReference g_rtt_reference;

namespace {

using common::mono_ns;

struct Watch {
  lcm_t* lcm = nullptr;
  bool controller_config = false;
  int64_t last_utime = -1, first_utime = -1;
  int64_t first_mono = -1, last_mono = -1;  // receipt of the first and the last state (the bench's view)
  int64_t states = 0;
};

void on_config(const lcm_recv_buf_t* rbuf, const char*, void* user) {
  config_t c;
  if (c.decode(rbuf->data, 0, int(rbuf->data_size)) == int(rbuf->data_size) && c.source == "controller")
    static_cast<Watch*>(user)->controller_config = true;
}
void on_state(const lcm_recv_buf_t* rbuf, const char*, void* user) {
  auto* w = static_cast<Watch*>(user);
  if (rbuf->data_size >= 16) w->last_utime = get_i64_be(static_cast<const uint8_t*>(rbuf->data) + 8);
  w->last_mono = mono_ns();
  if (w->first_mono < 0) {
    w->first_mono = w->last_mono;
    w->first_utime = w->last_utime;
  }
  ++w->states;
}

void serve(Watch& w, double seconds) {
  pollfd p{lcm_get_fileno(w.lcm), POLLIN, 0};
  if (poll(&p, 1, int(seconds * 1000)) > 0) lcm_handle(w.lcm);
}

bool has_socket(pid_t pid) {
  const std::string dir = "/proc/" + std::to_string(pid) + "/fd/";
  for (int fd = 0; fd < 64; ++fd) {
    char buf[64];
    const ssize_t n = readlink((dir + std::to_string(fd)).c_str(), buf, sizeof buf - 1);
    if (n > 0 && std::string(buf, size_t(n)).rfind("socket:", 0) == 0) return true;
  }
  return false;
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
    if (ch == "HDRAC_STATE") {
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
    } else if (ch == "HDRAC_COMMAND") {
      joint_torque_t c;
      common::prepare(c, 6);
      if (common::decode_joint_torque(rx, 6, c) == common::DecodeResult::Ok && !d.cmd_ts.count(c.state_seq)) {
        d.cmd_ts[c.state_seq] = ev->timestamp;
        robot::Vec6 t;
        for (int i = 0; i < 6; ++i) t[i] = c.torque[size_t(i)];
        d.commands[c.state_seq] = t;
      }
    } else if (ch == "HDRAC_TIMING") {
      controller_timing_t t;
      if (t.decode(ev->data, 0, ev->datalen) == ev->datalen) {
        d.compute_ns.push_back(t.compute_ns);
        d.latency_ns.push_back(t.latency_ns);
      }
    } else if (ch == "HDRAC_CONFIG" && d.controller_config.empty()) {
      config_t c;
      if (c.decode(ev->data, 0, ev->datalen) == ev->datalen && c.source == "controller") d.controller_config = c.text;
    }
    lcm_eventlog_free_event(ev);
  }
  lcm_eventlog_destroy(log);
  return d;
}

// "key": number out of hdrac-replay's one-line JSON.
double json_number(const std::string& text, const std::string& key, bool& found) {
  const size_t k = text.find("\"" + key + "\"");
  found = false;
  if (k == std::string::npos) return 0;
  const size_t c = text.find(':', k);
  if (c == std::string::npos) return 0;
  char* end = nullptr;
  const double v = std::strtod(text.c_str() + c + 1, &end);
  found = end != text.c_str() + c + 1;
  return v;
}

// Example 2 through the two daemons alone (no logger, no shim): simulated s per wall s between the first and
// the last state the bench received. Returns NaN on a failure (and says why in `why`).
double speed_without_logger(const Options& o, const std::string& scenario, double duration, std::string& why) {
  Watch w;
  w.lcm = lcm_create(o.lcm_url.c_str());
  if (!w.lcm) {
    why = "cannot open LCM";
    return std::nan("");
  }
  lcm_subscribe(w.lcm, "HDRAC_CONFIG", on_config, &w);
  lcm_subscribe(w.lcm, "HDRAC_STATE", on_state, &w);
  Child ctl = spawn("hdrac-controller", {o.bin_dir + "/hdrac-controller", "--config", scenario, "--lcm-url", o.lcm_url},
                    o.work_dir + "/controller-nologger.log");
  double result = std::nan("");
  const int64_t t_end = mono_ns() + int64_t((60.0 + 20 * duration) * 1e9);
  while (!w.controller_config && mono_ns() < t_end && !poll_exit(ctl)) serve(w, 0.01);
  if (w.controller_config) {
    Child plant = spawn("hdrac-plant",
                        {o.bin_dir + "/hdrac-plant", "--config", scenario, "--lcm-url", o.lcm_url, "--duration",
                         std::to_string(duration)},
                        o.work_dir + "/plant-nologger.log");
    while (!poll_exit(plant) && mono_ns() < t_end) serve(w, 0.002);
    for (int i = 0; i < 50 && lcm_handle_timeout(w.lcm, 1) > 0;) {
    }
    if (!plant.exited) {
      stop(plant);
      why = "hdrac-plant did not finish";
    } else if (w.states > 1 && w.last_mono > w.first_mono) {
      result = (double(w.last_utime - w.first_utime) / 1e6) / (double(w.last_mono - w.first_mono) / 1e9);
    } else {
      why = "no states received";
    }
  } else {
    why = "hdrac-controller did not start: " + how_ended(ctl);
  }
  stop(ctl);
  lcm_destroy(w.lcm);
  return result;
}

}  // namespace

void section_lockstep(const Options& o, Json& j) {
  j.begin_object("lockstep");
  const int depth = j.depth();
  std::vector<Child> kids;
  Watch w;
  try {
    const std::string scenario = o.source_dir + "/" + o.scenario;
    const Scenario sc = load_scenario(scenario);
    const double duration = sc.duration;
    const std::string log = o.work_dir + "/example2.lcmlog";
    const std::string shim = o.lib_dir + "/libhdrac_alloc_shim.so";
    const std::string ctl_alloc = o.work_dir + "/controller-lockstep-alloc.txt",
                      plant_alloc = o.work_dir + "/plant-lockstep-alloc.txt";

    w.lcm = lcm_create(o.lcm_url.c_str());
    if (!w.lcm) throw std::runtime_error("cannot open LCM on " + o.lcm_url);
    lcm_subscribe(w.lcm, "HDRAC_CONFIG", on_config, &w);
    lcm_subscribe(w.lcm, "HDRAC_STATE", on_state, &w);

    kids.push_back(spawn("lcm-logger", {HDRAC_LCM_LOGGER, "-q", "-f", "-l", o.lcm_url, "-c", "HDRAC_.*", log},
                         o.work_dir + "/logger.log"));
    // As tools/hdrac launch does: lcm-logger at SCHED_FIFO 1 when permitted (else it falls behind on a busy
    // machine and drops messages).
    bool logger_fifo = false;
    if (o.logger_fifo) {
      sched_param sp{};
      sp.sched_priority = 1;
      logger_fifo = sched_setscheduler(kids[0].pid, SCHED_FIFO, &sp) == 0;
    }
    {
      const int64_t end = mono_ns() + 10'000'000'000;
      while (!has_socket(kids[0].pid)) {
        if (poll_exit(kids[0]) || mono_ns() > end)
          throw std::runtime_error("lcm-logger did not start: " + how_ended(kids[0]) + " " + log_tail(kids[0]));
        sleep_s(0.01);
      }
      sleep_s(0.1);
    }
    kids.push_back(spawn("hdrac-controller", {o.bin_dir + "/hdrac-controller", "--config", scenario, "--lcm-url", o.lcm_url},
                         o.work_dir + "/controller-lockstep.log",
                         {"LD_PRELOAD=" + shim, "HDRAC_ALLOC_SHIM_OUT=" + ctl_alloc,
                          "HDRAC_ALLOC_SHIM_TRACE=" + o.work_dir + "/controller-lockstep-alloc-trace.txt"}));
    {
      const int64_t end = mono_ns() + 10'000'000'000;
      while (!w.controller_config) {
        if (poll_exit(kids[1]) || mono_ns() > end)
          throw std::runtime_error("hdrac-controller did not start: " + how_ended(kids[1]) + " " + log_tail(kids[1]));
        serve(w, 0.01);
      }
    }
    const int64_t t_start = mono_ns();
    kids.push_back(spawn("hdrac-plant",
                         {o.bin_dir + "/hdrac-plant", "--config", scenario, "--lcm-url", o.lcm_url, "--duration",
                          std::to_string(duration)},
                         o.work_dir + "/plant-lockstep.log",
                         {"LD_PRELOAD=" + shim, "HDRAC_ALLOC_SHIM_OUT=" + plant_alloc,
                          "HDRAC_ALLOC_SHIM_TRACE=" + o.work_dir + "/plant-lockstep-alloc-trace.txt"}));
    Child& ctl = kids[1];
    Child& plant = kids[2];
    // Snapshots of both daemons' allocation counters at 0.3 s and at duration - 0.2 s (simulated).
    const int64_t snap_us[2] = {300000, int64_t((duration - 0.2) * 1e6)};
    int64_t snap_at[2] = {-1, -1};
    int snaps = 0;
    const int64_t end = mono_ns() + int64_t((60.0 + 20 * duration) * 1e9);
    while (!poll_exit(plant)) {
      if (mono_ns() > end) throw std::runtime_error("hdrac-plant did not finish example 2 in time");
      if (poll_exit(ctl)) throw std::runtime_error("hdrac-controller died: " + how_ended(ctl) + " " + log_tail(ctl));
      serve(w, 0.002);
      if (snaps < 2 && w.last_utime >= snap_us[snaps]) {
        kill(ctl.pid, SIGUSR1);
        kill(plant.pid, SIGUSR1);
        snap_at[snaps++] = w.last_utime;
      }
    }
    const double run_wall = double(mono_ns() - t_start) / 1e9;
    const std::string plant_end = how_ended(plant);
    if (!(WIFEXITED(plant.status) && WEXITSTATUS(plant.status) == 0))
      throw std::runtime_error("hdrac-plant ended with " + plant_end + ": " + log_tail(plant));
    stop(ctl);
    sleep_s(0.3);
    stop(kids[0]);
    lcm_destroy(w.lcm);
    w.lcm = nullptr;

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
    j.kv("simulated_s", sim_s).kv("wall_s", wall_s).kv("sim_s_per_wall_s", ratio(sim_s, wall_s));
    j.kv("wall_s_including_start", run_wall);
    j.kv("lcm_logger_sched_fifo_1", logger_fifo);
    {
      std::string why;
      const double v = speed_without_logger(o, scenario, duration, why);
      j.kv("sim_s_per_wall_s_without_logger", v);
      if (!why.empty()) j.kv("without_logger_error", why);
      j.kv("without_logger_what", "a second run of the two daemons alone (no lcm-logger, no counting allocator); first to last HDRAC_STATE as the bench received them");
    }
    j.kv("states_without_logged_command", int64_t(d.states.size()) - int64_t(d.commands.size()));
    j.kv("what", "first to last HDRAC_STATE in the log: simulated time over the logger's receive time");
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
    j.kv("ratio_achieved_over_no_lcm", ratio(ratio(sim_s, wall_s), bound_nolcm));
    if (g_rtt_reference.valid) {
      const double bound_raw = ratio(period * 1e9, g_rtt_reference.raw_p50_ns + s_comp.p50 + s_phys.p50);
      j.kv("raw_lcm_round_trip_p50_us", g_rtt_reference.raw_p50_ns / 1e3);
      j.kv("raw_lcm_plus_compute_plus_physics", bound_raw);
      j.kv("ratio_achieved_over_raw_lcm_bound", ratio(ratio(sim_s, wall_s), bound_raw));
    } else {
      j.null("raw_lcm_plus_compute_plus_physics");
    }
    j.end_object();
    j.end_object();

    // Replay throughput.
    j.begin_object("replay");
    {
      std::string out;
      int rc = 0;
      std::vector<double> replay_rates;
      bool f1 = false, f2 = false;
      double compared = 0;
      for (int r = 0; r < (o.quick ? 1 : 5); ++r) {
        rc = run_capture({o.bin_dir + "/hdrac-replay", log, "--json"}, out, o.work_dir + "/replay.err");
        const double v = json_number(out, "states_per_s", f1);
        if (!f1 || rc != 0) break;
        replay_rates.push_back(v);
        compared = json_number(out, "compared", f2);
      }
      f1 = !replay_rates.empty();
      const double sps = f1 ? summarize(replay_rates).p50 : 0.0;
      j.kv("exit_code", rc).kv("bit_identical", out.find("\"bit_identical\": true") != std::string::npos);
      j.kv("compared", int64_t(compared));
      j.kv("runs", int64_t(replay_rates.size()));
      if (f1) j.kv("hdrac_replay_states_per_s", sps); else j.null("hdrac_replay_states_per_s");
      // Baseline: the same ticks in-process (ControllerNode on the decoded states), no log reading.
      controller::ControllerNode node(parse_scenario(d.controller_config, "logged HDRAC_CONFIG"));
      joint_torque_t cmd;
      controller_status_t status;
      common::prepare(cmd, 6);
      common::prepare(status, 6);
      const int reps = o.quick ? 2 : 20;
      std::vector<double> rates;
      for (int r = 0; r < reps; ++r) {
        controller::ControllerNode n2(parse_scenario(d.controller_config, "logged HDRAC_CONFIG"));
        const int64_t t0 = mono_ns();
        for (const joint_state_t& st : d.states) n2.tick(st, cmd, status);
        rates.push_back(double(d.states.size()) / (double(mono_ns() - t0) / 1e9));
      }
      const double node_rate = summarize(rates).p50;
      j.kv("node_tick_only_states_per_s", node_rate);
      j.kv("ratio_replay_over_node_tick", f1 ? ratio(sps, node_rate) : std::nan(""));
      j.kv("what", "hdrac-replay's own states/s (log read, decode, tick, compare; p50 of 5 runs) vs ControllerNode::tick alone on the same states (p50 of repeats)");
    }
    j.end_object();

    // Memory.
    j.begin_object("memory");
    j.begin_object("peak_rss_kb")
        .kv("hdrac_controller", int64_t(ctl.max_rss_kb))
        .kv("hdrac_plant", int64_t(plant.max_rss_kb))
        .kv("lcm_logger", int64_t(kids[0].max_rss_kb));
    if (g_rtt_reference.pong_rss_kb > 0) {
      j.kv("bare_lcm_process", int64_t(g_rtt_reference.pong_rss_kb))
          .kv("ratio_controller_over_bare", ratio(double(ctl.max_rss_kb), double(g_rtt_reference.pong_rss_kb)))
          .kv("ratio_plant_over_bare", ratio(double(plant.max_rss_kb), double(g_rtt_reference.pong_rss_kb)));
    }
    j.kv("what", "ru_maxrss of the reaped daemon (lockstep example 2, under the counting allocator)");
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
    for (Child& c : kids) stop(c);
    if (w.lcm) lcm_destroy(w.lcm);
    j.close_to(depth);
    j.kv("ok", false).kv("error", e.what());
  }
  j.end_object();
}

}  // namespace hdrac::bench
