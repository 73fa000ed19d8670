// Section "jitter": wake-up lateness of the real-time controller at 1 kHz and 4 kHz. hdrac-controller and
// hdrac-plant run --realtime (SCHED_FIFO 80 and mlockall, by setup_realtime) at controller.period = 1 ms and
// 0.25 ms; the controller reports each tick's lateness (wake-up minus deadline, RateLoop::Tick) on
// HDRAC_TIMING, which the bench collects for the measuring window after a warm-up. Baseline: cyclictest
// alone, one thread, the same interval, priority 80 SCHED_FIFO, mlockall (-m), clock_nanosleep on absolute
// deadlines (its default), as many loops as the window holds periods, --default-system (no PM QoS tuning,
// as the daemon does none). The controller also runs under the counting allocator: its loop's heap
// allocations over the window.
#include <dirent.h>
#include <lcm/lcm.h>
#include <sched.h>
#include <poll.h>
#include <signal.h>

#include <cmath>
#include <sstream>
#include <stdexcept>

#include <hdrac/channels.hpp>
#include <hdrac/runtime/clock.hpp>
#include <hdrac/controller_status_t.hpp>
#include <hdrac/controller_timing_t.hpp>

#include "bench.hpp"
#include "lcm_util.hpp"
#include "stats.hpp"

namespace hdrac::bench {

namespace {

using common::mono_ns;

struct Collect {
  bool on = false;
  std::vector<int64_t> lateness, latency;
  int64_t ticks = 0, first_overruns = -1, last_overruns = 0;
  // HDRAC_STATUS over the window: states judged and answered (the first status in it and the last)
  int64_t first_received = -1, first_used = 0, last_received = 0, last_used = 0;
};

void on_timing(const lcm_recv_buf_t* rbuf, const char*, void* user) {
  auto* c = static_cast<Collect*>(user);
  controller_timing_t t;
  if (t.decode(rbuf->data, 0, int(rbuf->data_size)) != int(rbuf->data_size)) return;
  ++c->ticks;
  if (!c->on) return;
  c->lateness.push_back(t.lateness_ns);
  c->latency.push_back(t.latency_ns);
  if (c->first_overruns < 0) c->first_overruns = t.overruns;
  c->last_overruns = t.overruns;
}

void on_status(const lcm_recv_buf_t* rbuf, const char*, void* user) {
  auto* c = static_cast<Collect*>(user);
  if (!c->on) return;
  controller_status_t st;
  if (st.decode(rbuf->data, 0, int(rbuf->data_size)) != int(rbuf->data_size)) return;
  if (c->first_received < 0) {
    c->first_received = st.states_received;
    c->first_used = st.states_used;
  }
  c->last_received = st.states_received;
  c->last_used = st.states_used;
}

// cyclictest's histogram file: "BUCKET_US COUNT" lines, then "# Max Latencies: N" and the rest.
struct Cyclic {
  bool ok = false;
  std::string error;
  Summary s;  // ns
  int64_t overflows = 0;
  int64_t late_by_interval = 0;  // wake-ups at least one interval late (the controller's overrun), overflows included
};

Cyclic cyclictest(const Options& o, int interval_us, int64_t loops) {
  Cyclic r;
  const std::string hist = o.work_dir + "/cyclictest-" + std::to_string(interval_us) + ".hist";
  std::string out;
  const int rc = run_capture({"/usr/bin/cyclictest", "-q", "-m", "-t1", "-p", std::to_string(o.rt_priority),
                              "--policy=fifo", "-i", std::to_string(interval_us), "-l", std::to_string(loops),
                              "-h", "20000", "--histfile=" + hist, "--default-system"},
                             out, o.work_dir + "/cyclictest.err");
  if (rc != 0) {
    r.error = "cyclictest exited " + std::to_string(rc) + ": " + read_file(o.work_dir + "/cyclictest.err").substr(0, 300);
    return r;
  }
  std::stringstream f(read_file(hist));
  std::string line;
  std::vector<std::pair<int64_t, int64_t>> buckets;
  int64_t total = 0, max_us = -1;
  while (std::getline(f, line)) {
    long long b = 0, n = 0;
    if (line.rfind("# Max Latencies:", 0) == 0) {
      max_us = std::atoll(line.c_str() + 16);
    } else if (line.rfind("# Histogram Overflows:", 0) == 0) {
      r.overflows = std::atoll(line.c_str() + 22);
    } else if (!line.empty() && line[0] != '#' && std::sscanf(line.c_str(), "%lld %lld", &b, &n) == 2 && n > 0) {
      buckets.push_back({b, n});
      total += n;
      if (b >= interval_us) r.late_by_interval += n;
    }
  }
  if (total == 0) {
    r.error = "cyclictest wrote no histogram";
    return r;
  }
  auto pct = [&](double p) {
    const int64_t want = int64_t(std::ceil(p * double(total)));
    int64_t acc = 0;
    for (auto& bn : buckets) {
      acc += bn.second;
      if (acc >= want) return double(bn.first) * 1e3;
    }
    return double(buckets.back().first) * 1e3;
  };
  r.s.n = total + r.overflows;
  r.late_by_interval += r.overflows;
  r.s.p50 = pct(0.5);
  r.s.p90 = pct(0.9);
  r.s.p99 = pct(0.99);
  r.s.p999 = pct(0.999);
  r.s.min = double(buckets.front().first) * 1e3;
  r.s.max = double(max_us) * 1e3;
  double sum = 0;
  for (auto& bn : buckets) sum += double(bn.first) * double(bn.second);
  r.s.mean = sum / double(total) * 1e3;
  r.ok = true;
  return r;
}

// Moves every thread of `pid` (but its main thread unless `all`) to SCHED_FIFO `prio`; returns how many.
int promote_threads(pid_t pid, int prio, bool all = false) {
  int n = 0;
  DIR* d = opendir(("/proc/" + std::to_string(pid) + "/task").c_str());
  if (!d) return 0;
  while (dirent* e = readdir(d)) {
    const pid_t tid = pid_t(std::atoi(e->d_name));
    if (tid <= 0 || (tid == pid && !all)) continue;
    sched_param sp{};
    sp.sched_priority = prio;
    if (sched_setscheduler(tid, SCHED_FIFO, &sp) == 0) ++n;
  }
  closedir(d);
  return n;
}

}  // namespace

void section_jitter(const Options& o, Json& j) {
  j.begin_object("jitter");
  const int depth = j.depth();
  std::vector<Child> kids;
  lcm_t* lcm = nullptr;
  try {
    const std::string scenario = o.source_dir + "/" + o.scenario;
    const std::string shim = o.lib_dir + "/libhdrac_alloc_shim.so";
    j.kv("what", "wake-up lateness (wake-up time - deadline) of hdrac-controller --realtime, from HDRAC_TIMING.lateness_ns; baseline cyclictest, same interval, priority, mlockall, duration");
    j.kv("window_s", o.jitter_seconds);
    j.kv("priority", o.rt_priority);
    j.begin_array("rates");
    for (const int hz : {1000, 4000}) {
      const double period = 1.0 / hz;
      const int interval_us = 1000000 / hz;
      const double warm = o.quick ? 0.3 : 1.0;
      std::ostringstream ps;
      ps.precision(17);
      ps << "controller.period=" << period;
      const std::string alloc_file = o.work_dir + "/controller-rt-" + std::to_string(hz) + "-alloc.txt";
      lcm = lcm_create(o.lcm_url.c_str());
      if (!lcm) throw std::runtime_error("cannot open LCM on " + o.lcm_url);
      Collect col;
      lcm_subscription_t* sub = lcm_subscribe(lcm, channels::kTiming, on_timing, &col);
      lcm_subscription_set_queue_capacity(sub, 20000);
      lcm_subscription_set_queue_capacity(lcm_subscribe(lcm, channels::kStatus, on_status, &col), 20000);
      kids.clear();
      kids.push_back(spawn("hdrac-controller",
                           {o.bin_dir + "/hdrac-controller", "--realtime", "--config", scenario, "--set", ps.str(),
                            "--lcm-url", o.lcm_url, "--transport", o.transport},
                           o.work_dir + "/controller-rt-" + std::to_string(hz) + ".log",
                           {"LD_PRELOAD=" + shim, "HDRAC_ALLOC_SHIM_OUT=" + alloc_file}));
      sleep_s(0.3);
      kids.push_back(spawn("hdrac-plant",
                           {o.bin_dir + "/hdrac-plant", "--realtime", "--config", scenario, "--set", ps.str(),
                            "--lcm-url", o.lcm_url, "--transport", o.transport},
                           o.work_dir + "/plant-rt-" + std::to_string(hz) + ".log"));
      Child& ctl = kids[0];
      Child& plant = kids[1];
      auto serve_until = [&](int64_t t_end) {
        const int fd = lcm_get_fileno(lcm);
        while (mono_ns() < t_end) {
          if (poll_exit(ctl) || poll_exit(plant))
            throw std::runtime_error(std::string(poll_exit(ctl) ? "hdrac-controller" : "hdrac-plant") +
                                     " --realtime died: " + how_ended(poll_exit(ctl) ? ctl : plant) + " " +
                                     log_tail(poll_exit(ctl) ? ctl : plant));
          pollfd p{fd, POLLIN, 0};
          if (poll(&p, 1, 5) > 0) lcm_handle(lcm);
        }
      };
      int promoted = 0;
      if (o.promote_lcm_threads) {
        sleep_s(0.2);
        promoted = promote_threads(ctl.pid, o.rt_priority) + promote_threads(plant.pid, o.rt_priority);
      }
      int plant_threads_moved = 0;
      if (o.plant_priority > 0) {
        if (!o.promote_lcm_threads) sleep_s(0.2);
        plant_threads_moved = promote_threads(plant.pid, o.plant_priority, true);
      }
      serve_until(mono_ns() + int64_t(warm * 1e9));
      if (col.ticks == 0) throw std::runtime_error("no HDRAC_TIMING from hdrac-controller --realtime at " + std::to_string(hz) + " Hz");
      kill(ctl.pid, SIGUSR1);
      col.on = true;
      const int64_t t0 = mono_ns();
      serve_until(t0 + int64_t(o.jitter_seconds * 1e9));
      col.on = false;
      const double window = double(mono_ns() - t0) / 1e9;
      kill(ctl.pid, SIGUSR1);
      std::vector<AllocSnapshot> snaps;
      const bool alloc_ok = alloc_snapshots(alloc_file, 2, 2.0, snaps);
      const std::string ctl_log = read_file(ctl.log);
      stop(plant);
      stop(ctl);
      lcm_destroy(lcm);
      lcm = nullptr;
      const Summary sd = summarize(col.lateness);
      const Cyclic cy = cyclictest(o, interval_us, int64_t(std::llround(o.jitter_seconds * hz)));

      j.begin_object();
      j.kv("rate_hz", hz).kv("interval_us", interval_us);
      write_us(j, "controller_lateness", sd);
      j.kv("controller_ticks_reported", int64_t(col.lateness.size()));
      // State arrival -> command published: how long before the deadline the state came (the
      // two loops' phase), plus the tick's own work.
      write_us(j, "controller_state_arrival_to_publish", summarize(col.latency));
      const int64_t periods = int64_t(std::llround(window * hz));
      const int64_t overruns = col.first_overruns >= 0 ? col.last_overruns - col.first_overruns : 0;
      const double overruns_per_1000 = periods > 0 ? 1000.0 * double(overruns) / double(periods) : 0.0;
      j.kv("controller_periods_in_window", periods);
      j.kv("controller_overruns_in_window", overruns);
      j.kv("controller_overruns_per_1000_periods", overruns_per_1000);
      const int64_t judged = col.last_received - std::max<int64_t>(col.first_received, 0);
      const int64_t unanswered = judged - (col.last_used - col.first_used);
      j.kv("controller_states_judged_in_window", judged);
      j.kv("controller_states_unanswered_per_1000", judged > 0 ? 1000.0 * double(unanswered) / double(judged) : 0.0);
      j.kv("lcm_threads_promoted_to_fifo", promoted);
      if (o.plant_priority > 0) j.kv("plant_threads_at_priority", o.plant_priority).kv("plant_threads_moved", plant_threads_moved);
      j.kv("controller_fifo_granted", ctl_log.find("SCHED_FIFO not permitted") == std::string::npos);
      j.kv("controller_mlockall_granted", ctl_log.find("mlockall not permitted") == std::string::npos);
      if (cy.ok) {
        write_us(j, "cyclictest", cy.s);
        j.kv("cyclictest_histogram_overflows", cy.overflows);
        // cyclictest's wake-ups late by a whole interval: what an overrun is to the controller
        const double cy_late = cy.s.n > 0 ? 1000.0 * double(cy.late_by_interval) / double(cy.s.n) : 0.0;
        j.kv("cyclictest_late_by_an_interval_per_1000", cy_late);
        if (cy_late > 0)
          j.kv("ratio_overruns_over_cyclictest_late", overruns_per_1000 / cy_late);
        else
          j.null("ratio_overruns_over_cyclictest_late");
        write_ratios(j, "ratio_controller_over_cyclictest", sd, cy.s);
      } else {
        j.null("cyclictest").kv("cyclictest_error", cy.error);
      }
      j.begin_object("controller_loop_allocations");
      if (alloc_ok)
        j.kv("main_thread", int64_t(snaps[1].main - snaps[0].main))
            .kv("other_threads", int64_t(snaps[1].other - snaps[0].other))
            .kv("window_s", window)
            .kv("ok", true);
      else
        j.kv("ok", false).kv("error", "no allocation snapshots");
      j.end_object();
      j.end_object();
    }
    j.end_array();
    j.kv("ok", true);
  } catch (const std::exception& e) {
    for (Child& c : kids) stop(c);
    if (lcm) lcm_destroy(lcm);
    j.close_to(depth);
    j.kv("ok", false).kv("error", e.what());
  }
  j.end_object();
}

}  // namespace hdrac::bench
