#include <hdrac/channels.hpp>
#include <hdrac/config_t.hpp>
#include <lcm/eventlog.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <exception>
#include <memory>
#include <string>

#include <nlohmann/json.hpp>

#include "hdrac/config/config_io.hpp"
#include "hdrac/config/config_schema.hpp"
#include "hdrac/runtime/joint_codec.hpp"
#include "replay.hpp"

namespace {
// --print-config: the configuration a replay of `log` starts from (its first controller HDRAC_CONFIG), as
// the replay loads it. Returns the exit code.
int print_config(const char* prog, const std::string& log, const std::string& prefix) {
  lcm_eventlog_t* f = lcm_eventlog_create(log.c_str(), "r");
  if (!f) {
    std::fprintf(stderr, "%s: error: %s: cannot open the log\n", prog, log.c_str());
    return 2;
  }
  std::unique_ptr<lcm_eventlog_t, void (*)(lcm_eventlog_t*)> hold(f, lcm_eventlog_destroy);
  const std::string channel = prefix + hdrac::channels::kConfig;
  hdrac::config_t c;
  while (lcm_eventlog_event_t* ev = lcm_eventlog_read_next_event(f)) {
    std::unique_ptr<lcm_eventlog_event_t, void (*)(lcm_eventlog_event_t*)> e(ev, lcm_eventlog_free_event);
    if (channel != std::string(ev->channel, size_t(ev->channellen))) continue;
    hdrac::common::Received rx;
    rx.data = static_cast<const uint8_t*>(ev->data);
    rx.size = ev->datalen;
    if (hdrac::common::decode_config(rx, c) != hdrac::common::DecodeResult::Ok || c.source != "controller") continue;
    try {
      std::printf("%s\n", hdrac::to_json(hdrac::parse_scenario(c.text, log + ": HDRAC_CONFIG")).c_str());
      return 0;
    } catch (const std::exception& ex) {
      std::fprintf(stderr, "%s: error: %s\n", prog, ex.what());
      return 2;
    }
  }
  std::fprintf(stderr, "%s: error: %s: no controller HDRAC_CONFIG in the log\n", prog, log.c_str());
  return 2;
}
}  // namespace

int main(int argc, char** argv) {
  const char* prog = "hdrac-replay";
  std::string log, prefix;
  bool json = false, show_config = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--help" || a == "-h") {
      std::printf(
          "usage: %s LOG [--channel-prefix P] [--json] [--print-config]\n"
          "       %s --print-schema\n"
          "Recomputes every HDRAC_COMMAND of a LOG from the logged HDRAC_STATE messages and the\n"
          "controller's logged HDRAC_CONFIG, through the same code the daemon runs. Prints the count and the\n"
          "largest absolute torque difference; exits 0 only when every compared command is bit-identical\n"
          "(1: a mismatch, named; 2: bad arguments, an unreadable log or no configuration).\n"
          "--print-config prints the configuration the replay starts from (the log's first controller\n"
          "HDRAC_CONFIG) as JSON and exits 0; --print-schema every configuration key (type, bounds, default,\n"
          "names, help) as JSON.\n",
          prog, prog);
      return 0;
    } else if (a == "--channel-prefix" && i + 1 < argc) {
      prefix = argv[++i];
    } else if (a.rfind("--channel-prefix=", 0) == 0) {
      prefix = a.substr(17);
    } else if (a == "--json") {
      json = true;
    } else if (a == "--print-config") {
      show_config = true;
    } else if (a == "--print-schema") {
      std::fputs(hdrac::schema_json().c_str(), stdout);
      return 0;
    } else if (a == "--lcm-url" && i + 1 < argc) {
      ++i;  // accepted for uniformity with the other programs; a replay reads a file, not the bus
    } else if (!a.empty() && a[0] == '-') {
      std::fprintf(stderr, "%s: error: unknown option %s (try --help)\n", prog, a.c_str());
      return 2;
    } else if (log.empty()) {
      log = a;
    } else {
      std::fprintf(stderr, "%s: error: more than one log given (try --help)\n", prog);
      return 2;
    }
  }
  if (log.empty()) {
    std::fprintf(stderr, "%s: error: no log given (try --help)\n", prog);
    return 2;
  }
  if (show_config) return print_config(prog, log, prefix);
  try {
    const hdrac::replay::Result r = hdrac::replay::replay_log(log, prefix);
    const double rate = r.seconds > 0 ? r.compared / r.seconds : 0;
    if (json) {
      const nlohmann::ordered_json out = {{"commands", r.commands},
                                          {"compared", r.compared},
                                          {"identical", r.identical},
                                          {"skipped_no_config", r.skipped_no_config},
                                          {"skipped_no_state", r.skipped_no_state},
                                          {"states_rejected", r.states_rejected},
                                          {"configs", r.configs},
                                          {"max_abs_diff", r.max_abs_diff},
                                          {"states_per_s", std::round(rate)},
                                          {"config_load_ms", r.config_seconds * 1e3},
                                          {"bit_identical", !r.has_mismatch}};
      std::printf("%s\n", out.dump().c_str());
    } else {
      std::printf("%s: %lld commands, %lld compared, %lld bit-identical, max |torque difference| %.3g N m"
                  " (%lld skipped: %lld before a configuration, %lld without their state; %lld states rejected;"
                  " %lld configurations; %.0f states/s)\n",
                  log.c_str(), (long long)r.commands, (long long)r.compared, (long long)r.identical, r.max_abs_diff,
                  (long long)(r.skipped_no_config + r.skipped_no_state), (long long)r.skipped_no_config,
                  (long long)r.skipped_no_state, (long long)r.states_rejected, (long long)r.configs, rate);
    }
    if (r.has_mismatch) {
      const auto& m = r.first;
      if (m.joint >= 0)
        std::printf("first difference: command #%lld (log event %lld, utime %lld, state_seq %lld), joint %d: "
                    "logged %.17g, replayed %.17g\n",
                    (long long)m.index, (long long)m.event, (long long)m.utime, (long long)m.state_seq, m.joint + 1,
                    m.logged, m.replayed);
      else
        std::printf("first difference: command #%lld (log event %lld, utime %lld, state_seq %lld): %s differs\n",
                    (long long)m.index, (long long)m.event, (long long)m.utime, (long long)m.state_seq, m.what.c_str());
      return 1;
    }
    if (r.compared == 0) {
      std::fprintf(stderr, "%s: error: %s: no command could be compared\n", prog, log.c_str());
      return 1;
    }
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: error: %s\n", prog, e.what());
    return 2;
  }
}
