#include "hdrac/runtime/cli.hpp"

#include <cstdio>
#include <cstdlib>
#include <cstring>

#include "hdrac/runtime/bus.hpp"

namespace hdrac::common {

const char* to_string(Mode m) {
  switch (m) {
    case Mode::Default: return "default";
    case Mode::Lockstep: return "lockstep";
    case Mode::Realtime: return "realtime";
  }
  return "?";
}

bool parse_cli(int argc, char** argv, CommonOptions& out, std::string& error, std::vector<CliOption>* extra,
               const CliShape& shape) {
  out = CommonOptions{};
  out.lcm_url = kDefaultLcmUrl;
  bool lockstep = false, realtime = false, positional = false;
  for (int i = 1; i < argc; ++i) {
    std::string arg = argv[i], value;
    bool has_inline = false;
    if (arg.rfind("--", 0) == 0) {
      const auto eq = arg.find('=');
      if (eq != std::string::npos) {
        value = arg.substr(eq + 1);
        arg = arg.substr(0, eq);
        has_inline = true;
      }
    }
    // Fetches the flag's value (inline or the next argument).
    auto take = [&](std::string& dst) -> bool {
      if (has_inline) {
        dst = value;
        return true;
      }
      if (i + 1 >= argc) {
        error = arg + " needs a value";
        return false;
      }
      dst = argv[++i];
      return true;
    };
    auto no_value = [&]() -> bool {
      if (has_inline) error = arg + " takes no value";
      return !has_inline;
    };
    if (arg == "--help" || arg == "-h") {
      if (!no_value()) return false;
      out.help = true;
    } else if (arg == "--lcm-url") {
      if (!take(out.lcm_url)) return false;
      if (out.lcm_url.empty()) {
        error = "--lcm-url must not be empty";
        return false;
      }
    } else if (arg == "--transport") {
      std::string name;
      if (!take(name)) return false;
      if (name == "memory") {
        error = "--transport memory joins buses within one process (tests of whole nodes); a daemon speaks to "
                "other processes: use udpm or lcm";
        return false;
      }
      if (!parse_transport(name, out.transport)) {
        error = "--transport wants udpm or lcm, got '" + name + "'";
        return false;
      }
    } else if (arg == "--channel-prefix") {
      if (!take(out.channel_prefix)) return false;
    } else if (arg == "--print-config") {
      if (!no_value()) return false;
      out.print_config = true;
    } else if (arg == "--print-schema" && shape.scenario) {
      if (!no_value()) return false;
      out.print_schema = true;
    } else if (arg == "--config" && shape.scenario) {
      if (!take(out.config_file)) return false;
    } else if (arg == "--set" && shape.scenario) {
      std::string kv;
      if (!take(kv)) return false;
      const auto eq = kv.find('=');
      if (eq == std::string::npos || eq == 0) {
        error = "--set wants key=value, got '" + kv + "'";
        return false;
      }
      out.sets.push_back(kv);
    } else if (arg == "--lockstep" && shape.mode) {
      if (!no_value()) return false;
      lockstep = true;
    } else if (arg == "--realtime" && shape.mode) {
      if (!no_value()) return false;
      realtime = true;
    } else if (arg.rfind("-", 0) == 0 && arg.size() > 1) {
      CliOption* o = nullptr;
      if (extra)
        for (auto& e : *extra)
          if (e.flag == arg) o = &e;
      if (!o) {
        error = "unknown option " + arg;
        return false;
      }
      if (o->metavar.empty()) {
        if (!no_value()) return false;
        o->value = "1";
      } else if (!take(o->value)) {
        return false;
      }
      o->given = true;
    } else {
      if (positional || !out.config_file.empty()) {
        error = "unexpected argument '" + arg + "' (" +
                (shape.scenario ? std::string("one configuration file only") : "one " + shape.positional + " only") + ")";
        return false;
      }
      positional = true;
      out.positional = arg;
      if (shape.scenario) out.config_file = arg;
    }
  }
  if (lockstep && realtime) {
    error = "--lockstep and --realtime exclude each other";
    return false;
  }
  out.mode = lockstep ? Mode::Lockstep : realtime ? Mode::Realtime : Mode::Default;
  return true;
}

std::string usage(const std::string& program, const std::string& summary, const std::vector<CliOption>* extra,
                  const CliShape& shape) {
  std::string s = "usage: " + program + " [options] " + (shape.scenario ? "[--config] [" + shape.positional + "]" : shape.positional) +
                  "\n" + summary + "\n\noptions:\n";
  auto line = [&](const std::string& flag, const std::string& help) {
    std::string l = "  " + flag;
    if (l.size() < 26) l.append(26 - l.size(), ' ');
    else l += "  ";
    s += l + help + "\n";
  };
  line("-h, --help", "print this help and exit");
  line("--lcm-url URL", std::string("LCM URL (default ") + kDefaultLcmUrl + ")");
  line("--transport T", std::string("udpm (hdrac's own sockets) or lcm (stock LCM), default ") +
                            to_string(kDefaultTransport));
  line("--channel-prefix P", "prefix every channel name with P (default: none)");
  if (shape.scenario) {
    line("--config FILE", "the scenario / configuration file (YAML)");
    line("--set KEY=VALUE", "override one configuration key (repeatable)");
  }
  if (shape.mode) {
    line("--lockstep", "lockstep mode: clocked by the other daemon, simulation time");
    line("--realtime", "real-time mode: fixed-rate loop on absolute deadlines");
  }
  line("--print-config", shape.scenario ? "print the effective configuration (after --config and --set) as JSON and exit"
                                        : "print the effective configuration as JSON and exit");
  if (shape.scenario)
    line("--print-schema", "print every configuration key (type, bounds, default, names, help) as JSON and exit");
  if (extra)
    for (const auto& e : *extra) line(e.flag + (e.metavar.empty() ? "" : " " + e.metavar), e.help);
  return s;
}

void exit_usage_error(const std::string& program, const std::string& reason) {
  std::fprintf(stderr, "%s: error: %s (try --help)\n", program.c_str(), reason.c_str());
  std::exit(2);
}

}  // namespace hdrac::common
