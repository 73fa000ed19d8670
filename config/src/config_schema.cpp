#include "hdrac/config/config_schema.hpp"

#include <nlohmann/json.hpp>

#include <climits>
#include <cstring>

namespace hdrac {
namespace {

const char* const kScheme[] = {"rac", "darac", "drrac", "hdrac"};
const char* const kVariant[] = {"dddlsm", "svd", "dlsm"};
const char* const kTask[] = {"position", "pose"};
const char* const kDamping[] = {"rho1", "rho2", "rho3", "rho4"};
const char* const kOrientation[] = {"theta", "tan_half", "sin", "sin_half"};
const char* const kLimits[] = {"ignore", "scale"};
const char* const kTrajectory[] = {"none", "line", "circle", "waypoints", "samples"};
const char* const kEngine[] = {"ode", "mujoco"};
const char* const kLimitAction[] = {"clip", "reject"};
const char* const kSampleInterval[] = {"period", "measured"};
const char* const kArm[] = {"right", "left"};
const char* const kElbow[] = {"up", "down"};
const char* const kFieldType[] = {"number", "integer", "boolean", "text", "choice", "vector", "joint_list",
                                  "points", "rows"};

template <typename E, size_t N>
bool parse_name(const std::string& s, E& out, const char* const (&names)[N]) {
  for (size_t i = 0; i < N; ++i)
    if (s == names[i]) {
      out = static_cast<E>(i);
      return true;
    }
  return false;
}

using K = TrajectoryKind;

template <size_t N>
Field choice(const char* key, const char* const (&names)[N], int (*get)(const Scenario&), void (*set)(Scenario&, int),
             const char* help) {
  Field f{key, FieldType::Choice, help};
  f.names = names;
  f.num_names = int(N);
  f.get_choice = get;
  f.set_choice = set;
  return f;
}
Field number(const char* key, double& (*ref)(Scenario&), double lo, double hi, bool lo_open, const char* help) {
  Field f{key, FieldType::Number, help};
  f.number = ref;
  f.lo = lo;
  f.hi = hi;
  f.lo_open = lo_open;
  return f;
}
Field integer(const char* key, long long (*get)(const Scenario&), void (*set)(Scenario&, long long), long long lo,
              long long hi, const char* help) {
  Field f{key, FieldType::Integer, help};
  f.get_int = get;
  f.set_int = set;
  f.ilo = lo;
  f.ihi = hi;
  return f;
}
Field boolean(const char* key, bool& (*ref)(Scenario&), const char* help) {
  Field f{key, FieldType::Boolean, help};
  f.boolean = ref;
  return f;
}
Field text(const char* key, std::string& (*ref)(Scenario&), const char* help) {
  Field f{key, FieldType::Text, help};
  f.text = ref;
  return f;
}
Field vector(const char* key, int size, double* (*ref)(Scenario&), const char* help) {
  Field f{key, FieldType::Vector, help};
  f.vector = ref;
  f.size = size;
  return f;
}
Field joints(const char* key, JointList& (*ref)(Scenario&), const char* help) {
  Field f{key, FieldType::JointList, help};
  f.joints = ref;
  return f;
}
// the kinds whose rotation is timed within the max_angular_* limits
bool turn_limited(const Scenario& s) {
  const TrajectoryKind k = s.trajectory.kind;
  return (k == TrajectoryKind::Waypoints || k == TrajectoryKind::Line) && s.trajectory.oriented();
}
Field of_kind(Field f, TrajectoryKind k) {
  f.kind = k;
  return f;
}
Field need(Field f, const char* required) {
  f.required = required;
  return f;
}
Field only_if(Field f, bool (*present)(const Scenario&), void (*given)(Scenario&) = nullptr) {
  f.present = present;
  f.given = given;
  return f;
}

#define NUM(m) [](Scenario& s) -> double& { return s.m; }
#define BOOL(m) [](Scenario& s) -> bool& { return s.m; }
#define TEXT(m) [](Scenario& s) -> std::string& { return s.m; }
#define VEC(m) [](Scenario& s) -> double* { return s.m.data(); }
#define LIST(m) [](Scenario& s) -> JointList& { return s.m; }
#define INT(m) [](const Scenario& s) -> long long { return s.m; }, [](Scenario& s, long long v) { s.m = decltype(s.m)(v); }
#define ENUM(m) [](const Scenario& s) { return int(s.m); }, [](Scenario& s, int i) { s.m = decltype(s.m)(i); }
#define IF(cond) [](const Scenario& s) -> bool { return cond; }
#define GIVEN(flag) [](Scenario& s) { s.flag = true; }
constexpr double kInf = INFINITY;

std::vector<Field> make_fields() {
  std::vector<Field> f = {
      text("name", TEXT(name), "label of the run (default: the file stem)"),
      text("description", TEXT(description), "one line on what the scenario shows"),
      only_if(text("robot", TEXT(robot), "the URDF, relative to the repository root or the scenario file (or absolute)"),
              IF(!s.robot_mapping)),
      only_if(need(text("robot.urdf", TEXT(robot), "the mapping form of robot: the URDF"), "must name the robot's URDF"),
              IF(s.robot_mapping)),
      only_if(text("robot.tool_link", TEXT(tool_link), "the URDF's link that is the tool frame"), IF(s.robot_mapping)),
      only_if(text("robot.mjcf", TEXT(mjcf), "with plant.engine mujoco: an MJCF model of the same arm for the plant"),
              IF(s.robot_mapping && !s.mjcf.empty())),
      text("robot_path", TEXT(robot_path), "the URDF's resolved path (written by the loader)"),
      number("duration", NUM(duration), 0, kInf, true, "simulated (lockstep) or wall (real-time) seconds of a run"),
      vector("gravity", 3, VEC(gravity), "base-frame gravity, m/s^2"),

      choice("controller.scheme", kScheme, ENUM(controller.scheme), "the control scheme: RAC, DARAC, DRRAC or HDRAC"),
      choice("controller.variant", kVariant, ENUM(controller.variant),
             "dddlsm (the degenerated direction; the PUMA only), svd (each singular value its own damping), dlsm"),
      choice("controller.task", kTask, ENUM(controller.task), "position (wrist centre) or pose (tool frame)"),
      choice("controller.damping", kDamping, ENUM(controller.damping),
             "the damping shape: rho1 fixed, rho2 normal-like, rho3 linear, rho4 second-order"),
      choice("controller.orientation_error", kOrientation, ENUM(controller.orientation_error),
             "the orientation error of the pose task"),
      choice("controller.limits", kLimits, ENUM(controller.limits),
             "ignore: the paper's law; scale: the limit-aware law (URDF effort and velocity)"),
      boolean("controller.position_limits", BOOL(controller.position_limits),
              "with limits scale: keep every joint able to stop before its URDF lower/upper limit"),
      boolean("controller.position_resolve", BOOL(controller.position_resolve),
              "with position_limits: a joint whose position bound stops the brake or the pull (or that is within 1 mrad "
              "of it with the pull driving it outward) leaves their solves, the others re-solve the task; false: the "
              "whole pull is scaled"),
      boolean("controller.arrival_rate", BOOL(controller.arrival_rate),
              "HDRAC, svd/dlsm: rho_r = min(1/dt, max(0, -dsigma/dt)/sigma) instead of (29); false: the paper's (29)"),
      number("controller.period", NUM(controller.period), 1e-5, 1.0, false, "control period, s"),
      choice("controller.sample_interval", kSampleInterval,
             [](const Scenario& s) { return s.controller.measured_interval ? 1 : 0; },
             [](Scenario& s, int i) { s.controller.measured_interval = i == 1; },
             "the law's dt: measured, the periods since the last answered state (its seq; at most "
             "watchdog_periods); period, always controller.period"),
      number("controller.kp", NUM(controller.kp), 0, kInf, true, "K_P = kp I"),
      number("controller.kd", NUM(controller.kd), 0, kInf, true, "K_D = kd I"),
      number("controller.delta", NUM(controller.delta), 0, kInf, true, "deceleration region of (29)"),
      integer("controller.watchdog_periods", INT(controller.watchdog_periods), 1, 1000,
              "no fresh state for this many periods: fault, commands stop"),
      number("controller.phase_lag", NUM(controller.phase_lag), 0, 1.0, false,
             "real time: s after the state's arrival at which the tick comes (at most half a period)"),
      only_if(vector("controller.hold_q456", 3, VEC(controller.hold_q456),
                     "position task: the posture joints 4..6 are held at (captured from the first state)"),
              IF(s.controller.has_hold), GIVEN(controller.has_hold)),
      number("controller.damping_params.rho1.rho_max", NUM(controller.damping_params.rho1.rho_max), 0, kInf, true,
             "rho1: the fixed damping"),
      number("controller.damping_params.rho1.epsilon", NUM(controller.damping_params.rho1.epsilon), 0, kInf, true,
             "rho1: unused"),
      number("controller.damping_params.rho2.rho_max", NUM(controller.damping_params.rho2.rho_max), 0, kInf, true,
             "rho2: the peak damping"),
      number("controller.damping_params.rho2.epsilon", NUM(controller.damping_params.rho2.epsilon), 0, kInf, true,
             "rho2: unused"),
      number("controller.damping_params.rho3.rho_max", NUM(controller.damping_params.rho3.rho_max), 0, kInf, true,
             "rho3: the damping at 0"),
      number("controller.damping_params.rho3.epsilon", NUM(controller.damping_params.rho3.epsilon), 0, kInf, true,
             "rho3: the width of the damped region"),
      number("controller.damping_params.rho4.rho_max", NUM(controller.damping_params.rho4.rho_max), 0, kInf, true,
             "rho4: the damping at 0"),
      number("controller.damping_params.rho4.epsilon", NUM(controller.damping_params.rho4.epsilon), 0, kInf, true,
             "rho4: the width of the damped region"),
      number("controller.damping_params.s5_scale", NUM(controller.damping_params.s5_scale), 0, kInf, true,
             "S5 = sin q5 is damped with rho_max and epsilon times this"),

      only_if(choice("plant.engine", kEngine,
                     [](const Scenario& s) { return s.plant.engine == "mujoco" ? 1 : 0; },
                     [](Scenario& s, int i) { s.plant.engine = kEngine[i]; }, "the plant's physics engine"),
              IF(s.plant.engine != "ode")),
      number("plant.physics_step", NUM(plant.physics_step), 1e-6, 0.1, false, "physics step, s; divides controller.period"),
      boolean("plant.enforce_torque_limits", BOOL(plant.enforce_torque_limits),
              "clip (or reject) torques beyond the URDF's effort"),
      boolean("plant.enforce_position_limits", BOOL(plant.enforce_position_limits),
              "hard, inelastic stops at each joint's URDF lower/upper limit"),
      choice("plant.torque_limit_action", kLimitAction, [](const Scenario& s) { return s.plant.reject_over_limit ? 1 : 0; },
             [](Scenario& s, int i) { s.plant.reject_over_limit = i == 1; }, "clip or reject when enforcing"),
      number("plant.lockstep_timeout", NUM(plant.lockstep_timeout), 0, 60, true,
             "wall s to wait for a command before resending a state"),
      number("plant.lockstep_max_rate", NUM(plant.lockstep_max_rate), 0, 1e7, false,
             "lockstep: at most this many periods per wall second (0: no limit)"),
      integer("plant.lockstep_resends", INT(plant.lockstep_resends), 0, 100000, "resends of a state before a fault"),
      integer("plant.stale_periods", INT(plant.stale_periods), 1, 1000,
              "real time: a command older than this many periods is stale: brake"),
      joints("plant.mismatch.friction", LIST(plant.friction), "viscous friction, N m s/rad, one per joint (empty: none)"),
      number("plant.mismatch.payload", NUM(plant.payload), 0, 100, false, "kg at the tool point"),
      number("plant.mismatch.torque_noise", NUM(plant.torque_noise), 0, 1000, false,
             "N m, standard deviation, per joint and period"),
      integer("plant.mismatch.seed", INT(plant.noise_seed), 0, INT_MAX, "seed of the torque noise"),

      only_if(joints("initial.joints", LIST(initial.joints), "start joint angles, rad (wins over initial.position)"),
              IF(s.initial.has_joints), GIVEN(initial.has_joints)),
      only_if(joints("initial.velocities", LIST(initial.velocities), "start joint velocities, rad/s (empty: 0)"),
              IF(s.initial.velocities.size() > 0)),
      only_if(number("initial.null_speed", NUM(initial.null_speed), -100, 100, false,
                     "start velocity, rad/s, along the tool Jacobian's null space (redundant arms)"),
              IF(s.initial.null_speed != 0)),
      only_if(vector("initial.position", 3, VEC(initial.position),
                     "start of the controlled point, m (the PUMA's inverse kinematics)"),
              IF(s.initial.has_position), GIVEN(initial.has_position)),
      vector("initial.orientation", 4, VEC(initial.orientation), "start tool orientation, unit quaternion w x y z"),
      choice("initial.arm", kArm, [](const Scenario& s) { return s.initial.arm < 0 ? 0 : 1; },
             [](Scenario& s, int i) { s.initial.arm = i == 0 ? -1 : 1; }, "IK branch: right (N < 0) or left"),
      choice("initial.elbow", kElbow, [](const Scenario& s) { return s.initial.elbow > 0 ? 0 : 1; },
             [](Scenario& s, int i) { s.initial.elbow = i == 0 ? 1 : -1; }, "IK branch: up (M > 0) or down"),
      number("initial.singular_offset", NUM(initial.singular_offset), -1, 1, false,
             "m off the N = 0 circle along the degenerated direction"),

      only_if(vector("target.position", 3, VEC(target.position), "the step target of the controlled point, m"),
              IF(s.target.has_position), GIVEN(target.has_position)),
      vector("target.orientation", 4, VEC(target.orientation), "the target tool orientation, unit quaternion w x y z"),
      boolean("target.use_orientation", BOOL(target.use_orientation), "the target orientation counts"),

      boolean("disturbance.enabled", BOOL(disturbance.enabled), "kick a joint once"),
      number("disturbance.time", NUM(disturbance.time), 0, kInf, false, "s at which the kick comes"),
      integer("disturbance.joint", INT(disturbance.joint), 1, kMaxJoints, "the kicked joint, 1-based"),
      number("disturbance.delta_velocity", NUM(disturbance.delta_velocity), -100, 100, false,
             "rad/s added to the joint's rate"),

      need(choice("trajectory.kind", kTrajectory, ENUM(trajectory.kind), "the desired motion of the controlled point"),
           "must name the trajectory: line, circle, waypoints or samples"),
      number("trajectory.start", NUM(trajectory.start), 0, 1e6, false, "s after the time origin the motion begins"),
      only_if(vector("trajectory.from", 3, VEC(trajectory.from), "the motion's start point (default: the first state's)"),
              IF(s.trajectory.has_from), GIVEN(trajectory.has_from)),
      only_if(vector("trajectory.from_orientation", 4, VEC(trajectory.from_orientation),
                     "the motion's start tool orientation, unit quaternion w x y z (default: the first state's)"),
              IF(s.trajectory.has_from_orientation), GIVEN(trajectory.has_from_orientation)),
      only_if(vector("trajectory.from_velocity", 6, VEC(trajectory.from_velocity),
                     "line or waypoints: the set-point's velocity the motion starts with, m/s then rad/s, base frame "
                     "(a run-time replacement's, captured; absent: at rest)"),
              IF(s.trajectory.has_from_rates), GIVEN(trajectory.has_from_rates)),
      only_if(vector("trajectory.from_acceleration", 6, VEC(trajectory.from_acceleration),
                     "line or waypoints: the set-point's acceleration the motion starts with, m/s^2 then rad/s^2, "
                     "base frame (a run-time replacement's, captured; absent: at rest)"),
              IF(s.trajectory.has_from_rates), GIVEN(trajectory.has_from_rates)),
      only_if(boolean("trajectory.from_rest", BOOL(trajectory.from_rest),
                      "a run-time block: start at rest, not with the current set-point's velocity and acceleration"),
              IF(s.trajectory.from_rest)),
      only_if(integer("trajectory.origin_utime", INT(trajectory.origin_utime), 0, LLONG_MAX,
                      "the time origin, us (captured from the first state)"),
              IF(s.trajectory.has_origin), GIVEN(trajectory.has_origin)),
      of_kind(need(vector("trajectory.to", 3, VEC(trajectory.to), "line: the end point, m"),
                   "is needed by a line (its end point, m)"),
              K::Line),
      of_kind(number("trajectory.duration", NUM(trajectory.duration), 0, 1e6, true, "line: its duration, s"), K::Line),
      of_kind(need(vector("trajectory.center", 3, VEC(trajectory.center), "circle: its centre, m"),
                   "is needed by a circle (its centre, m)"),
              K::Circle),
      of_kind(number("trajectory.radius", NUM(trajectory.radius), 0, 100, true, "circle: its radius, m"), K::Circle),
      of_kind(vector("trajectory.normal", 3, VEC(trajectory.normal), "circle: its normal (non-zero, any length)"),
              K::Circle),
      of_kind(number("trajectory.period", NUM(trajectory.period), 0, 1e6, true, "circle: s per turn at full rate"),
              K::Circle),
      of_kind(number("trajectory.turns", NUM(trajectory.turns), 0, 1e6, false, "circle: turns at full rate"), K::Circle),
      of_kind(number("trajectory.ramp", NUM(trajectory.ramp), 0, 1e6, false, "circle: s of each ramp of the rate"),
              K::Circle),
      of_kind(need(Field{"trajectory.points", FieldType::Points,
                         "waypoints: the points [x, y, z], m, or [x, y, z, qw, qx, qy, qz] with the tool orientation, reached in turn"},
                   "must be a list of 1 to 16 points [x, y, z] (m) or [x, y, z, qw, qx, qy, qz] (with the tool orientation)"),
              K::Waypoints),
      of_kind(number("trajectory.max_velocity", NUM(trajectory.max_velocity), 0, 1e3, true,
                     "waypoints: m/s on each axis"),
              K::Waypoints),
      of_kind(number("trajectory.max_acceleration", NUM(trajectory.max_acceleration), 0, 1e5, true,
                     "waypoints: m/s^2 on each axis"),
              K::Waypoints),
      of_kind(number("trajectory.max_jerk", NUM(trajectory.max_jerk), 0, 1e7, true, "waypoints: m/s^3 on each axis"),
              K::Waypoints),
      only_if(number("trajectory.max_angular_velocity", NUM(trajectory.max_angular_velocity), 0, 1e3, true,
                     "waypoints with orientations, a line that brings a turn to rest: rad/s of the turn"),
              IF(turn_limited(s))),
      only_if(number("trajectory.max_angular_acceleration", NUM(trajectory.max_angular_acceleration), 0, 1e5, true,
                     "waypoints with orientations, a line that brings a turn to rest: rad/s^2 of the turn"),
              IF(turn_limited(s))),
      only_if(number("trajectory.max_angular_jerk", NUM(trajectory.max_angular_jerk), 0, 1e7, true,
                     "waypoints with orientations, a line that brings a turn to rest: rad/s^3 of the turn"),
              IF(turn_limited(s))),
      of_kind(only_if(boolean("trajectory.norm_limits", BOOL(trajectory.norm_limits),
                              "waypoints that start turning: the rotational limits bound the norms of omega_d and "
                              "omega_d' on the first segment (set by the node; absent: each component's)"),
                      IF(s.trajectory.norm_limits)),
              K::Waypoints),
      of_kind(only_if(number("trajectory.dwell", NUM(trajectory.dwell), 0, 1e6, false,
                             "waypoints: s at rest on each point before the next segment"),
                      IF(s.trajectory.dwell != 0)),
              K::Waypoints),
      of_kind(only_if(text("trajectory.file", TEXT(trajectory.file),
                           "samples: a CSV file of rows t, x, y, z, vx, vy, vz, ax, ay, az (then optionally qw, qx, qy, qz, wx, wy, wz, alx, aly, alz), relative to the scenario"),
                      IF(!s.trajectory.file.empty())),
              K::Samples),
      of_kind(Field{"trajectory.samples", FieldType::Rows, "samples: the rows inline (then file is not read)"},
              K::Samples),
  };
  return f;
}

nlohmann::ordered_json default_json(const Field& f, Scenario& d) {
  switch (f.type) {
    case FieldType::Number: return f.number(d);
    case FieldType::Integer: return f.get_int(d);
    case FieldType::Boolean: return f.boolean(d);
    case FieldType::Text: return f.text(d);
    case FieldType::Choice: return f.names[f.get_choice(d)];
    case FieldType::Vector: return std::vector<double>(f.vector(d), f.vector(d) + f.size);
    case FieldType::JointList: return std::vector<double>(f.joints(d).data(), f.joints(d).data() + f.joints(d).size());
    default: return nullptr;
  }
}

}  // namespace

const char* to_string(Scheme v) { return kScheme[static_cast<int>(v)]; }
const char* to_string(Variant v) { return kVariant[static_cast<int>(v)]; }
const char* to_string(Task v) { return kTask[static_cast<int>(v)]; }
const char* to_string(Damping v) { return kDamping[static_cast<int>(v)]; }
const char* to_string(OrientationError v) { return kOrientation[static_cast<int>(v)]; }
const char* to_string(Limits v) { return kLimits[static_cast<int>(v)]; }
const char* to_string(TrajectoryKind v) { return kTrajectory[static_cast<int>(v)]; }
const char* to_string(FieldType v) { return kFieldType[static_cast<int>(v)]; }
bool parse(const std::string& s, Scheme& v) { return parse_name(s, v, kScheme); }
bool parse(const std::string& s, Variant& v) { return parse_name(s, v, kVariant); }
bool parse(const std::string& s, Task& v) { return parse_name(s, v, kTask); }
bool parse(const std::string& s, Damping& v) { return parse_name(s, v, kDamping); }
bool parse(const std::string& s, OrientationError& v) { return parse_name(s, v, kOrientation); }
bool parse(const std::string& s, Limits& v) { return parse_name(s, v, kLimits); }
bool parse(const std::string& s, TrajectoryKind& v) { return parse_name(s, v, kTrajectory); }

std::string Field::choices() const {
  std::string r;
  for (int i = 0; i < num_names; ++i) r += (i ? ", " : "") + std::string(names[i]);
  return r;
}

const std::vector<Field>& config_fields() {
  static const std::vector<Field> fields = make_fields();
  return fields;
}

const Field* find_field(const std::string& key) {
  for (const Field& f : config_fields())
    if (key == f.key) return &f;
  return nullptr;
}

std::string schema_json() {
  nlohmann::ordered_json fields = nlohmann::ordered_json::array();
  Scenario d;
  for (const Field& f : config_fields()) {
    nlohmann::ordered_json j;
    j["key"] = f.key;
    j["type"] = to_string(f.type);
    j["help"] = f.help;
    nlohmann::ordered_json def = default_json(f, d);
    if (!def.is_null() && !f.required && !f.given) j["default"] = def;
    if (f.type == FieldType::Number) {
      if (std::isfinite(f.lo)) j[f.lo_open ? "exclusive_minimum" : "minimum"] = f.lo;
      if (std::isfinite(f.hi)) j["maximum"] = f.hi;
    }
    if (f.type == FieldType::Integer) {
      j["minimum"] = f.ilo;
      j["maximum"] = f.ihi;
    }
    if (f.type == FieldType::Choice) j["names"] = std::vector<std::string>(f.names, f.names + f.num_names);
    if (f.type == FieldType::Vector) j["size"] = f.size;
    if (f.type == FieldType::JointList) j["max_size"] = kMaxJoints;
    if (f.type == FieldType::Points) j["max_size"] = kMaxWaypoints;
    if (f.type == FieldType::Rows) {
      j["columns"] = kSampleColumns;
      j["max_size"] = kMaxSamples;
    }
    if (f.kind != TrajectoryKind::None) j["trajectory_kind"] = to_string(f.kind);
    if (f.required) j["required"] = true;
    if (f.given) j["optional"] = true;
    fields.push_back(std::move(j));
  }
  return nlohmann::ordered_json{{"fields", std::move(fields)}}.dump(1) + "\n";
}

}  // namespace hdrac
