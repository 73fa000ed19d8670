// Every message type of lcmtypes/ decoded from hostile bytes the way hdrac decodes it: states through the
// controller's StateGate (admit_state, and inspect_state on a gate of its own), commands through the
// plant's CommandValidator, targets and configurations through the gate, the statuses through
// common::decode_controller_status and decode_plant_status, the timing message through its own decode().
//
// Input: one byte of settings (bit 0: 7 joints instead of 6; bit 1: real time instead of lockstep; bit 2:
// the validator enforces the effort limits; bit 3: it rejects instead of clipping), then records
// (fuzz_input.hpp): the tag's low 3 bits pick the type (0 state, 1 command, 2 target, 3 config, 4
// controller status, 5 plant status, 6 timing, 7 a new real-time period), its high 5 bits the
// milliseconds that pass before it arrives (an admitted state is taken, as a tick takes it, when that
// count is odd; else the next admitted state supersedes it).
// Properties: the gate's and the validator's counters equal the verdicts they returned, one per packet;
// inspect_state (rules 1-4) and admit_state agree on a packet's content; an admitted state is finite and
// within the plausibility bounds; an applied torque is finite and, enforced, within its limit; an admitted
// target is finite with a unit quaternion.
#include <hdrac/controller_status_t.hpp>
#include <hdrac/controller_timing_t.hpp>
#include <hdrac/plant_status_t.hpp>

#include <cmath>
#include <map>

#include "fuzz_input.hpp"
#include "hdrac/plant/validate.hpp"
#include "hdrac/runtime/joint_codec.hpp"
#include "state_gate.hpp"

namespace {

using hdrac::controller::Verdict;
namespace ctl = hdrac::controller;
namespace plant = hdrac::plant;

bool content_rule(Verdict v) {
  return v == Verdict::Undecodable || v == Verdict::NumJoints || v == Verdict::NonFinite || v == Verdict::OutOfRange;
}

template <int N>
void run(hdrac::fuzz::Records& in, uint8_t settings) {
  ctl::GateConfig gc;
  gc.num_joints = N;
  gc.lockstep = !(settings & 2);
  ctl::StateGate gate(gc), inspector(gc);
  typename plant::CommandValidatorN<N>::Vec limits;
  for (int i = 0; i < N; ++i) limits[i] = 10.0 * (i + 1);
  const bool enforce = settings & 4, reject = settings & 8;
  plant::CommandValidatorN<N> validator(limits, enforce, reject);
  hdrac::joint_state_t inspected;
  hdrac::common::prepare(inspected, N);
  hdrac::cartesian_target_t target;
  hdrac::config_t config;
  hdrac::controller_status_t status;
  hdrac::plant_status_t plant_status;
  hdrac::controller_timing_t timing;

  std::map<Verdict, int64_t> gate_verdicts;
  std::map<plant::Verdict, int64_t> cmd_verdicts;
  int64_t states = 0, targets = 0, targets_used = 0, superseded = 0, used = 0, inspected_n = 0;
  int64_t now_ns = 1'000'000'000, newest = -1, answered = -1;
  uint8_t tag;
  const uint8_t* d;
  int n;
  while (in.next(tag, d, n)) {
    now_ns += int64_t(tag >> 3) * 1'000'000;
    hdrac::common::Received rx;
    rx.data = d;
    rx.size = n;
    rx.recv_mono_ns = now_ns;
    switch (tag & 7) {
      case 0: {
        const Verdict vi = inspector.inspect_state(rx, inspected);
        ++inspected_n;
        const bool had_newest = gate.has_newest();
        const Verdict v = gate.admit_state(rx, now_ns);
        ++states;
        ++gate_verdicts[v];
        if (content_rule(vi)) FUZZ_CHECK(v == vi);
        else FUZZ_CHECK(!content_rule(v));
        if (v != Verdict::Use) break;
        if (had_newest) ++superseded;
        if (!((tag >> 3) & 1)) break;  // held, unused: the next admitted state supersedes it
        const hdrac::joint_state_t* st = gate.take();
        FUZZ_CHECK(st != nullptr);
        ++used;
        FUZZ_CHECK(st->num_joints == N && int(st->position.size()) == N);
        for (int i = 0; i < N; ++i) {
          FUZZ_CHECK(std::abs(st->position[size_t(i)]) <= ctl::kMaxJointAngle);
          FUZZ_CHECK(std::abs(st->velocity[size_t(i)]) <= ctl::kMaxJointRate);
          FUZZ_CHECK(std::abs(st->torque_applied[size_t(i)]) <= ctl::kMaxAppliedTorque);
        }
        FUZZ_CHECK(st->seq >= 0);
        validator.record_state(st->seq, st->utime);
        if (st->seq > newest) newest = st->seq;
        break;
      }
      case 1: {
        typename plant::CommandValidatorN<N>::Vec tau;
        bool clipped = false;
        const plant::Verdict v = validator.check(rx, newest, answered, tau, clipped);
        ++cmd_verdicts[v];
        if (v != plant::Verdict::Apply) {
          FUZZ_CHECK(!clipped);
          break;
        }
        answered = validator.last().state_seq;
        for (int i = 0; i < N; ++i) {
          FUZZ_CHECK(std::isfinite(tau[i]));
          FUZZ_CHECK(std::abs(tau[i]) <= plant::kImplausibleTorque);
          if (enforce) FUZZ_CHECK(std::abs(tau[i]) <= limits[i]);
        }
        FUZZ_CHECK(!clipped || (enforce && !reject));
        break;
      }
      case 2: {
        const Verdict v = gate.admit_target(rx, target);
        ++targets;
        ++gate_verdicts[v];
        if (v != Verdict::Use) break;
        ++targets_used;
        double qn = 0;
        for (int i = 0; i < 3; ++i) FUZZ_CHECK(std::isfinite(target.position[i]));
        for (int i = 0; i < 4; ++i) qn += target.orientation[i] * target.orientation[i];
        FUZZ_CHECK(std::abs(std::sqrt(qn) - 1) <= ctl::kQuaternionTolerance);
        break;
      }
      case 3: {
        const Verdict v = gate.admit_config(rx, config);
        ++gate_verdicts[v];
        if (v == Verdict::Use) FUZZ_CHECK(config.getEncodedSize() == n);
        break;
      }
      case 4:
        if (hdrac::common::decode_controller_status(rx, N, status) == hdrac::common::DecodeResult::Ok) {
          FUZZ_CHECK(status.num_joints == N && int(status.qdd_command.size()) == N);
          FUZZ_CHECK(status.getEncodedSize() == n);
        }
        break;
      case 5:
        if (hdrac::common::decode_plant_status(rx, plant_status) == hdrac::common::DecodeResult::Ok)
          FUZZ_CHECK(plant_status.getEncodedSize() == n);
        break;
      case 6:
        if (timing.decode(d, 0, n) == n) FUZZ_CHECK(timing.getEncodedSize() == n);
        break;
      case 7:
        gate.begin_period(now_ns, tag >> 3);
        break;
    }
    gate.stale_due(now_ns);
  }

  const ctl::GateCounters& c = gate.counters();
  FUZZ_CHECK(c.states == states && c.targets == targets && c.used == used && c.superseded == superseded);
  FUZZ_CHECK(inspector.counters().states == inspected_n);
  FUZZ_CHECK(c.targets_used == targets_used);
  FUZZ_CHECK(c.undecodable == gate_verdicts[Verdict::Undecodable]);
  FUZZ_CHECK(c.num_joints == gate_verdicts[Verdict::NumJoints]);
  FUZZ_CHECK(c.non_finite == gate_verdicts[Verdict::NonFinite]);
  FUZZ_CHECK(c.out_of_range == gate_verdicts[Verdict::OutOfRange]);
  FUZZ_CHECK(c.bad_quaternion == gate_verdicts[Verdict::BadQuaternion]);
  FUZZ_CHECK(c.bad_seq == gate_verdicts[Verdict::BadSeq]);
  FUZZ_CHECK(c.duplicate == gate_verdicts[Verdict::Duplicate]);
  FUZZ_CHECK(c.bad_utime == gate_verdicts[Verdict::BadUtime]);
  FUZZ_CHECK(c.repeats == gate_verdicts[Verdict::Repeat]);
  FUZZ_CHECK(c.resyncing == gate_verdicts[Verdict::Resyncing]);
  const plant::CommandCounters& v = validator.counters();
  int64_t commands = 0;
  for (const auto& [k, count] : cmd_verdicts) commands += count;
  FUZZ_CHECK(v.received == commands);
  FUZZ_CHECK(v.applied == cmd_verdicts[plant::Verdict::Apply]);
  FUZZ_CHECK(v.duplicates == cmd_verdicts[plant::Verdict::Duplicate]);
  FUZZ_CHECK(v.undecodable == cmd_verdicts[plant::Verdict::Undecodable]);
  FUZZ_CHECK(v.num_joints == cmd_verdicts[plant::Verdict::NumJoints]);
  FUZZ_CHECK(v.non_finite == cmd_verdicts[plant::Verdict::NonFinite]);
  FUZZ_CHECK(v.bad_seq == cmd_verdicts[plant::Verdict::BadSeq]);
  FUZZ_CHECK(v.bad_utime == cmd_verdicts[plant::Verdict::BadUtime]);
  FUZZ_CHECK(v.over_limit == cmd_verdicts[plant::Verdict::OverLimit]);
  FUZZ_CHECK(v.clipped <= v.applied);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  hdrac::fuzz::Records in(data, size);
  uint8_t settings = 0;
  in.byte(settings);
  if (settings & 1) run<7>(in, settings);
  else run<6>(in, settings);
  return 0;
}
