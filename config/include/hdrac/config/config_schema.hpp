// The configuration schema: one table of every scenario key (its place in Scenario, type, bounds, default,
// names, help). It drives the YAML reading and its checks (config_yaml.cpp), --set, the JSON of
// --print-config and HDRAC_CONFIG, and --print-schema (schema_json). Checks that tie two keys together (a
// physics step that divides the period, a unit quaternion) stay in config_yaml.cpp.
#pragma once

#include <cmath>
#include <string>
#include <vector>

#include "hdrac/config/config.hpp"

namespace hdrac {

enum class FieldType {
  Number,     // a finite double within [lo, hi] (lo excluded when lo_open)
  Integer,    // an integer within [ilo, ihi]
  Boolean,
  Text,
  Choice,     // one of names
  Vector,     // size finite numbers
  JointList,  // 1 to kMaxJoints finite numbers (their count checked against the robot later)
  Points,     // 1 to kMaxWaypoints points [x, y, z]
  Rows,       // rows of kSampleColumns numbers (trajectory.samples)
};
const char* to_string(FieldType);

struct Field {
  const char* key;  // dotted path: "controller.kp"
  FieldType type;
  const char* help;
  double lo = -INFINITY, hi = INFINITY;  // Number: the bounds (infinite: none)
  bool lo_open = false;
  long long ilo = 0, ihi = 0;  // Integer
  const char* const* names = nullptr;  // Choice
  int num_names = 0;
  int size = 0;  // Vector
  // The trajectory kind the key belongs to (a key of another kind is unknown); None: every kind.
  TrajectoryKind kind = TrajectoryKind::None;
  // What a file must give when it has the block (null: the key may be left out), as the rest of the error.
  const char* required = nullptr;

  // Access to the value in a Scenario (the one of the type is set).
  double& (*number)(Scenario&) = nullptr;
  long long (*get_int)(const Scenario&) = nullptr;
  void (*set_int)(Scenario&, long long) = nullptr;
  bool& (*boolean)(Scenario&) = nullptr;
  std::string& (*text)(Scenario&) = nullptr;
  int (*get_choice)(const Scenario&) = nullptr;
  void (*set_choice)(Scenario&, int) = nullptr;
  double* (*vector)(Scenario&) = nullptr;
  JointList& (*joints)(Scenario&) = nullptr;
  // Written only when this holds (null: always); given() records that the file gave the key.
  bool (*present)(const Scenario&) = nullptr;
  void (*given)(Scenario&) = nullptr;

  std::string choices() const;  // "a, b, c"
};

// Every key, in the order of the JSON.
const std::vector<Field>& config_fields();
// The field of a dotted key, or null.
const Field* find_field(const std::string& key);
// The table as JSON: {"fields": [{"key", "type", "help", "default", bounds, "names", ...}, ...]}.
std::string schema_json();

}  // namespace hdrac
