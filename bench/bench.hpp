// hdrac-bench: the sections of the benchmark report and what they share.
#pragma once

#include <cstdint>
#include <string>

#include "json.hpp"

namespace hdrac::bench {

struct Options {
  bool quick = false;
  std::string source_dir;   // the repository (scenarios/, robot/, tests/netns-run)
  std::string bin_dir;      // where hdrac-controller, hdrac-plant, hdrac-replay live (beside hdrac-bench)
  std::string lib_dir;      // where libhdrac_alloc_shim.so lives
  std::string work_dir;     // scratch files (logs), removed at the end unless --keep
  std::string lcm_url;      // inside the private network namespace
  int64_t ticks = 100000;   // controller ticks per scheme x form x task (and as many for the peer)
  int configs = 2000;       // distinct configurations the ticks cycle through
  int64_t round_trips = 10000;
  double jitter_seconds = 10;  // per rate, and as long for cyclictest
  double scaling_seconds = 5;  // section scaling: the window per pair count
  int rt_priority = 80;
  std::string scenario = "scenarios/example2.yaml";
  // Experiment (--promote-lcm-threads, with --transport lcm): in section jitter, move the daemons' other
  // threads (LCM's receive thread, created before setup_realtime and so left SCHED_OTHER) to SCHED_FIFO at
  // rt_priority.
  bool promote_lcm_threads = false;
  // Experiment (--plant-priority P): in section jitter, every thread of hdrac-plant --realtime is moved to
  // SCHED_FIFO P (0: left as the plant sets itself).
  int plant_priority = 0;
  // Section lockstep: the logger tools/hdrac launch runs (--logger hdrac|lcm-logger; default hdrac).
  std::string logger = "hdrac";
  // The daemons' and the launcher's --transport (udpm, the default, or lcm: stock LCM on both sides).
  std::string transport = "udpm";
};

// Each writes one member object of the report (its key included). Failures inside a section are written
// as {"ok": false, "error": "..."} in that section, so the document always has every section.
void section_tick(const Options& o, Json& j);
void section_round_trip(const Options& o, Json& j);
void section_lockstep(const Options& o, Json& j);  // lockstep speed, replay throughput, daemon memory
void section_engines(const Options& o, Json& j);   // ODE and MuJoCo: simulated s per wall s, alone and in lockstep
void section_jitter(const Options& o, Json& j);
void section_scaling(const Options& o, Json& j);  // N real-time pairs on one host beside cyclictest
void write_machine(Json& j);
// Hidden mode --count-ticks SPEC N: N controller ticks of one case (spec hdrac|kdl:SCHEME:VARIANT:TASK, or
// node:KIND, the controller node's tick with a trajectory_tick kind or step_position, step_pose), the only code
// bench/instructions.py counts under callgrind. Prints the tick count and a checksum.
int count_ticks_main(const std::string& source_dir, const std::string& spec, int64_t n);

// The ns percentile of the tick of one configuration (filled by section_tick) for other sections' baselines.
struct TickReference {
  bool valid = false;
  double hdrac_dddlsm_position_p50_ns = 0;   // HDRAC, dddlsm, position: example 2's controller
};
extern TickReference g_tick_reference;

// Figures of section round_trip that section lockstep uses as baselines.
struct RoundTripReference {
  bool valid = false;
  double raw_p50_ns = 0;  // raw LCM ping-pong
  long pong_rss_kb = 0;   // peak RSS of the bare LCM responder
};
extern RoundTripReference g_rtt_reference;

}  // namespace hdrac::bench
