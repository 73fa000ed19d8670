// Deterministic replay of a log through the controller core.
//
// The log is read in order with LCM's own event-log reader. Every controller HDRAC_CONFIG (a changed text)
// rebuilds the ControllerNode from that configuration; every HDRAC_STATE that passes the content rules of the
// daemon's StateGate (state_gate.hpp: num_joints, finite, in range) is kept (the last 256 by seq); every
// HDRAC_COMMAND is recomputed from the state it answers (state_seq) under the configuration in force
// when it was logged, and compared bit for bit. Commands that come before any configuration, or whose
// state is not in the log (a log that starts mid-run), are counted as skipped, not compared.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>

namespace hdrac::replay {

struct Mismatch {
  int64_t index = -1;       // 0-based index of the command among the log's HDRAC_COMMAND messages
  int64_t event = -1;       // the event number in the log
  int64_t utime = 0;        // the command's utime
  int64_t state_seq = 0;
  int joint = -1;           // -1: a field other than a torque differs (num_joints, flags, utime)
  double logged = 0, replayed = 0;
  std::string what;         // which field
};

struct Result {
  int64_t events = 0;
  int64_t states = 0;
  int64_t states_rejected = 0;  // by the controller's content rules (num_joints, finite, range)
  int64_t commands = 0;       // HDRAC_COMMAND messages in the log
  int64_t compared = 0;
  int64_t identical = 0;
  int64_t skipped_no_config = 0;
  int64_t skipped_no_state = 0;
  int64_t undecodable = 0;
  int64_t configs = 0;        // distinct controller configurations applied
  double max_abs_diff = 0;    // N m, over all compared torques
  bool has_mismatch = false;
  Mismatch first;
  double seconds = 0;         // wall time of the replay loop, less config_seconds
  double config_seconds = 0;  // wall time spent building nodes from logged configurations (model and scenario)
};

// Throws std::runtime_error with a one-line reason (unreadable log, no controller configuration,
// a configuration that does not load).
Result replay_log(const std::string& path, const std::string& channel_prefix = "");
// The same for a log already in memory (`size` bytes at `data`); `name` stands for its path in errors and
// resolves a relative robot path of its configuration.
Result replay_buffer(const uint8_t* data, size_t size, const std::string& name, const std::string& channel_prefix = "");

}  // namespace hdrac::replay
