// hdrac-bench: the benchmarks as one JSON document (stdout, or -o FILE). Every figure comes with
// a baseline measured in the same run (a peer library, raw LCM, cyclictest, a physical bound) and the
// ratio. All LCM traffic runs inside a private network namespace: when not already in one, the program
// re-executes itself through tests/netns-run.
#include <fcntl.h>
#include <limits.h>
#include <stdlib.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cstdio>
#include <cstring>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include <hdrac/runtime/clock.hpp>

#include "bench.hpp"
#include "lcm_util.hpp"

using namespace hdrac::bench;

namespace {

const char* kProgram = "hdrac-bench";
const char* kSections[] = {"tick", "round_trip", "lockstep", "engines", "jitter", "scaling"};

void usage() {
  std::printf(
      "usage: %s [-o FILE] [--quick] [--only SECTION[,SECTION...]] [--ticks N] [--round-trips N]\n"
      "       [--jitter-seconds S] [--scaling-seconds S] [--priority P] [--keep DIR] [--promote-lcm-threads]\n"
      "       [--logger hdrac|lcm-logger] [--plant-priority P] [--transport udpm|lcm]\n"
      "The hdrac benchmarks, one JSON document on stdout (or in FILE):\n"
      "  tick        controller tick of every scheme x form x task vs the same tick on Orocos KDL,\n"
      "              allocation count around the tick (must be 0)\n"
      "  round_trip  state -> command through hdrac-controller (lockstep) vs raw LCM and bare UDP ping-pongs\n"
      "  lockstep    example 2 through hdrac-plant + hdrac-controller: simulated s per wall s and where the\n"
      "              time goes; hdrac-replay throughput on the recorded log; peak RSS and heap allocations\n"
      "              of each daemon's steady-state loop\n"
      "  engines     ODE and MuJoCo: simulated s per wall s of each engine alone (no LCM) and in lockstep\n"
      "              through both daemons, in the same run\n"
      "  jitter      wake-up lateness of the controller's real-time loop at 1 and 4 kHz vs cyclictest\n"
      "  scaling     N = 1, 2, 4, 8 real-time controller/plant pairs at 1 kHz (own --channel-prefix each):\n"
      "              missed periods and lateness per pair, cyclictest beside them\n"
      "--transport udpm|lcm: the daemons' and the launcher's transport (default udpm; lcm: stock LCM).\n"
      "--promote-lcm-threads: an experiment for section jitter, with --transport lcm: the daemons' LCM\n"
      "receive threads (left SCHED_OTHER by setup_realtime) are moved to SCHED_FIFO at the same priority.\n"
      "--plant-priority P: an experiment for section jitter: every thread of hdrac-plant --realtime is moved\n"
      "to SCHED_FIFO P (e.g. below the controller's).\n"
      "--logger hdrac|lcm-logger: the logger of section lockstep (tools/hdrac launch --logger; default hdrac).\n"
      "--quick: short runs of every section (tests). Default: about 3 minutes. LCM runs in a private\n"
      "network namespace (tests/netns-run). SCHED_FIFO and mlockall need root or CAP_SYS_NICE/IPC_LOCK.\n",
      kProgram);
}

std::string dir_of(const std::string& p) {
  const size_t s = p.rfind('/');
  return s == std::string::npos ? "." : p.substr(0, s);
}

std::string self_exe() {
  char buf[PATH_MAX];
  const ssize_t n = readlink("/proc/self/exe", buf, sizeof buf - 1);
  if (n <= 0) return "";
  buf[n] = 0;
  return buf;
}

[[noreturn]] void die_usage(const std::string& why) {
  std::fprintf(stderr, "%s: error: %s (try --help)\n", kProgram, why.c_str());
  std::exit(2);
}

}  // namespace

int main(int argc, char** argv) {
  // Hidden mode: the raw LCM responder of the round-trip baseline (started by the bench itself).
  if (argc == 6 && std::strcmp(argv[1], "--pong") == 0) return pong_main(argv[2], argv[3], argv[4], std::atoi(argv[5]));
  if (argc == 4 && std::strcmp(argv[1], "--udp-pong") == 0) return udp_pong_main(argv[2], std::atoi(argv[3]));
  // Hidden mode: the ticks of section instructions (bench/instructions.py runs it under callgrind).
  if (argc == 4 && std::strcmp(argv[1], "--count-ticks") == 0)
    return count_ticks_main(HDRAC_SOURCE_DIR, argv[2], std::atoll(argv[3]));
  Options o;
  std::string out_file, keep_dir;
  std::set<std::string> only;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) die_usage(a + " needs a value");
      return argv[++i];
    };
    auto number = [&](const std::string& v) {
      char* end = nullptr;
      const double x = std::strtod(v.c_str(), &end);
      if (end == v.c_str() || *end || !(x > 0)) die_usage(a + " wants a positive number, got '" + v + "'");
      return x;
    };
    if (a == "-h" || a == "--help") {
      usage();
      return 0;
    } else if (a == "-o" || a == "--output") {
      out_file = value();
    } else if (a == "--quick") {
      o.quick = true;
    } else if (a == "--only") {
      std::stringstream s(value());
      std::string x;
      while (std::getline(s, x, ',')) {
        bool known = false;
        for (const char* k : kSections) known = known || x == k;
        if (!known) die_usage("unknown section '" + x + "'");
        only.insert(x);
      }
    } else if (a == "--ticks") {
      o.ticks = int64_t(number(value()));
    } else if (a == "--round-trips") {
      o.round_trips = int64_t(number(value()));
    } else if (a == "--jitter-seconds") {
      o.jitter_seconds = number(value());
    } else if (a == "--scaling-seconds") {
      o.scaling_seconds = number(value());
    } else if (a == "--priority") {
      o.rt_priority = int(number(value()));
    } else if (a == "--logger") {
      o.logger = value();
      if (o.logger != "hdrac" && o.logger != "lcm-logger") die_usage("--logger wants hdrac or lcm-logger");
    } else if (a == "--plant-priority") {
      o.plant_priority = int(number(value()));
    } else if (a == "--transport") {
      o.transport = value();
      if (o.transport != "udpm" && o.transport != "lcm") die_usage("--transport wants udpm or lcm");
    } else if (a == "--promote-lcm-threads") {
      o.promote_lcm_threads = true;
    } else if (a == "--keep") {
      keep_dir = value();
    } else if (a == "--lcm-url") {
      o.lcm_url = value();
    } else {
      die_usage("unknown argument " + a);
    }
  }
  if (o.promote_lcm_threads && o.transport != "lcm")
    die_usage("--promote-lcm-threads moves the daemons' LCM receive threads: it needs --transport lcm (under udpm "
              "the daemons read their socket on their own thread and have none)");
  if (o.quick) {
    o.ticks = std::min<int64_t>(o.ticks, 2000);
    o.configs = 500;
    o.round_trips = std::min<int64_t>(o.round_trips, 300);
    o.jitter_seconds = std::min(o.jitter_seconds, 0.5);
  }
  o.source_dir = HDRAC_SOURCE_DIR;
  const std::string exe = self_exe();
  o.bin_dir = dir_of(exe);
  o.lib_dir = dir_of(o.bin_dir) + "/lib";

  // Into a private network namespace (loopback + multicast route) before any LCM traffic.
  const char* in_ns = std::getenv("HDRAC_IN_NETNS");
  if (!(in_ns && std::strcmp(in_ns, "1") == 0)) {
    const std::string netns = o.source_dir + "/tests/netns-run";
    std::vector<char*> args;
    args.push_back(const_cast<char*>(netns.c_str()));
    args.push_back(const_cast<char*>(exe.c_str()));
    for (int i = 1; i < argc; ++i) args.push_back(argv[i]);
    args.push_back(nullptr);
    std::fflush(stdout);
    execv(netns.c_str(), args.data());
    std::fprintf(stderr, "%s: error: cannot run %s: %s\n", kProgram, netns.c_str(), std::strerror(errno));
    return 1;
  }
  if (o.lcm_url.empty()) o.lcm_url = "udpm://239.255.76.67:7671?ttl=0";

  if (!keep_dir.empty()) {
    o.work_dir = keep_dir;
    mkdir(o.work_dir.c_str(), 0755);
  } else {
    char tmpl[] = "/tmp/hdrac-bench.XXXXXX";
    if (!mkdtemp(tmpl)) {
      std::fprintf(stderr, "%s: error: cannot make a scratch directory: %s\n", kProgram, std::strerror(errno));
      return 1;
    }
    o.work_dir = tmpl;
  }

  auto want = [&](const char* s) { return only.empty() || only.count(s) > 0; };
  const int64_t t0 = hdrac::common::mono_ns();
  Json j;
  j.begin_object();
  j.kv("program", kProgram);
  j.kv("quick", o.quick);
  write_machine(j);
  j.kv("lcm_url", o.lcm_url);
  j.kv("transport", o.transport);
  j.kv("network", "private namespace (tests/netns-run): loopback + 224.0.0.0/4 route only");
  if (want("tick")) {
    std::fprintf(stderr, "%s: controller tick...\n", kProgram);
    section_tick(o, j);
  }
  if (want("round_trip")) {
    std::fprintf(stderr, "%s: LCM round trip...\n", kProgram);
    section_round_trip(o, j);
  }
  if (want("lockstep")) {
    std::fprintf(stderr, "%s: lockstep example 2, replay, memory...\n", kProgram);
    section_lockstep(o, j);
  }
  if (want("engines")) {
    std::fprintf(stderr, "%s: ODE and MuJoCo, alone and in lockstep...\n", kProgram);
    section_engines(o, j);
  }
  if (want("jitter")) {
    std::fprintf(stderr, "%s: real-time loop jitter at 1 and 4 kHz vs cyclictest...\n", kProgram);
    section_jitter(o, j);
  }
  if (want("scaling")) {
    std::fprintf(stderr, "%s: N real-time pairs at 1 kHz beside cyclictest...\n", kProgram);
    section_scaling(o, j);
  }
  j.kv("wall_seconds", double(hdrac::common::mono_ns() - t0) / 1e9);
  j.end_object();

  if (keep_dir.empty()) {
    const std::string cmd = "rm -rf '" + o.work_dir + "'";
    if (std::system(cmd.c_str()) != 0) std::fprintf(stderr, "%s: warning: could not remove %s\n", kProgram, o.work_dir.c_str());
  }
  if (out_file.empty()) {
    std::fputs(j.text().c_str(), stdout);
  } else {
    const std::string d = dir_of(out_file);
    if (d != "." && !d.empty()) mkdir(d.c_str(), 0755);
    FILE* f = std::fopen(out_file.c_str(), "w");
    if (!f || std::fputs(j.text().c_str(), f) < 0 || std::fclose(f) != 0) {
      std::fprintf(stderr, "%s: error: cannot write %s: %s\n", kProgram, out_file.c_str(), std::strerror(errno));
      return 1;
    }
    std::fprintf(stderr, "%s: wrote %s\n", kProgram, out_file.c_str());
  }
  return 0;
}
