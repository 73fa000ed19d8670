#include "replay.hpp"

#include <hdrac/channels.hpp>
#include <hdrac/config_t.hpp>
#include <lcm/eventlog.h>

#include <array>
#include <cmath>
#include <cstring>
#include <memory>
#include <stdexcept>

#include "controller_node.hpp"
#include "state_gate.hpp"
#include "hdrac/runtime/clock.hpp"
#include "hdrac/runtime/joint_codec.hpp"

namespace hdrac::replay {
namespace {

struct LogFile {
  lcm_eventlog_t* log;
  explicit LogFile(const std::string& path) : log(lcm_eventlog_create(path.c_str(), "r")) {
    if (!log) throw std::runtime_error(path + ": cannot open the log");
  }
  ~LogFile() { lcm_eventlog_destroy(log); }
};

bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

// The joint count of the log's robot: num_joints of its first HDRAC_COMMAND (6 in a log without one).
int log_num_joints(const std::string& path, const std::string& ch_cmd) {
  LogFile f(path);
  while (lcm_eventlog_event_t* ev = lcm_eventlog_read_next_event(f.log)) {
    std::unique_ptr<lcm_eventlog_event_t, void (*)(lcm_eventlog_event_t*)> hold(ev, lcm_eventlog_free_event);
    if (size_t(ev->channellen) != ch_cmd.size() || std::memcmp(ev->channel, ch_cmd.data(), ch_cmd.size()) != 0)
      continue;
    common::Received rx;
    rx.data = static_cast<const uint8_t*>(ev->data);
    rx.size = ev->datalen;
    int32_t n = 0;
    if (common::peek_i32(rx, 24, n) && n >= 6 && n <= kMaxJoints) return n;
  }
  return 6;
}

}  // namespace

Result replay_log(const std::string& path, const std::string& prefix) {
  LogFile f(path);
  const std::string ch_state = prefix + channels::kState, ch_cmd = prefix + channels::kCommand,
                    ch_config = prefix + channels::kConfig;
  Result r;
  std::unique_ptr<controller::ControllerNode> node;
  std::string config_text;
  constexpr int kKeep = 256;
  std::array<hdrac::joint_state_t, kKeep> states;
  std::array<bool, kKeep> have{};
  const int n = log_num_joints(path, ch_cmd);
  for (auto& s : states) common::prepare(s, n);
  hdrac::joint_state_t scratch;
  common::prepare(scratch, n);
  hdrac::joint_torque_t logged, cmd;
  common::prepare(logged, n);
  common::prepare(cmd, n);
  hdrac::controller_status_t status;
  common::prepare(status, n);
  hdrac::config_t config;
  bool saw_config = false;
  // The content rules of the daemon's gate; its seq and time rules need the controller's clock, and which
  // states the controller answered the logged commands say.
  controller::GateConfig gate_config;
  gate_config.num_joints = n;
  controller::StateGate gate(gate_config);

  const int64_t t0 = common::mono_ns();
  while (lcm_eventlog_event_t* ev = lcm_eventlog_read_next_event(f.log)) {
    std::unique_ptr<lcm_eventlog_event_t, void (*)(lcm_eventlog_event_t*)> hold(ev, lcm_eventlog_free_event);
    ++r.events;
    const auto is = [&](const std::string& name) {
      return size_t(ev->channellen) == name.size() && std::memcmp(ev->channel, name.data(), name.size()) == 0;
    };
    common::Received rx;
    rx.data = static_cast<const uint8_t*>(ev->data);
    rx.size = ev->datalen;
    if (is(ch_state)) {
      const controller::Verdict v = gate.inspect_state(rx, scratch);
      if (v == controller::Verdict::Undecodable) {
        ++r.undecodable;
        continue;
      }
      ++r.states;
      if (v != controller::Verdict::Use) {
        ++r.states_rejected;  // no command may answer it: one that does is counted without its state
        continue;
      }
      const int slot = int(((scratch.seq % kKeep) + kKeep) % kKeep);
      std::swap(states[slot], scratch);  // both keep their capacity: no allocation per state
      have[slot] = true;
    } else if (is(ch_config)) {
      if (config.decode(ev->data, 0, ev->datalen) != ev->datalen) {
        ++r.undecodable;
        continue;
      }
      if (config.source != "controller" || config.text == config_text) continue;
      saw_config = true;
      try {
        node = std::make_unique<controller::ControllerNode>(parse_scenario(config.text, path + " HDRAC_CONFIG"));
      } catch (const std::exception& e) {
        throw std::runtime_error(std::string("the logged controller configuration does not load: ") + e.what());
      }
      if (node->num_joints() != n)
        throw std::runtime_error(path + ": the commands have " + std::to_string(n) + " joints, the configuration's robot " +
                                 std::to_string(node->num_joints()));
      config_text = config.text;
      ++r.configs;
    } else if (is(ch_cmd)) {
      const int64_t index = r.commands++;
      if (common::decode_joint_torque(rx, n, logged) != common::DecodeResult::Ok) {
        ++r.undecodable;
        continue;
      }
      if (!node) {
        ++r.skipped_no_config;
        continue;
      }
      const int slot = int(((logged.state_seq % kKeep) + kKeep) % kKeep);
      if (!have[slot] || states[slot].seq != logged.state_seq) {
        ++r.skipped_no_state;
        continue;
      }
      node->tick(states[slot], cmd, status);
      ++r.compared;
      bool same = cmd.num_joints == logged.num_joints && cmd.flags == logged.flags && cmd.utime == logged.utime;
      Mismatch m;
      if (!same) m.what = cmd.num_joints != logged.num_joints ? "num_joints" : cmd.flags != logged.flags ? "flags" : "utime";
      for (int j = 0; j < n; ++j) {
        const double d = std::abs(cmd.torque[j] - logged.torque[j]);
        if (d > r.max_abs_diff || std::isnan(d)) r.max_abs_diff = std::isnan(d) ? INFINITY : std::max(r.max_abs_diff, d);
        if (!same_bits(cmd.torque[j], logged.torque[j]) && m.joint < 0 && m.what.empty()) {
          same = false;
          m.joint = j;
          m.what = "torque";
          m.logged = logged.torque[j];
          m.replayed = cmd.torque[j];
        }
      }
      if (same) {
        ++r.identical;
      } else if (!r.has_mismatch) {
        r.has_mismatch = true;
        m.index = index;
        m.event = r.events - 1;
        m.utime = logged.utime;
        m.state_seq = logged.state_seq;
        r.first = m;
      }
    }
  }
  r.seconds = double(common::mono_ns() - t0) * 1e-9;
  if (!saw_config)
    throw std::runtime_error(path + ": no controller configuration (HDRAC_CONFIG from the controller) in the log; "
                             "replay needs one and will not guess");
  return r;
}

}  // namespace hdrac::replay
