// The command line every hdrac daemon shares:
//   --help | -h            print usage, exit 0
//   --lcm-url URL          default kDefaultLcmUrl (bus.hpp)
//   --transport udpm|lcm   hdrac's own sockets or stock LCM (transport.hpp), default kDefaultTransport
//   --channel-prefix P     prefix of every channel name, default empty
//   --config FILE          scenario / configuration YAML (a single positional argument means the same)
//   --set key=value        override one configuration key, repeatable, applied in order
//   --lockstep | --realtime  the mode (conflicting both → error); Mode::Default when neither is given
//   --print-config         print the effective configuration (after --config and --set) as JSON, exit 0
// plus daemon-specific options declared as CliOption. "--flag=value" works for every flag with a value.
// A program that takes no scenario (hdrac-logger) passes a CliShape without it: --config, --set and the
// mode flags are then unknown options, and the positional argument is the program's own (opt.positional).
//
//   std::vector<CliOption> extra = {{"--duration", "S", "stop after S simulated seconds (0: never)"}};
//   CommonOptions opt; std::string err;
//   if (!parse_cli(argc, argv, opt, err, &extra)) exit_usage_error("hdrac-plant", err);   // exit 2
//   if (opt.help) { fputs(usage("hdrac-plant", "...", &extra).c_str(), stdout); return 0; }
#pragma once

#include <string>
#include <vector>

#include "hdrac/runtime/transport.hpp"

namespace hdrac::common {

enum class Mode { Default, Lockstep, Realtime };
const char* to_string(Mode);

struct CommonOptions {
  bool help = false;
  std::string lcm_url;          // filled with kDefaultLcmUrl when not given
  std::string channel_prefix;
  TransportKind transport = kDefaultTransport;
  std::string config_file;      // empty when not given
  std::vector<std::string> sets;  // "key=value", in command-line order
  Mode mode = Mode::Default;
  bool print_config = false;
  bool print_schema = false;      // scenario programs: the configuration schema (config_schema.hpp)
  std::string positional;         // the positional argument (also config_file when the shape has a scenario)
};

// What a program takes besides --help, --lcm-url, --transport, --channel-prefix and --print-config (and with a scenario,
// --print-schema).
struct CliShape {
  bool scenario = true;             // --config FILE, --set KEY=VALUE; a positional argument is the config file
  bool mode = true;                 // --lockstep | --realtime
  std::string positional = "FILE";  // the positional argument's name in the usage line
};

struct CliOption {
  std::string flag;     // "--duration"
  std::string metavar;  // "S"; empty: a switch without a value
  std::string help;
  std::string value;    // filled by parse_cli
  bool given = false;   // filled by parse_cli (a repeated flag keeps the last value)
};

// Parses argv[1..]. Returns false with a one-line reason in `error` on an unknown flag, a missing value, an
// unknown transport,
// a --set without '=', both --lockstep and --realtime, or a second positional argument.
bool parse_cli(int argc, char** argv, CommonOptions& out, std::string& error,
               std::vector<CliOption>* extra = nullptr, const CliShape& shape = {});

// The usage text (ends with a newline).
std::string usage(const std::string& program, const std::string& summary,
                  const std::vector<CliOption>* extra = nullptr, const CliShape& shape = {});

// Prints "PROGRAM: error: REASON (try --help)" on stderr and exits with status 2.
[[noreturn]] void exit_usage_error(const std::string& program, const std::string& reason);

}  // namespace hdrac::common
