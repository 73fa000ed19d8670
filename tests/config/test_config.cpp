// Scenario loading, --set overrides, one-line errors, and the JSON round trip the replay relies on.
#include <dirent.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <set>
#include <string>

#include "hdrac/config/config_io.hpp"
#include "hdrac/config/config_schema.hpp"

#include "check_main.h"  // (check.h) last: it defines a macro named fail

using namespace hdrac;

static std::string src_dir() {
  const char* d = std::getenv("HDRAC_SOURCE_DIR");
  return d ? d : ".";
}
static std::string scenario(int n) { return src_dir() + "/scenarios/example" + std::to_string(n) + ".yaml"; }

START_TEST(paper_examples_load) {
  for (int n = 1; n <= 5; ++n) {
    Scenario s = load_scenario(scenario(n));
    const std::string name = "example" + std::to_string(n);  // named: ck_assert_str_eq keeps the pointer
    ck_assert_str_eq(s.name.c_str(), name.c_str());
    ck_assert(s.controller.kp == 64 && s.controller.kd == 16 && s.controller.period == 0.003);
    ck_assert(s.controller.delta == 0.02 && s.controller.damping == Damping::Rho2);
    ck_assert(s.controller.variant == Variant::DDDLSM && s.controller.scheme == Scheme::HDRAC);
    ck_assert(!s.plant.enforce_torque_limits && !s.plant.enforce_position_limits && !s.controller.position_limits);
    ck_assert(!s.controller.arrival_rate);
    ck_assert(!s.controller.position_resolve);
    ck_assert_msg(s.robot_path.find("robot/puma560.urdf") != std::string::npos, "%s", s.robot_path.c_str());
    ck_assert(s.initial.has_position && s.initial.arm == -1 && s.initial.elbow == 1);
    ck_assert(s.controller.task == (n == 3 ? Task::Pose : Task::Position));
  }
  Scenario e2 = load_scenario(scenario(2));
  ck_assert(e2.target.position == Eigen::Vector3d(-0.05, 0.05, 0.8));
  ck_assert(e2.initial.position == Eigen::Vector3d(-0.1, 0.2, 0.8));
  Scenario e3 = load_scenario(scenario(3));
  ck_assert(e3.disturbance.enabled && e3.disturbance.joint == 4 && e3.disturbance.delta_velocity == 0.5);
  ck_assert(e3.disturbance.time == 2.0 && e3.target.use_orientation);
  Scenario e5 = load_scenario(scenario(5));
  ck_assert(e5.initial.singular_offset == 0.0 && e5.initial.position == Eigen::Vector3d(0.0, 0.1501, 0.8));  // the singular point itself
}
END_TEST

START_TEST(overrides) {
  Scenario s = load_scenario(scenario(2), {"controller.scheme=darac", "controller.variant=svd", "duration=1.5",
                                           "controller.damping=rho3", "plant.mismatch.friction=[1,2,3,4,5,6]"});
  ck_assert(s.controller.scheme == Scheme::DARAC && s.controller.variant == Variant::SVD);
  ck_assert(s.controller.damping == Damping::Rho3 && s.duration == 1.5);
  ck_assert(s.plant.friction[5] == 6.0);
  Scenario t = load_scenario(scenario(2), {"controller.scheme=darac", "controller.scheme=drrac"});
  ck_assert(t.controller.scheme == Scheme::DRRAC);  // applied in order
}
END_TEST

static void expect_error(const std::string& text, const std::vector<std::string>& sets, const char* needle) {
  try {
    parse_scenario(text, "/tmp/bad.yaml", sets);
    ck_abort_msg("no error for: %s", needle);
  } catch (const ConfigError& e) {
    const std::string m = e.what();
    ck_assert_msg(m.rfind("/tmp/bad.yaml: ", 0) == 0, "error does not start with the file: %s", m.c_str());
    ck_assert_msg(m.find(needle) != std::string::npos, "error '%s' lacks '%s'", m.c_str(), needle);
    ck_assert_msg(m.find('\n') == std::string::npos, "not one line: %s", m.c_str());
  }
}

START_TEST(bad_configurations) {
  expect_error("controller: {schem: hdrac}", {}, "controller.schem is not a known key");
  expect_error("controller: {scheme: fast}", {}, "controller.scheme must be one of");
  expect_error("controller: {period: 0.003}\nplant: {physics_step: 0.0007}", {}, "plant.physics_step must divide");
  expect_error("target: {orientation: [1, 1, 0, 0]}", {}, "target.orientation must be a unit quaternion");
  expect_error("target: {position: [1, 2]}", {}, "target.position must be a list of 3 numbers");
  expect_error("controller: {kp: -1}", {}, "controller.kp must be > 0");
  expect_error("controller: {kd: .nan}", {}, "controller.kd must be a finite number");
  expect_error("disturbance: {joint: 8}", {}, "disturbance.joint must be in [1, 7]");
  expect_error("initial: {joints: [0, 0, 0, 0, 0, 0, 0, 0]}", {}, "initial.joints must be a list of one finite number per joint");
  expect_error("plant: {mismatch: {friction: [1, .inf]}}", {}, "plant.mismatch.friction must be a list of one finite");
  expect_error("robot: {urdf: robot/ur5.urdf, tip: flange}", {}, "robot.tip is not a known key");
  expect_error("robot: {tool_link: flange}", {}, "robot.urdf must name the robot's URDF");
  expect_error("controller: [1, 2]", {}, "controller must be a mapping");
  expect_error("a: [1,", {}, "not valid YAML");
  expect_error("", {"controller.scheme"}, "must read key=value");
  try {
    load_scenario("/nonexistent/x.yaml");
    ck_abort_msg("missing file loaded");
  } catch (const ConfigError& e) {
    ck_assert_str_eq(e.what(), "/nonexistent/x.yaml: cannot open the configuration file");
  }
}
END_TEST

START_TEST(json_round_trip_is_exact) {
  Scenario s = load_scenario(scenario(3), {"controller.kp=64.00000000000001", "controller.delta=0.30000000000000004"});
  s.controller.has_hold = true;
  s.controller.hold_q456 = Eigen::Vector3d(0.1 + 0.2, -1.0 / 3.0, 2.0 / 7.0);
  const std::string j = to_json(s);
  Scenario back = parse_scenario(j, "HDRAC_CONFIG");
  const std::string j2 = to_json(back);
  ck_assert_str_eq(j2.c_str(), j.c_str());
  ck_assert(std::memcmp(&back.controller.kp, &s.controller.kp, sizeof(double)) == 0);
  ck_assert(std::memcmp(&back.controller.delta, &s.controller.delta, sizeof(double)) == 0);
  Scenario lim = load_scenario(scenario(2), {"plant.enforce_position_limits=true", "controller.position_limits=true"});
  ck_assert(lim.plant.enforce_position_limits && lim.controller.position_limits);
  const Scenario lim_back = parse_scenario(to_json(lim), "HDRAC_CONFIG");
  ck_assert(lim_back.plant.enforce_position_limits && lim_back.controller.position_limits);
  ck_assert(!back.plant.enforce_position_limits && !back.controller.position_limits);
  const Scenario arr = load_scenario(scenario(2), {"controller.arrival_rate=true", "controller.variant=svd"});
  ck_assert(arr.controller.arrival_rate);
  ck_assert(parse_scenario(to_json(arr), "HDRAC_CONFIG").controller.arrival_rate);
  ck_assert(!back.controller.arrival_rate);
  const Scenario res = load_scenario(scenario(2), {"controller.position_resolve=true"});
  ck_assert(res.controller.position_resolve);
  ck_assert(parse_scenario(to_json(res), "HDRAC_CONFIG").controller.position_resolve);
  ck_assert(!back.controller.position_resolve);
  ck_assert(back.controller.hold_q456 == s.controller.hold_q456 && back.controller.has_hold);
  ck_assert(back.controller.kp != 64.0);
  ck_assert(back.disturbance.enabled && back.target.use_orientation);
  ck_assert(back.controller.task == Task::Pose);
}
END_TEST

// A quaternion that is not unit to rounding is normalized once, when it is read; its JSON then loads back
// to the very same bits (normalizing a normalized quaternion again moved the last bits of this one).
START_TEST(quaternion_round_trip_is_exact) {
  const Scenario s = load_scenario(src_dir() + "/scenarios/panda-unreachable.yaml");
  ck_assert(s.target.orientation[1] != -0.998724);  // scaled: the file's numbers are unit to 1e-6 only
  ck_assert(std::abs(s.target.orientation.norm() - 1) < 1e-15);
  const Scenario back = parse_scenario(to_json(s), "HDRAC_CONFIG");
  ck_assert(std::memcmp(back.target.orientation.data(), s.target.orientation.data(), 4 * sizeof(double)) == 0);
  const std::string j = to_json(s), j2 = to_json(back);  // named: ck_assert_str_eq keeps the pointer
  ck_assert_str_eq(j2.c_str(), j.c_str());
  const Scenario exact = parse_scenario("target: {orientation: [1, 0, 0, 0]}", "x.yaml");
  ck_assert(exact.target.orientation == Eigen::Vector4d(1, 0, 0, 0));
}
END_TEST

// Text that is not UTF-8 would make the JSON of HDRAC_CONFIG and --print-config invalid: a ConfigError
// naming the key. Multi-byte UTF-8 is kept.
START_TEST(text_must_be_utf8) {
  for (const char* bad : {"description: caf\xe9\n", "name: \xc0\xaf\n", "description: \xed\xa0\x80\n",
                          "robot: robot/\xff.urdf\n"}) {
    bool threw = false;
    try {
      parse_scenario(bad, "x.yaml");
    } catch (const ConfigError& e) {
      threw = std::strstr(e.what(), "is not valid UTF-8") != nullptr;
    }
    ck_assert_msg(threw, "%s", bad);
  }
  const Scenario s = parse_scenario("description: \"caf\xc3\xa9 \xe2\x86\x92 \xf0\x9f\xa4\x96\"\n", "x.yaml");
  ck_assert(to_json(s).find("caf\xc3\xa9 \xe2\x86\x92 \xf0\x9f\xa4\x96") != std::string::npos);
}
END_TEST

// A key that is a list or a mapping is a ConfigError, not yaml-cpp's bad-conversion exception.
START_TEST(keys_must_be_names) {
  for (const char* bad : {"[a, b]: 1\n", "controller: {{kp: 1}: 2}\n", "plant:\n  ? [x]\n  : 3\n"}) {
    bool threw = false;
    try {
      parse_scenario(bad, "x.yaml");
    } catch (const ConfigError& e) {
      threw = std::strstr(e.what(), "has a key that is not a plain name") != nullptr;
    }
    ck_assert_msg(threw, "%s", bad);
  }
}
END_TEST

// robot: as a mapping names the URDF and its tool link, and is written back as one; the string form stays a
// string. Joint lists keep their length.
START_TEST(robot_mapping_round_trip) {
  const Scenario s = parse_scenario("robot: {urdf: robot/panda.urdf, tool_link: panda_hand_tcp}\n"
                                    "initial: {joints: [0, -0.3, 0, -2.2, 0, 2.0, 0.8], null_speed: 0.5}\n"
                                    "plant: {mismatch: {friction: [1, 2, 3, 4, 5, 6, 7]}}\n",
                                    src_dir() + "/scenarios/x.yaml");
  ck_assert_str_eq(s.robot.c_str(), "robot/panda.urdf");
  ck_assert_str_eq(s.tool_link.c_str(), "panda_hand_tcp");
  ck_assert(s.robot_path.find("robot/panda.urdf") != std::string::npos);
  ck_assert_int_eq(s.initial.joints.size(), 7);
  ck_assert(s.initial.joints[6] == 0.8 && s.plant.friction[6] == 7.0 && s.initial.null_speed == 0.5);
  const std::string j = to_json(s);
  ck_assert_msg(j.find("\"robot\": {\"urdf\": \"robot/panda.urdf\", \"tool_link\": \"panda_hand_tcp\"}") != std::string::npos,
                "%s", j.c_str());
  const std::string j2 = to_json(parse_scenario(j, "HDRAC_CONFIG"));
  ck_assert_str_eq(j2.c_str(), j.c_str());
  const Scenario mj = parse_scenario("plant: {engine: mujoco}", "/tmp/x.yaml");
  const std::string with_version = to_json(mj, "4.2.0");
  ck_assert_msg(with_version.find("\"plant\": {\"engine\": \"mujoco\", \"engine_version\": \"4.2.0\", \"physics_step\"") !=
                    std::string::npos, "%s", with_version.c_str());
  ck_assert(nlohmann::json::parse(with_version)["plant"]["engine_version"] == "4.2.0");
  const Scenario old = parse_scenario("robot: robot/puma560.urdf", "/tmp/x.yaml");
  ck_assert(!old.robot_mapping && old.tool_link == "tool");
  ck_assert(to_json(old).find("\"robot\": \"robot/puma560.urdf\"") != std::string::npos);
  ck_assert_int_eq(old.plant.friction.size(), 0);
}
END_TEST

// Every key's default lies within its own bounds and names.
START_TEST(defaults_within_bounds) {
  Scenario d;
  for (const Field& f : config_fields()) {
    switch (f.type) {
      case FieldType::Number: {
        const double v = f.number(d);
        ck_assert_msg(std::isfinite(v) && v >= f.lo && v <= f.hi && !(f.lo_open && v == f.lo), "%s: %g", f.key, v);
        break;
      }
      case FieldType::Integer: {
        const long long v = f.get_int(d);
        ck_assert_msg(v >= f.ilo && v <= f.ihi, "%s: %lld", f.key, v);
        break;
      }
      case FieldType::Choice: {
        const int i = f.get_choice(d);
        ck_assert_msg(i >= 0 && i < f.num_names, "%s: %d", f.key, i);
        break;
      }
      case FieldType::Vector:
        for (int i = 0; i < f.size; ++i) ck_assert_msg(std::isfinite(f.vector(d)[i]), "%s[%d]", f.key, i);
        break;
      case FieldType::JointList: ck_assert_msg(f.joints(d).size() <= kMaxJoints, "%s", f.key); break;
      default: break;
    }
  }
  ck_assert(find_field("controller.kp") && find_field("controller.kp")->type == FieldType::Number);
  ck_assert(!find_field("controller.schem"));
}
END_TEST

// Every value of `a` the table reaches has the same bits in `b`.
static void same_bits(const Scenario& ca, const Scenario& cb, const std::string& what) {
  Scenario &a = const_cast<Scenario&>(ca), &b = const_cast<Scenario&>(cb);
  for (const Field& f : config_fields()) {
    bool same = true;
    switch (f.type) {
      case FieldType::Number: same = std::memcmp(&f.number(a), &f.number(b), sizeof(double)) == 0; break;
      case FieldType::Integer: same = f.get_int(a) == f.get_int(b); break;
      case FieldType::Boolean: same = f.boolean(a) == f.boolean(b); break;
      case FieldType::Text: same = f.text(a) == f.text(b); break;
      case FieldType::Choice: same = f.get_choice(a) == f.get_choice(b); break;
      case FieldType::Vector: same = std::memcmp(f.vector(a), f.vector(b), sizeof(double) * size_t(f.size)) == 0; break;
      case FieldType::JointList:
        same = f.joints(a).size() == f.joints(b).size() &&
               std::memcmp(f.joints(a).data(), f.joints(b).data(), sizeof(double) * size_t(f.joints(a).size())) == 0;
        break;
      case FieldType::Points:
        same = a.trajectory.num_points == b.trajectory.num_points &&
               std::memcmp(a.trajectory.points, b.trajectory.points, sizeof(Eigen::Vector3d) * size_t(a.trajectory.num_points)) == 0;
        break;
      case FieldType::Rows: {
        const SampleTable *x = a.trajectory.samples.get(), *y = b.trajectory.samples.get();
        same = !x == !y && (!x || (x->rows == y->rows && x->t == y->t && x->p == y->p && x->v == y->v && x->a == y->a));
        break;
      }
    }
    ck_assert_msg(same, "%s: %s differs after the JSON round trip", what.c_str(), f.key);
  }
}

static std::vector<std::string> scenario_files() {
  std::vector<std::string> r;
  DIR* d = opendir((src_dir() + "/scenarios").c_str());
  ck_assert(d);
  while (dirent* e = readdir(d)) {
    const std::string n = e->d_name;
    if (n.size() > 5 && n.compare(n.size() - 5, 5, ".yaml") == 0) r.push_back(src_dir() + "/scenarios/" + n);
  }
  closedir(d);
  std::sort(r.begin(), r.end());
  return r;
}

// YAML -> configuration -> JSON -> configuration is the identity, bit for bit, for the defaults and for every
// scenario of scenarios/; the second JSON is the first's text.
START_TEST(json_round_trip_of_every_scenario) {
  std::vector<std::pair<std::string, Scenario>> all = {{"(defaults)", parse_scenario("", "(defaults)")}};
  for (const std::string& f : scenario_files()) all.emplace_back(f, load_scenario(f));
  ck_assert_int_ge(all.size(), 13);
  for (const auto& [what, s] : all) {
    const std::string j = to_json(s);
    const Scenario back = parse_scenario(j, "HDRAC_CONFIG");
    same_bits(s, back, what);
    const std::string j2 = to_json(back);  // named: ck_assert_str_eq keeps the pointer
    ck_assert_str_eq(j2.c_str(), j.c_str());
  }
}
END_TEST

static void leaf_keys(const nlohmann::json& j, const std::string& path, std::set<std::string>& out) {
  if (!j.is_object()) {
    out.insert(path);
    return;
  }
  for (auto it = j.begin(); it != j.end(); ++it) leaf_keys(it.value(), path.empty() ? it.key() : path + "." + it.key(), out);
}

// The schema is JSON and names every key the configuration's JSON holds, with its type and help.
START_TEST(schema_lists_every_printed_key) {
  const nlohmann::json schema = nlohmann::json::parse(schema_json());
  std::set<std::string> keys;
  for (const auto& f : schema.at("fields")) {
    ck_assert(f.at("type").is_string() && !f.at("help").get<std::string>().empty());
    ck_assert_msg(keys.insert(f.at("key").get<std::string>()).second, "%s twice", f.at("key").dump().c_str());
  }
  ck_assert_int_eq(keys.size(), config_fields().size());
  std::set<std::string> printed;
  for (const std::string& f : scenario_files()) leaf_keys(nlohmann::json::parse(to_json(load_scenario(f))), "", printed);
  Scenario hold = load_scenario(scenario(2), {"controller.hold_q456=[0, 1, 2]"});
  leaf_keys(nlohmann::json::parse(to_json(hold)), "", printed);
  for (const std::string& k : printed) ck_assert_msg(keys.count(k), "--print-config prints %s, the schema lacks it", k.c_str());
  for (const char* k : {"controller.hold_q456", "trajectory.points", "trajectory.samples", "robot.urdf", "plant.mismatch.seed"})
    ck_assert_msg(printed.count(k), "%s not printed by any scenario", k);
  const auto& scheme = *std::find_if(schema["fields"].begin(), schema["fields"].end(),
                                     [](const nlohmann::json& f) { return f["key"] == "controller.scheme"; });
  ck_assert(scheme["names"] == nlohmann::json::array({"rac", "darac", "drrac", "hdrac"}) && scheme["default"] == "hdrac");
}
END_TEST

// Out of its range, every number and integer is refused with one line naming the file and the key; so is an
// unknown name of every choice.
START_TEST(every_key_out_of_range_is_one_line) {
  int checked = 0;
  for (const Field& f : config_fields()) {
    if (std::strncmp(f.key, "trajectory.", 11) == 0 || std::strncmp(f.key, "robot.", 6) == 0) continue;
    const std::string key = f.key, need = key + " must be";
    if (f.type == FieldType::Number) {
      if (std::isfinite(f.hi)) expect_error("", {key + "=" + std::to_string(f.hi * 2 + 1)}, need.c_str()), ++checked;
      if (std::isfinite(f.lo))
        expect_error("", {key + "=" + std::to_string(f.lo_open ? f.lo : f.lo - 1)}, need.c_str()), ++checked;
    } else if (f.type == FieldType::Integer) {
      expect_error("", {key + "=" + std::to_string(f.ihi + 1)}, (key + " must be in [").c_str());
      expect_error("", {key + "=" + std::to_string(f.ilo - 1)}, (key + " must be in [").c_str());
      checked += 2;
    } else if (f.type == FieldType::Choice) {
      expect_error("", {key + "=nonsense"}, (key + " must be one of " + f.choices() + ", got \"nonsense\"").c_str());
      ++checked;
    }
  }
  ck_assert_int_ge(checked, 40);
  expect_error("trajectory: {kind: spiral}", {}, "trajectory.kind must be one of none, line, circle, waypoints, samples");
  expect_error("trajectory: {kind: circle, center: [0, 0, 1], radius: 200}", {}, "trajectory.radius must be > 0 and <= 100");
  expect_error("trajectory: {kind: line, to: [0, 0, 1], radius: 0.1}", {}, "trajectory.radius is not a known key");
  expect_error("trajectory: {kind: line}", {}, "trajectory.to is needed by a line");
  expect_error("trajectory: {start: 1}", {}, "trajectory.kind must name the trajectory");
}
END_TEST

int main() {
  Suite* a = hdrac_suite_create("scenarios");
  TCase* t = tcase_create("scenarios");
  tcase_add_test(t, paper_examples_load);
  tcase_add_test(t, overrides);
  suite_add_tcase(a, t);
  Suite* b = hdrac_suite_create("errors");
  t = tcase_create("errors");
  tcase_add_test(t, bad_configurations);
  tcase_add_test(t, text_must_be_utf8);
  tcase_add_test(t, keys_must_be_names);
  suite_add_tcase(b, t);
  Suite* c = hdrac_suite_create("json");
  t = tcase_create("json");
  tcase_add_test(t, json_round_trip_is_exact);
  tcase_add_test(t, robot_mapping_round_trip);
  tcase_add_test(t, quaternion_round_trip_is_exact);
  suite_add_tcase(c, t);
  Suite* d = hdrac_suite_create("schema");
  t = tcase_create("schema");
  tcase_add_test(t, defaults_within_bounds);
  tcase_add_test(t, json_round_trip_of_every_scenario);
  tcase_add_test(t, schema_lists_every_printed_key);
  tcase_add_test(t, every_key_out_of_range_is_one_line);
  suite_add_tcase(d, t);
  return hdrac_check_main();
}
