// Reading and writing the configuration (config.hpp): a scenario YAML with --set overrides in, the
// effective configuration as JSON out (each double in the shortest text that parses back to the very
// same bits), and that JSON back in. Every error is one line naming the file and the key.
#pragma once

#include <stdexcept>
#include <string>
#include <vector>

#include "hdrac/config/config.hpp"

namespace hdrac {

struct ConfigError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// Loads `path`, applies `sets` ("a.b=value", value parsed as YAML: scalars or flow lists) in order,
// validates, and resolves the robot path. Throws ConfigError.
Scenario load_scenario(const std::string& path, const std::vector<std::string>& sets = {});
// The same from text (JSON or YAML); `source_name` names it in errors and resolves relative paths.
Scenario parse_scenario(const std::string& text, const std::string& source_name,
                        const std::vector<std::string>& sets = {});

// What a lockstep run makes of a configuration, in both daemons alike: its plant holds every command exactly one
// period, so the law's interval is the period (controller.sample_interval: period), and so it is logged.
void apply_lockstep(Scenario& s);

// The effective configuration as one JSON object (all keys, defaults included).
std::string to_json(const Scenario& s);
// The same with plant.engine_version after plant.engine (the plant's HDRAC_CONFIG names its engine's version
// when the engine is not the default; a key it writes and no reader takes).
std::string to_json(const Scenario& s, const std::string& engine_version);

}  // namespace hdrac
