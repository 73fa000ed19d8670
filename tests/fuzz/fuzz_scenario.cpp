// The scenario loader (config/): YAML text and --set overrides into a validated Scenario, and its JSON.
//
// Input: the scenario's text up to the first NUL byte; after it, one --set override per line.
// Properties: a bad scenario fails with ConfigError alone (one line naming the source and the key), never
// another exception; a loaded one gives JSON that parses (nlohmann-json), and that JSON loads back into a
// scenario whose JSON is the same text (what HDRAC_CONFIG and --print-config rely on).
#include <nlohmann/json.hpp>

#include <string>
#include <vector>

#include "fuzz_input.hpp"
#include "hdrac/config/config_io.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string all(reinterpret_cast<const char*>(data), size);
  const size_t nul = all.find('\0');
  const std::string text = all.substr(0, nul);
  std::vector<std::string> sets;
  if (nul != std::string::npos) {
    size_t at = nul + 1;
    while (at <= all.size()) {
      size_t eol = all.find('\n', at);
      if (eol == std::string::npos) eol = all.size();
      if (eol > at) sets.push_back(all.substr(at, eol - at));
      at = eol + 1;
    }
  }
  // A source in scenarios/, so that the robot's relative path resolves as it does for a scenario file.
  const std::string src = std::string(HDRAC_SOURCE_DIR) + "/scenarios/fuzz.yaml";
  hdrac::Scenario s;
  try {
    s = hdrac::parse_scenario(text, src, sets);
  } catch (const hdrac::ConfigError&) {
    return 0;
  }
  const std::string json = hdrac::to_json(s);
  FUZZ_CHECK(nlohmann::json::accept(json));
  std::string again;
  try {
    again = hdrac::to_json(hdrac::parse_scenario(json, src));
  } catch (const hdrac::ConfigError& e) {
    std::fprintf(stderr, "the JSON of a loaded scenario does not load: %s\n%s\n", e.what(), json.c_str());
    FUZZ_CHECK(!"the JSON of a loaded scenario loads back");
  }
  if (again != json) std::fprintf(stderr, "the JSON of a loaded scenario:\n%s\nloaded back:\n%s\n", json.c_str(), again.c_str());
  FUZZ_CHECK(again == json);
  return 0;
}
