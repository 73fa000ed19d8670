// Section "scaling": N controller/plant pairs on one host, each pair on its own --channel-prefix (P1_ ...
// PN_), all --realtime at 1 kHz (SCHED_FIFO 80 and mlockall each, by setup_realtime), N = 1, 2, 4, 8, with
// cyclictest (one thread, SCHED_FIFO 80, 1000 us, mlockall) running beside them for the same window. Per N:
// each controller's wake-up lateness (HDRAC_TIMING.lateness_ns) and its missed periods (the growth of
// HDRAC_TIMING.overruns over the window), and the same window's cyclictest figures: where the host stops
// keeping N loops at 1 kHz is where the missed periods and the lateness p99 leave cyclictest's behind.
#include <lcm/lcm.h>
#include <poll.h>

#include <algorithm>
#include <cstring>
#include <sstream>
#include <stdexcept>

#include <hdrac/channels.hpp>
#include <hdrac/runtime/clock.hpp>
#include <hdrac/controller_timing_t.hpp>

#include "bench.hpp"
#include "lcm_util.hpp"
#include "stats.hpp"

namespace hdrac::bench {

namespace {

using common::mono_ns;

struct PairTiming {
  std::vector<int64_t> lateness;
  int64_t first_overruns = -1, last_overruns = 0, ticks = 0;
};

struct Collect {
  bool on = false;
  std::vector<PairTiming> pairs;
};

// Channel "P<i>_HDRAC_TIMING": pair i (1-based).
void on_timing(const lcm_recv_buf_t* rbuf, const char* channel, void* user) {
  auto* c = static_cast<Collect*>(user);
  if (channel[0] != 'P') return;
  const int i = std::atoi(channel + 1);
  if (i < 1 || i > int(c->pairs.size())) return;
  controller_timing_t t;
  if (t.decode(rbuf->data, 0, int(rbuf->data_size)) != int(rbuf->data_size)) return;
  PairTiming& p = c->pairs[size_t(i - 1)];
  ++p.ticks;
  if (!c->on) return;
  p.lateness.push_back(t.lateness_ns);
  if (p.first_overruns < 0) p.first_overruns = t.overruns;
  p.last_overruns = t.overruns;
}

// cyclictest -q output: the summary line "T: 0 (...) P:80 I:1000 C:   N Min: a Act: b Avg: c Max: d" and,
// with -h, the histogram file; here the histogram's p99 and the summary's max.
bool cyclictest_figures(const std::string& hist, double& p50_us, double& p99_us, double& max_us, int64_t& n) {
  std::stringstream f(read_file(hist));
  std::string line;
  std::vector<std::pair<int64_t, int64_t>> buckets;
  int64_t total = 0;
  max_us = -1;
  while (std::getline(f, line)) {
    long long b = 0, k = 0;
    if (line.rfind("# Max Latencies:", 0) == 0) max_us = double(std::atoll(line.c_str() + 16));
    else if (!line.empty() && line[0] != '#' && std::sscanf(line.c_str(), "%lld %lld", &b, &k) == 2 && k > 0) {
      buckets.push_back({b, k});
      total += k;
    }
  }
  if (total == 0) return false;
  auto pct = [&](double p) {
    const int64_t want = int64_t(std::ceil(p * double(total)));
    int64_t acc = 0;
    for (auto& bk : buckets) {
      acc += bk.second;
      if (acc >= want) return double(bk.first);
    }
    return double(buckets.back().first);
  };
  p50_us = pct(0.5);
  p99_us = pct(0.99);
  n = total;
  return true;
}

}  // namespace

void section_scaling(const Options& o, Json& j) {
  j.begin_object("scaling");
  const int depth = j.depth();
  std::vector<Child> kids;
  lcm_t* lcm = nullptr;
  try {
    const std::string scenario = o.source_dir + "/" + o.scenario;
    const double window = o.quick ? 0.5 : o.scaling_seconds, warm = o.quick ? 0.3 : 1.0;
    j.kv("what", "N controller/plant pairs --realtime at 1 kHz, each on its own --channel-prefix, cyclictest "
                 "(-t1 -p 80 -i 1000 -m) beside them in the same window; per pair the wake-up lateness "
                 "(HDRAC_TIMING.lateness_ns) and the missed periods (HDRAC_TIMING.overruns over the window)");
    j.kv("window_s", window).kv("rate_hz", 1000);
    j.begin_array("pairs");
    for (const int n : {1, 2, 4, 8}) {
      lcm = lcm_create(o.lcm_url.c_str());
      if (!lcm) throw std::runtime_error("cannot open LCM on " + o.lcm_url);
      Collect col;
      col.pairs.resize(size_t(n));
      lcm_subscription_t* sub = lcm_subscribe(lcm, (std::string("P[0-9]+_") + hdrac::channels::kTiming).c_str(), on_timing, &col);
      lcm_subscription_set_queue_capacity(sub, 50000);
      kids.clear();
      for (int i = 1; i <= n; ++i) {
        const std::string prefix = "P" + std::to_string(i) + "_", tag = std::to_string(n) + "-" + std::to_string(i);
        kids.push_back(spawn("hdrac-controller",
                             {o.bin_dir + "/hdrac-controller", "--realtime", "--config", scenario, "--set",
                              "controller.period=0.001", "--lcm-url", o.lcm_url, "--channel-prefix", prefix,
                              "--transport", o.transport},
                             o.work_dir + "/scaling-controller-" + tag + ".log"));
        kids.push_back(spawn("hdrac-plant",
                             {o.bin_dir + "/hdrac-plant", "--realtime", "--config", scenario, "--set",
                              "controller.period=0.001", "--lcm-url", o.lcm_url, "--channel-prefix", prefix,
                              "--transport", o.transport},
                             o.work_dir + "/scaling-plant-" + tag + ".log"));
      }
      const int fd = lcm_get_fileno(lcm);
      auto serve_until = [&](int64_t t_end) {
        while (mono_ns() < t_end) {
          for (Child& k : kids)
            if (poll_exit(k)) throw std::runtime_error(k.name + " --realtime died (N = " + std::to_string(n) + "): " + how_ended(k) + " " + log_tail(k));
          pollfd p{fd, POLLIN, 0};
          if (poll(&p, 1, 5) > 0) lcm_handle(lcm);
        }
      };
      // until every pair has answered (8 pairs take a while to start on two cores; 10 s at most), then warm up
      const int64_t started_by = mono_ns() + 10'000'000'000;
      const auto all_up = [&] {
        for (const PairTiming& p : col.pairs)
          if (p.ticks == 0) return false;
        return true;
      };
      while (!all_up() && mono_ns() < started_by) serve_until(mono_ns() + 50'000'000);
      j.begin_object();
      j.kv("n", n).kv("all_pairs_answering_before_window", all_up());
      serve_until(mono_ns() + int64_t(warm * 1e9));
      // cyclictest for the window, beside the pairs (started here, read when it ends)
      const std::string hist = o.work_dir + "/scaling-cyclictest-" + std::to_string(n) + ".hist";
      Child cy = spawn("cyclictest",
                       {"/usr/bin/cyclictest", "-q", "-m", "-t1", "-p", std::to_string(o.rt_priority), "--policy=fifo",
                        "-i", "1000", "-l", std::to_string(int64_t(std::llround(window * 1000))), "-h", "20000",
                        "--histfile=" + hist, "--default-system"},
                       o.work_dir + "/scaling-cyclictest-" + std::to_string(n) + ".log");
      col.on = true;
      const int64_t t0 = mono_ns();
      serve_until(t0 + int64_t(window * 1e9));
      col.on = false;
      const double got = double(mono_ns() - t0) / 1e9;
      const int64_t cy_end = mono_ns() + 3'000'000'000;
      while (!poll_exit(cy) && mono_ns() < cy_end) {
        pollfd p{fd, POLLIN, 0};
        if (poll(&p, 1, 5) > 0) lcm_handle(lcm);
      }
      for (Child& k : kids) stop(k);
      stop(cy);
      kids.clear();
      lcm_destroy(lcm);
      lcm = nullptr;

      std::vector<int64_t> all;
      int64_t missed = 0, reported = 0, worst_missed = 0;
      double worst_p99 = 0;
      j.begin_array("per_pair");
      for (int i = 0; i < n; ++i) {
        const PairTiming& p = col.pairs[size_t(i)];
        const Summary s = summarize(p.lateness);
        const int64_t m = p.first_overruns >= 0 ? p.last_overruns - p.first_overruns : 0;
        missed += m;
        worst_missed = std::max(worst_missed, m);
        reported += int64_t(p.lateness.size());
        worst_p99 = std::max(worst_p99, s.p99 / 1e3);
        all.insert(all.end(), p.lateness.begin(), p.lateness.end());
        j.begin_object().kv("prefix", "P" + std::to_string(i + 1) + "_").kv("ticks_reported", int64_t(p.lateness.size()));
        j.kv("missed_periods", m);
        write_us(j, "lateness", s);
        j.end_object();
      }
      j.end_array();
      j.kv("periods_in_window_per_pair", int64_t(std::llround(got * 1000)));
      j.kv("missed_periods_total", missed).kv("missed_periods_worst_pair", worst_missed);
      j.kv("ticks_reported_total", reported);
      write_us(j, "lateness_all_pairs", summarize(all));
      j.kv("lateness_p99_worst_pair_us", worst_p99);
      double c50 = 0, c99 = 0, cmax = 0;
      int64_t cn = 0;
      if (cyclictest_figures(hist, c50, c99, cmax, cn)) {
        j.begin_object("cyclictest_beside").kv("loops", cn).kv("p50_us", c50).kv("p99_us", c99).kv("max_us", cmax).end_object();
        j.kv("ratio_lateness_p99_worst_pair_over_cyclictest", ratio(worst_p99, c99));
      } else {
        j.null("cyclictest_beside").kv("cyclictest_error", log_tail(cy));
      }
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
