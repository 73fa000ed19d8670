// hdrac-replay's log reading (tools/replay): an LCM event log in memory through replay_buffer(), the same
// code replay_log() runs on a mapped file: events, the controller's configurations (each one a scenario
// loaded and a ControllerNode built), states through the gate's content rules, commands recomputed.
//
// Input: the log's bytes.
// Properties: a log replay cannot use fails with std::runtime_error alone (ConfigError and ModelError are
// ones); the result's counts add up: identical <= compared, compared and skipped commands <= commands,
// rejected states <= states, and a mismatch is reported exactly when a compared command differed.
#include <stdexcept>

#include "fuzz_input.hpp"
#include "replay.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  hdrac::replay::Result r;
  try {
    r = hdrac::replay::replay_buffer(data, size, std::string(HDRAC_SOURCE_DIR) + "/tests/data/fuzz.lcmlog");
  } catch (const std::runtime_error&) {
    return 0;
  }
  FUZZ_CHECK(r.identical <= r.compared);
  FUZZ_CHECK(r.compared + r.skipped_no_config + r.skipped_no_state <= r.commands);
  FUZZ_CHECK(r.states_rejected <= r.states);
  FUZZ_CHECK(r.states + r.commands + r.configs <= r.events);
  FUZZ_CHECK(r.configs >= 1);
  FUZZ_CHECK(r.has_mismatch == (r.identical != r.compared));
  FUZZ_CHECK(r.max_abs_diff >= 0);
  return 0;
}
