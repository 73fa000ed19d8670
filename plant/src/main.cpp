// hdrac-plant: the scenario's arm (6 or 7 joints, from its URDF) in ODE or MuJoCo (--engine, plant.engine)
// behind the same LCM messages as the real arm.
//
//   --lockstep (default): publish state k, wait for the command whose state_seq is k, integrate one control
//     period, publish k+1; utime is simulation time from 0. No answer within plant.lockstep_timeout wall
//     seconds: state k again (FLAG_RESEND), at most plant.lockstep_resends times, then FLAG_FAULT, exit 3.
//   --realtime: a fixed-rate loop on absolute deadlines; each period applies the newest valid command (zero-
//     order hold); a command older than plant.stale_periods periods is stale: the brake holds the joints
//     (FLAG_BRAKING) until fresh commands come. Before the first command the brake holds the start pose.
// --duration S ends the run from inside: lockstep, states 0..N (N = round(S / period)) are published and
//   the plant exits once the command answering state N has arrived (it is validated and counted, not
//   integrated), so two runs of a scenario carry the same messages; real time, at the first period that
//   ends S wall seconds or more after the first state.
// --print-config: the effective configuration as JSON (what HDRAC_CONFIG carries), then exit 0.
// Exit: 0 on SIGINT/SIGTERM or --duration reached, 2 on bad arguments/configuration, 1 when LCM cannot be
// opened, 3 on a fault (lockstep timeout, ODE failure).
#include <time.h>

#include <hdrac/channels.hpp>
#include <hdrac/runtime/bus.hpp>
#include <hdrac/runtime/cli.hpp>
#include <hdrac/runtime/clock.hpp>
#include <hdrac/config/config_io.hpp>
#include <hdrac/config/config_schema.hpp>
#include <hdrac/runtime/joint_codec.hpp>
#include <hdrac/runtime/rate_loop.hpp>
#include <hdrac/runtime/realtime.hpp>
#include <hdrac/runtime/shutdown.hpp>
#include <hdrac/config_t.hpp>
#include <hdrac/joint_state_t.hpp>
#include <hdrac/plant_status_t.hpp>

#include <cmath>
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string>

#include "hdrac/plant/plant.hpp"
#include "hdrac/plant/validate.hpp"

namespace {
using namespace hdrac;
using common::mono_ns;
constexpr const char* kProgram = "hdrac-plant";
using S = hdrac::joint_state_t;

// All the daemon's state for an N-joint arm; everything is allocated in run(), before the loop starts.
template <int N>
struct Daemon {
  using Vec = robot::VecOf<N>;
  common::Mode mode;
  Scenario scenario;
  robot::ModelN<N> model;
  std::unique_ptr<plant::PlantN<N>> plant;
  std::unique_ptr<plant::CommandValidatorN<N>> validator;
  std::unique_ptr<common::Bus> bus;
  common::MessageQueue commands{256, 1024};  // entries of 1 KiB: a 6-joint command is 80 B
  std::string ch_state, ch_command, ch_config, ch_status;
  S state;
  plant_status_t status;
  config_t config;
  int64_t seq = 0;            // seq of the newest published state (its index k)
  int64_t answered = -1;      // newest state answered by an applied command
  int32_t pending_flags = 0;  // FLAG_CMD_REJECTED since the last published state
  int64_t resends = 0, overruns = 0, stale_events = 0, braking_periods = 0, step_ns = 0, max_step_ns = 0;
  int64_t max_lateness_ns = 0;
  double duration = 0;        // --duration: stop after this many (sim or wall) seconds; 0: never
  Vec speed_limit;            // URDF velocity limits, rad/s

  void publish_state(int32_t flags, int64_t utime) {
    state.utime = utime;
    state.seq = seq;
    for (int i = 0; i < N; ++i) {
      state.position[size_t(i)] = plant->q()[i];
      state.velocity[size_t(i)] = plant->qd()[i];
      state.torque_applied[size_t(i)] = plant->torque_applied()[i];
    }
    state.flags = flags;
    validator->record_state(seq, utime);
    bus->publish(ch_state, state);
    const plant::CommandCounters& c = validator->counters();
    status.utime = utime;
    status.seq = seq;
    status.flags = flags;
    status.commands_received = c.received;
    status.commands_applied = c.applied;
    status.duplicates = c.duplicates;
    status.rejected = c.rejected();
    status.rejected_undecodable = c.undecodable;
    status.rejected_num_joints = c.num_joints;
    status.rejected_non_finite = c.non_finite;
    status.rejected_seq = c.bad_seq;
    status.rejected_over_limit = c.over_limit;
    status.rejected_utime = c.bad_utime;
    status.publish_errors = bus->publish_errors();
    status.clipped = c.clipped;
    status.dropped = commands.dropped_full() + commands.dropped_oversize();
    status.resends = resends;
    status.overruns = overruns;
    status.stale_events = stale_events;
    status.braking_periods = braking_periods;
    // Wall-clock figures only in real time: in lockstep every hdrac channel but HDRAC_TIMING is
    // byte-identical across runs (README).
    const bool rt = mode == common::Mode::Realtime;
    status.step_ns = rt ? step_ns : 0;
    status.max_step_ns = rt ? max_step_ns : 0;
    status.max_lateness_ns = rt ? max_lateness_ns : 0;
    status.joint_separation = plant->world().joint_separation();
    status.limit_hits = plant->limit_hits_total();
    for (int i = 0; i < 7; ++i) status.joint_limit_hits[i] = i < N ? plant->limit_hits()[i] : 0;
    bus->publish(ch_status, status);
  }

  void publish_config(int64_t utime) {
    config.utime = utime;
    bus->publish(ch_config, config);
  }

  // False on a failure of the engine or a diverging simulation (a joint beyond 100x its speed limit: an unstable
  // controller under ideal actuators), which the caller reports as a fault before ODE itself would abort.
  bool integrate(const Vec& tau, bool brake) {
    const int64_t t0 = mono_ns();
    bool ok = plant->step_period(tau, brake);
    for (int i = 0; i < N; ++i)
      if (!(std::abs(plant->qd()[i]) <= 100 * speed_limit[i])) ok = false;
    step_ns = mono_ns() - t0;
    if (step_ns > max_step_ns) max_step_ns = step_ns;
    if (brake) ++braking_periods;
    ++seq;
    return ok;
  }

  static constexpr const char* kDiverged =
      "the simulation failed or diverged (an error of the physics engine, or a joint beyond 100x its speed limit)";

  int fault(const char* what, int64_t utime) {
    publish_state(S::FLAG_FAULT | pending_flags, utime);
    std::fprintf(stderr, "%s: fault: %s; stopping\n", kProgram, what);
    return 3;
  }

  int run_lockstep();
  int run_realtime();
};

template <int N>
int Daemon<N>::run_lockstep() {
  const int64_t timeout_ns = std::llround(scenario.plant.lockstep_timeout * 1e9);
  int64_t next_config_utime = 1000000;  // HDRAC_CONFIG once a simulated second
  const int64_t max_k = duration > 0 ? std::llround(duration / plant->period()) : -1;
  publish_config(0);
  bus->filter_received();  // only the controller's commands wake the loop now (best effort)
  publish_state(0, 0);
  int32_t next_flags = 0;
  int resends_here = 0;
  int64_t deadline = mono_ns() + timeout_ns;
  const double max_rate = scenario.plant.lockstep_max_rate;
  const int64_t pace_ns = max_rate > 0 ? std::llround(1e9 / max_rate) : 0, pace_start = mono_ns();
  Vec tau;
  while (!common::stop_requested()) {
    bus->handle_until(deadline, commands.depth() - commands.pending());
    bool have = false, clipped = false;
    common::Received rx;
    while (commands.pop(rx)) {
      Vec t;
      bool c = false;
      const plant::Verdict v = validator->check(rx, seq, answered, t, c);
      if (v == plant::Verdict::Apply) {
        if (validator->last().state_seq == seq && !have) {
          have = true;
          tau = t;
          clipped = c;
          answered = seq;
        }
      } else if (v != plant::Verdict::Duplicate) {
        pending_flags |= S::FLAG_CMD_REJECTED;
      }
    }
    if (have) {
      if (max_k >= 0 && seq >= max_k) return 0;  // the last state is answered: the run is over
      if (!integrate(tau, false)) return fault(kDiverged, plant->utime());
      next_flags = (clipped ? S::FLAG_TORQUE_CLIPPED : 0) | pending_flags;
      pending_flags = 0;
      if (pace_ns > 0) {  // plant.lockstep_max_rate: wait for this state's slot on the wall clock
        const timespec ts = common::to_timespec(pace_start + (seq + 1) * pace_ns);
        while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR && !common::stop_requested()) {
        }
      }
      publish_state(next_flags, plant->utime());
      if (plant->utime() >= next_config_utime) {
        publish_config(plant->utime());
        next_config_utime += 1000000;
      }
      resends_here = 0;
      deadline = mono_ns() + timeout_ns;
      continue;
    }
    if (mono_ns() >= deadline) {
      if (resends_here >= scenario.plant.lockstep_resends) {
        char what[160];
        std::snprintf(what, sizeof what, "no valid command for state %lld after %d resends (%.3g s each)",
                      (long long)seq, resends_here, scenario.plant.lockstep_timeout);
        return fault(what, plant->utime());
      }
      ++resends_here;
      ++resends;
      publish_state(next_flags | S::FLAG_RESEND | pending_flags, plant->utime());
      pending_flags = 0;
      deadline = mono_ns() + timeout_ns;
    }
  }
  return 0;
}

template <int N>
int Daemon<N>::run_realtime() {
  const int64_t period_ns = std::llround(plant->period() * 1e9);
  common::RateLoop loop(period_ns);
  const int stale = scenario.plant.stale_periods;
  publish_config(common::wall_utime());
  bus->filter_received();
  int64_t next_config = mono_ns() + common::kNsPerSec;
  const int64_t t_end = duration > 0 ? mono_ns() + std::llround(duration * 1e9) : INT64_MAX;
  Vec tau = Vec::Zero();
  bool have = false, clipped = false, braking = true;
  publish_state(S::FLAG_BRAKING, common::wall_utime());
  loop.start();
  while (!common::stop_requested()) {
    // Serve commands until shortly before the deadline (the rest is slept), keeping the newest valid one
    // (zero-order hold); what arrives in the last stretch is read after the wake-up.
    auto drain = [&]() {
      common::Received rx;
      while (commands.pop(rx)) {
        Vec t;
        bool c = false;
        const plant::Verdict v = validator->check(rx, seq, answered, t, c);
        if (v == plant::Verdict::Apply) {
          tau = t;
          clipped = c;
          have = true;
          answered = validator->last().state_seq;
        } else if (v != plant::Verdict::Duplicate) {
          pending_flags |= S::FLAG_CMD_REJECTED;
        }
      }
    };
    while (mono_ns() < loop.serve_until_ns() && !common::stop_requested()) {
      if (bus->handle_until(loop.serve_until_ns(), commands.depth() - commands.pending()) > 0) drain();
    }
    const common::RateLoop::Tick tick = loop.wait();
    if (tick.interrupted) continue;
    drain();
    for (int r = 0; r < 4 && bus->handle_pending(commands.depth() - commands.pending()) > 0; ++r) drain();
    overruns = loop.overruns();
    max_lateness_ns = loop.max_lateness_ns();
    // The command answering state `answered` is seq - answered periods old.
    const bool fresh = have && seq - answered <= stale;
    if (!fresh && !braking) ++stale_events;
    braking = !fresh;
    if (!integrate(tau, braking)) return fault(kDiverged, common::wall_utime());
    const int32_t flags = (braking ? S::FLAG_BRAKING : 0) | (!braking && clipped ? S::FLAG_TORQUE_CLIPPED : 0) | pending_flags;
    pending_flags = 0;
    publish_state(flags, common::wall_utime());
    const int64_t now = mono_ns();
    if (now >= next_config) {
      publish_config(common::wall_utime());
      next_config += common::kNsPerSec;
      if (next_config <= now) next_config = now + common::kNsPerSec;
    }
    if (now >= t_end) return 0;
  }
  return 0;
}

template <int N>
int run(const common::CommonOptions& opt, common::Mode mode, double duration, Scenario scenario);

}  // namespace

int main(int argc, char** argv) {
  std::vector<common::CliOption> extra = {
      {"--duration", "S", "end the run: lockstep, once the state at utime S (nearest) is answered; real time,\n"
                          "                          S wall seconds after the first state; exit 0 (default 0: run until signalled)", "", false},
      {"--engine", "ode|mujoco", "the physics engine (plant.engine; default ode)", "", false},
  };
  common::CommonOptions opt;
  std::string err;
  if (!common::parse_cli(argc, argv, opt, err, &extra)) common::exit_usage_error(kProgram, err);
  if (opt.print_schema) {
    std::fputs(schema_json().c_str(), stdout);
    return 0;
  }
  if (opt.help) {
    std::fputs(common::usage(kProgram,
                             "The scenario's arm (its robot: URDF, 6 or 7 joints) in ODE or MuJoCo over LCM: publishes HDRAC_STATE,\n"
                             "applies HDRAC_COMMAND, publishes HDRAC_PLANT_STATUS after each state and HDRAC_CONFIG at\n"
                             "start and once a second.\n"
                             "Reads the plant:, initial: and disturbance: blocks of the scenario (default: lockstep).",
                             &extra)
                   .c_str(),
               stdout);
    return 0;
  }
  common::Mode mode = opt.mode == common::Mode::Realtime ? common::Mode::Realtime : common::Mode::Lockstep;
  double duration = 0;
  if (extra[0].given) {
    char* end = nullptr;
    duration = std::strtod(extra[0].value.c_str(), &end);
    if (end == extra[0].value.c_str() || *end || !(duration >= 0) || !std::isfinite(duration))
      common::exit_usage_error(kProgram, "--duration wants seconds >= 0, got '" + extra[0].value + "'");
  }
  if (extra[1].given) opt.sets.push_back("plant.engine=" + extra[1].value);
  Scenario scenario;
  int dof = 0;
  try {
    scenario = opt.config_file.empty() ? parse_scenario("{}", "<defaults>", opt.sets)
                                       : load_scenario(opt.config_file, opt.sets);
    if (mode != common::Mode::Realtime) apply_lockstep(scenario);
    dof = robot::urdf_dof(scenario.robot_path, scenario.tool_link);
  } catch (const std::exception& e) {
    common::exit_usage_error(kProgram, e.what());
  }
  if (dof == 7) return run<7>(opt, mode, duration, std::move(scenario));
  return run<6>(opt, mode, duration, std::move(scenario));  // 6, or the model loader's error
}

namespace {

template <int N>
int run(const common::CommonOptions& opt, common::Mode mode, double duration, Scenario scenario) {
  Daemon<N> d;
  d.mode = mode;
  d.duration = duration;
  d.scenario = std::move(scenario);
  try {
    d.model = robot::ModelN<N>::load(d.scenario.robot_path, d.scenario.tool_link);
    d.plant = std::make_unique<plant::PlantN<N>>(d.model, d.scenario);
  } catch (const std::exception& e) {
    common::exit_usage_error(kProgram, e.what());
  }
  if (opt.print_config) {
    std::printf("%s\n", to_json(d.scenario).c_str());
    return 0;
  }
  const PlantConfig& pc = d.scenario.plant;
  for (int i = 0; i < N; ++i) {  // a joint without a velocity limit (+inf) is judged at 10 rad/s
    const double v = d.model.joints[size_t(i)].velocity;
    d.speed_limit[i] = std::isfinite(v) && v > 0 ? v : 10.0;
  }
  d.validator = std::make_unique<plant::CommandValidatorN<N>>(d.plant->limits(), pc.enforce_torque_limits, pc.reject_over_limit);
  // Before the bus: its buffers are locked with the rest, and the loop reads its socket at SCHED_FIFO from the
  // first packet.
  if (d.mode == common::Mode::Realtime) common::setup_realtime(kProgram);
  try {
    d.bus = std::make_unique<common::Bus>(opt.lcm_url, opt.channel_prefix, opt.transport);
    d.ch_state = d.bus->channel(channels::kState);
    d.ch_command = d.bus->channel(channels::kCommand);
    d.ch_config = d.bus->channel(channels::kConfig);
    d.ch_status = d.bus->channel(channels::kPlantStatus);
    d.bus->subscribe(channels::kCommand, d.commands);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: error: %s\n", kProgram, e.what());
    return 1;
  }
  common::prepare(d.state, N);
  d.status.mode = common::to_string(d.mode);
  d.config.source = "plant";
  // the engine's version beside its name (an ODE run's config names neither)
  d.config.text = d.scenario.plant.engine != "ode" ? to_json(d.scenario, d.plant->world().engine_version())
                                                    : to_json(d.scenario);
  common::install_stop_handlers();
  std::fprintf(stderr, "%s: %s %s, %s, period %g ms, physics step %g ms (%d per period), %s%s\n", kProgram,
               d.plant->world().engine_name().c_str(), d.plant->world().engine_version().c_str(),
               common::to_string(d.mode), d.plant->period() * 1e3, d.plant->period() / d.plant->substeps() * 1e3,
               d.plant->substeps(), d.bus->url().c_str(),
               opt.channel_prefix.empty() ? "" : (", prefix " + opt.channel_prefix).c_str());
  const int rc = d.mode == common::Mode::Realtime ? d.run_realtime() : d.run_lockstep();
  std::string hits;
  if (pc.enforce_position_limits) {
    hits = ", " + std::to_string(d.plant->limit_hits_total()) + " joint-limit hits (";
    for (int i = 0; i < N; ++i) hits += (i ? " " : "") + std::to_string(d.plant->limit_hits()[i]);
    hits += ")";
  }
  std::fprintf(stderr, "%s: %s after %lld states (seq 0..%lld), %lld resends, %lld overruns%s\n", kProgram,
               rc == 0 ? "done" : "stopped", (long long)d.seq + 1, (long long)d.seq, (long long)d.resends,
               (long long)d.overruns, hits.c_str());
  return rc;
}

}  // namespace
