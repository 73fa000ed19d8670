// Section "round_trip": a state published -> the answering command received, through the real
// hdrac-controller (lockstep, example 2's configuration) driven by the bench's own publisher at 1 kHz;
// baselines: a raw LCM ping-pong (hdrac-bench --pong) of the same message sizes and channel-name lengths on
// the same URL, and a bare UDP ping-pong over loopback of the same datagram sizes (hdrac-bench --udp-pong,
// the floor of the kernel path), same pacing. The responders run one at a time, in alternating rounds (4, --quick 2). In the
// first controller round the daemon runs under the counting allocator (LD_PRELOAD) and the steady-state
// window's heap allocations are reported; the controller's and the pong's peak RSS are reported too.
#include <signal.h>
#include <time.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <hdrac/joint_state_t.hpp>
#include <hdrac/joint_torque_t.hpp>
#include <stdexcept>

#include <hdrac/channels.hpp>
#include <hdrac/runtime/clock.hpp>
#include <hdrac/config/config_io.hpp>
#include <hdrac/config/initial_state.hpp>

#include "bench.hpp"
#include "lcm_util.hpp"
#include "stats.hpp"

namespace hdrac::bench {

namespace {

using common::mono_ns;

// Example 2's start posture (the scenario's initial block, through the controller's own IK).
robot::Vec6 start_posture(const Scenario& s) {
  return initial_joints(robot::Model::load(s.robot_path), s);
}

// The state of seq k: the start posture with a small motion, so that no two ticks see the same input.
void make_state(const robot::Vec6& q0, int64_t k, double period, joint_state_t& st) {
  st.utime = int64_t(std::llround(double(k) * period * 1e6));
  st.seq = k;
  st.num_joints = 6;
  st.position.resize(6);
  st.velocity.resize(6);
  st.torque_applied.assign(6, 0.0);
  for (int i = 0; i < 6; ++i) {
    const double w = 1.0 + 0.3 * i;
    st.position[i] = q0[i] + 0.01 * std::sin(w * 0.003 * double(k));
    st.velocity[i] = 0.01 * w * std::cos(w * 0.003 * double(k));
  }
  st.flags = 0;
}

std::vector<uint8_t> encode(const joint_state_t& st) {
  std::vector<uint8_t> b(size_t(st.getEncodedSize()));
  st.encode(b.data(), 0, int(b.size()));
  return b;
}

// Sleeps to the absolute monotonic time t (ns).
void sleep_until(int64_t t) {
  const timespec ts = common::to_timespec(t);
  while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
  }
}

struct Run {
  std::vector<int64_t> rtt;
  int64_t timeouts = 0;
};

// The bare UDP driver behind RoundTripper's interface: the channel names only the padding, so that each
// datagram is as long as LCM's LC02 datagram of the same message (8-byte header, the channel, a NUL).
struct BareUdp {
  UdpRoundTripper& rt;
  int64_t once(const std::string& channel, const std::vector<uint8_t>& payload, int64_t seq, double timeout_s) {
    return rt.once(payload, 8 + channel.size() + 1, seq, timeout_s);
  }
};

// n requests on `channel`, one per 1 ms slot (a late answer pushes the next request to the next free slot).
template <class Tripper>
void drive(Tripper& rt, const std::string& channel, const robot::Vec6& q0, double period, int64_t first_seq,
           int64_t n, Run& run) {
  joint_state_t st;
  int64_t next = mono_ns();
  for (int64_t k = first_seq; k < first_seq + n; ++k) {
    make_state(q0, k, period, st);
    const std::vector<uint8_t> b = encode(st);
    sleep_until(next);
    const int64_t ns = rt.once(channel, b, k, 0.2);
    if (ns < 0)
      ++run.timeouts;
    else
      run.rtt.push_back(ns);
    next += 1000000;
    const int64_t now = mono_ns();
    if (next < now) next = now + 1000000 - (now - next) % 1000000;
  }
}

// Waits until the responder answers (it has subscribed): up to timeout_s, one request every 20 ms.
template <class Tripper>
bool wait_listening(Tripper& rt, const std::string& channel, const robot::Vec6& q0, double period,
                    int64_t& seq, double timeout_s, Child& c) {
  const int64_t end = mono_ns() + int64_t(timeout_s * 1e9);
  joint_state_t st;
  while (mono_ns() < end) {
    if (poll_exit(c)) return false;
    make_state(q0, seq, period, st);
    const int64_t ns = rt.once(channel, encode(st), seq, 0.02);
    ++seq;
    if (ns >= 0) return true;
  }
  return false;
}

// Waits for a responder, warms it up, then times n round trips into `run`; seq moves past them.
template <class Tripper>
void measure(Tripper& rt, const std::string& channel, const robot::Vec6& q0, double period, int64_t& seq,
             int64_t warmup, int64_t n, Child& c, const char* who, Run& run) {
  if (!wait_listening(rt, channel, q0, period, seq, 10.0, c))
    throw std::runtime_error(std::string("the ") + who + " never answered: " + how_ended(c) + " " + log_tail(c));
  Run warm;
  drive(rt, channel, q0, period, seq, warmup, warm);
  seq += warmup;
  drive(rt, channel, q0, period, seq, n, run);
  seq += n;
}

}  // namespace

void section_round_trip(const Options& o, Json& j) {
  j.begin_object("round_trip");
  const int depth = j.depth();
  std::vector<Child> children;
  try {
    const Scenario sc = load_scenario(o.source_dir + "/" + o.scenario);
    const robot::Vec6 q0 = start_posture(sc);
    const double period = sc.controller.period;
    joint_state_t st;
    make_state(q0, 1, period, st);
    joint_torque_t cmd;
    cmd.num_joints = 6;
    cmd.torque.assign(6, 0.0);
    const int state_bytes = st.getEncodedSize(), cmd_bytes = cmd.getEncodedSize();
    // Channel names of the same lengths as the real ones (LCM puts the name in every packet).
    const std::string ping_ch = "BENCH_STATE", pong_ch = "BENCH_COMMAND";
    static_assert(std::char_traits<char>::length(channels::kState) == sizeof("BENCH_STATE") - 1, "same channel-name length");
    static_assert(std::char_traits<char>::length(channels::kCommand) == sizeof("BENCH_COMMAND") - 1, "same channel-name length");
    const int rounds = o.quick ? 2 : 4;
    const int64_t per_round = std::max<int64_t>(o.round_trips / rounds, 1);
    const int64_t warmup = o.quick ? 50 : 300;

    RoundTripper to_pong(o.lcm_url, pong_ch), to_ctl(o.lcm_url, channels::kCommand);
    to_ctl.subscribe_timing();
    Run raw, ctl, bare;
    long ctl_rss_kb = -1, pong_rss_kb = -1;
    std::vector<AllocSnapshot> snaps;
    bool alloc_ok = false;
    int64_t alloc_window_ticks = 0;
    std::string alloc_error;
    int64_t seq = 1;
    const std::string shim = o.lib_dir + "/libhdrac_alloc_shim.so";
    const std::string alloc_file = o.work_dir + "/controller-alloc.txt";

    for (int round = 0; round < rounds; ++round) {
      // Baseline: the raw responder.
      {
        Child pong = spawn("pong", {o.bin_dir + "/hdrac-bench", "--pong", o.lcm_url, ping_ch, pong_ch,
                                    std::to_string(cmd_bytes)},
                           o.work_dir + "/pong.log");
        children.push_back(pong);
        Child& c = children.back();
        measure(to_pong, ping_ch, q0, period, seq, warmup, per_round, c, "pong responder", raw);
        pong_rss_kb = std::max(pong_rss_kb, proc_status_kb(c.pid, "VmHWM"));
        stop(c);
      }
      // The floor: bare UDP, datagrams of the LCM ones' sizes (the answer's LC02 header and channel added).
      {
        const std::string port_file = o.work_dir + "/udp-pong.port";
        std::remove(port_file.c_str());
        const int reply_bytes = cmd_bytes + 8 + int(pong_ch.size()) + 1;
        Child pong = spawn("udp-pong", {o.bin_dir + "/hdrac-bench", "--udp-pong", port_file, std::to_string(reply_bytes)},
                           o.work_dir + "/udp-pong.log");
        children.push_back(pong);
        Child& c = children.back();
        int port = 0;
        for (int i = 0; i < 1000 && port <= 0 && !poll_exit(c); ++i) {
          port = std::atoi(read_file(port_file).c_str());
          if (port <= 0) sleep_s(0.01);
        }
        if (port <= 0) throw std::runtime_error("the bare UDP responder gave no port: " + how_ended(c) + " " + log_tail(c));
        UdpRoundTripper udp(port);
        BareUdp to_udp{udp};
        measure(to_udp, ping_ch, q0, period, seq, warmup, per_round, c, "bare UDP responder", bare);
        stop(c);
      }
      // The controller.
      {
        std::vector<std::string> env;
        const bool with_shim = round == 0;
        if (with_shim) env = {"LD_PRELOAD=" + shim, "HDRAC_ALLOC_SHIM_OUT=" + alloc_file};
        Child ctl_c = spawn("hdrac-controller",
                            {o.bin_dir + "/hdrac-controller", "--config", o.source_dir + "/" + o.scenario, "--lcm-url",
                             o.lcm_url, "--transport", o.transport},
                            o.work_dir + "/controller-rtt.log", env);
        children.push_back(ctl_c);
        Child& c = children.back();
        // The states restart at seq 1 for a new controller (a restarted plant).
        int64_t cseq = 0;
        if (!wait_listening(to_ctl, channels::kState, q0, period, cseq, 10.0, c))
          throw std::runtime_error("hdrac-controller never answered: " + how_ended(c) + " " + log_tail(c));
        Run warm;
        drive(to_ctl, channels::kState, q0, period, cseq, warmup, warm);
        cseq += warmup;
        if (with_shim) {
          sleep_s(0.005);
          kill(c.pid, SIGUSR1);
          if (!alloc_snapshots(alloc_file, 1, 2.0, snaps)) alloc_error = "no snapshot from the shim (is it preloaded?)";
        }
        to_ctl.collect_timing(true);
        drive(to_ctl, channels::kState, q0, period, cseq, per_round, ctl);
        to_ctl.collect_timing(false);
        cseq += per_round;
        if (with_shim && alloc_error.empty()) {
          sleep_s(0.005);
          kill(c.pid, SIGUSR1);
          if (alloc_snapshots(alloc_file, 2, 2.0, snaps)) {
            alloc_ok = true;
            alloc_window_ticks = per_round;
          } else {
            alloc_error = "no second snapshot from the shim";
          }
        }
        ctl_rss_kb = std::max(ctl_rss_kb, proc_status_kb(c.pid, "VmHWM"));
        stop(c);
      }
    }
    children.clear();

    const Summary sr = summarize(raw.rtt), sc2 = summarize(ctl.rtt), sb = summarize(bare.rtt);
    g_rtt_reference.valid = sr.n > 0;
    g_rtt_reference.raw_p50_ns = sr.p50;
    g_rtt_reference.pong_rss_kb = pong_rss_kb;
    j.kv("what", "publish of a state -> receipt of the command answering it (same process, CLOCK_MONOTONIC), 1 kHz pacing");
    j.kv("state_bytes", state_bytes).kv("command_bytes", cmd_bytes);
    j.kv("controller_config", o.scenario);
    j.kv("scheduling", "default (SCHED_OTHER) for the bench and both responders, as a lockstep run");
    write_us(j, "controller", sc2);
    j.kv("controller_timeouts", ctl.timeouts);
    write_us(j, "raw_lcm_ping_pong", sr);
    j.kv("raw_timeouts", raw.timeouts);
    write_ratios(j, "ratio_controller_over_raw", sc2, sr);
    write_us(j, "bare_udp_ping_pong", sb);
    j.kv("bare_udp_timeouts", bare.timeouts);
    write_ratios(j, "ratio_controller_over_bare_udp", sc2, sb);
    write_ratios(j, "ratio_raw_lcm_over_bare_udp", sr, sb);
    {
      const Summary tc = summarize(to_ctl.timing_compute_ns()), tl = summarize(to_ctl.timing_latency_ns());
      j.begin_object("controller_own_view");
      j.kv("what", "HDRAC_TIMING of the measured ticks: compute_ns (the core tick) and latency_ns (state arrival in the daemon -> its command published; the status and timing are sent after it)");
      write_us(j, "compute", tc);
      write_us(j, "arrival_to_publish", tl);
      j.end_object();
    }
    j.begin_object("controller_overhead_us")
        .kv("p50", (sc2.p50 - sr.p50) / 1e3)
        .kv("what", "controller p50 - raw p50: the LCM dispatch, decode, validation, the tick, the command encode and publish")
        .end_object();
    j.begin_object("controller_steady_state_allocations");
    if (alloc_ok) {
      j.kv("ticks", alloc_window_ticks)
          .kv("main_thread", int64_t(snaps[1].main - snaps[0].main))
          .kv("other_threads", int64_t(snaps[1].other - snaps[0].other))
          .kv("per_tick_main_thread", double(snaps[1].main - snaps[0].main) / double(alloc_window_ticks))
          .kv("what", "heap allocations in hdrac-controller (lockstep) between two snapshots around the measured round trips (LD_PRELOAD counting allocator); main_thread is the daemon's loop")
          .kv("ok", true);
    } else {
      j.kv("ok", false).kv("error", alloc_error);
    }
    j.end_object();
    j.begin_object("peak_rss_kb")
        .kv("hdrac_controller_lockstep", int64_t(ctl_rss_kb))
        .kv("raw_lcm_pong", int64_t(pong_rss_kb))
        .kv("ratio", ratio(double(ctl_rss_kb), double(pong_rss_kb)))
        .kv("what", "VmHWM before stopping; the pong is a bare LCM C process (the floor of any LCM daemon)")
        .end_object();
    j.kv("ok", true);
  } catch (const std::exception& e) {
    for (Child& c : children) stop(c);
    j.close_to(depth);
    j.kv("ok", false).kv("error", e.what());
  }
  j.end_object();
}

}  // namespace hdrac::bench
