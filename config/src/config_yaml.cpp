#include <nlohmann/json.hpp>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <charconv>
#include <memory>
#include <system_error>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <functional>
#include <set>
#include <sstream>
#include <utility>
#include <climits>
#include <cstdlib>
#include <sys/stat.h>

#include "hdrac/config/config_io.hpp"

namespace hdrac {
namespace {

// One mapping of the file: typed reads by key, remembering which keys were read so that an unknown
// (misspelt) key is an error rather than silently ignored.
class Section {
 public:
  Section(const YAML::Node& node, std::string path, const std::string& src) : node_(node), path_(std::move(path)), src_(src) {
    if (node_ && !node_.IsNull() && !node_.IsMap()) fail(path_.empty() ? "the file" : path_, "must be a mapping");
  }

  [[noreturn]] void fail(const std::string& key, const std::string& what) const {
    throw ConfigError(src_ + ": " + key + " " + what);
  }
  std::string full(const std::string& key) const { return path_.empty() ? key : path_ + "." + key; }
  const std::string& src() const { return src_; }

  YAML::Node child(const std::string& key) {
    used_.insert(key);
    return node_ ? node_[key] : YAML::Node();
  }
  Section section(const std::string& key) { return Section(child(key), full(key), src_); }

  bool has(const std::string& key) const { return node_ && node_[key] && !node_[key].IsNull(); }

  void number(const std::string& key, double& out, double lo = -INFINITY, double hi = INFINITY,
              bool lo_open = false) {
    YAML::Node n = child(key);
    if (!n || n.IsNull()) return;
    double v;
    if (!n.IsScalar() || !YAML::convert<double>::decode(n, v) || !std::isfinite(v))
      fail(full(key), "must be a finite number, got \"" + dump(n) + "\"");
    if (v < lo || v > hi || (lo_open && v == lo)) {
      std::ostringstream r;
      r << "must be " << (lo_open ? "> " : ">= ") << lo << (std::isfinite(hi) ? " and <= " + fmt(hi) : "") << ", got " << v;
      fail(full(key), r.str());
    }
    out = v;
  }
  void integer(const std::string& key, int& out, int lo, int hi) {
    YAML::Node n = child(key);
    if (!n || n.IsNull()) return;
    int v;
    if (!n.IsScalar() || !YAML::convert<int>::decode(n, v)) fail(full(key), "must be an integer, got \"" + dump(n) + "\"");
    if (v < lo || v > hi) fail(full(key), "must be in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]");
    out = v;
  }
  void boolean(const std::string& key, bool& out) {
    YAML::Node n = child(key);
    if (!n || n.IsNull()) return;
    bool v;
    if (!n.IsScalar() || !YAML::convert<bool>::decode(n, v)) fail(full(key), "must be true or false, got \"" + dump(n) + "\"");
    out = v;
  }
  void text(const std::string& key, std::string& out) {
    YAML::Node n = child(key);
    if (!n || n.IsNull()) return;
    if (!n.IsScalar()) fail(full(key), "must be a string");
    out = n.Scalar();
  }
  template <typename E>
  void name(const std::string& key, E& out, const char* choices) {
    std::string s;
    text(key, s);
    if (!s.empty() && !parse(s, out)) fail(full(key), "must be one of " + std::string(choices) + ", got \"" + s + "\"");
  }
  template <int N>
  void vector(const std::string& key, Eigen::Matrix<double, N, 1>& out) {
    YAML::Node n = child(key);
    if (!n || n.IsNull()) return;
    if (!n.IsSequence() || n.size() != static_cast<size_t>(N))
      fail(full(key), "must be a list of " + std::to_string(N) + " numbers, got \"" + dump(n) + "\"");
    for (int i = 0; i < N; ++i) {
      double v;
      if (!n[i].IsScalar() || !YAML::convert<double>::decode(n[i], v) || !std::isfinite(v))
        fail(full(key), "must be a list of " + std::to_string(N) + " finite numbers, got \"" + dump(n) + "\"");
      out[i] = v;
    }
  }
  // A joint-indexed list of 1 to kMaxJoints numbers (its length is checked against the robot later).
  void joint_list(const std::string& key, JointList& out) {
    YAML::Node n = child(key);
    if (!n || n.IsNull()) return;
    const std::string want = "must be a list of one finite number per joint (at most " + std::to_string(kMaxJoints) + ")";
    if (!n.IsSequence() || n.size() > static_cast<size_t>(kMaxJoints)) fail(full(key), want + ", got \"" + dump(n) + "\"");
    out.resize(static_cast<Eigen::Index>(n.size()));
    for (size_t i = 0; i < n.size(); ++i) {
      double v;
      if (!n[i].IsScalar() || !YAML::convert<double>::decode(n[i], v) || !std::isfinite(v))
        fail(full(key), want + ", got \"" + dump(n) + "\"");
      out[Eigen::Index(i)] = v;
    }
  }
  bool is_map(const std::string& key) const { return node_ && node_[key] && node_[key].IsMap(); }
  void done() const {
    if (!node_ || !node_.IsMap()) return;
    for (auto it = node_.begin(); it != node_.end(); ++it) {
      // a key that is a list or a mapping ({[a]: 1}) has no string form: yaml-cpp's as<string>() would throw
      if (!it->first.IsScalar()) fail(path_.empty() ? "the file" : path_, "has a key that is not a plain name");
      const std::string k = it->first.as<std::string>();
      if (!used_.count(k)) fail(full(k), "is not a known key (see scenarios/README.md)");
    }
  }

 private:
  static std::string dump(const YAML::Node& n) {
    YAML::Emitter e;
    e << YAML::Flow << n;
    return e.c_str();
  }
  static std::string fmt(double v) {
    std::ostringstream o;
    o << v;
    return o.str();
  }
  YAML::Node node_;
  std::string path_;
  const std::string& src_;
  std::set<std::string> used_;
};

// Scales a quaternion to unit length unless it is unit already to rounding (|norm - 1| <= 1e-15, a few
// ulp): normalizing a normalized quaternion again can change its last bits, and the JSON of a loaded
// scenario must load back to the very same bits.
void unit(Eigen::Vector4d& q) {
  if (std::abs(q.norm() - 1) > 1e-15) q.normalize();
}

// RFC 3629 UTF-8 (no overlong forms, no surrogates, nothing past U+10FFFF): the JSON of HDRAC_CONFIG and
// --print-config must be, and YAML text is meant to be.
bool valid_utf8(const std::string& s) {
  const auto* p = reinterpret_cast<const unsigned char*>(s.data());
  const size_t n = s.size();
  for (size_t i = 0; i < n;) {
    const unsigned c = p[i];
    size_t len = 0;
    unsigned lo = 0x80, hi = 0xBF;  // the allowed range of the second byte
    if (c < 0x80) len = 1;
    else if (c >= 0xC2 && c <= 0xDF) len = 2;
    else if (c >= 0xE0 && c <= 0xEF) len = 3, lo = c == 0xE0 ? 0xA0 : 0x80, hi = c == 0xED ? 0x9F : 0xBF;
    else if (c >= 0xF0 && c <= 0xF4) len = 4, lo = c == 0xF0 ? 0x90 : 0x80, hi = c == 0xF4 ? 0x8F : 0xBF;
    else return false;
    if (i + len > n) return false;
    for (size_t k = 1; k < len; ++k) {
      const unsigned b = p[i + k];
      if (k == 1 ? (b < lo || b > hi) : (b < 0x80 || b > 0xBF)) return false;
    }
    i += len;
  }
  return true;
}

void read_shape(Section s, DampingShape& d) {
  s.number("rho_max", d.rho_max, 0, INFINITY, true);
  s.number("epsilon", d.epsilon, 0, INFINITY, true);
  s.done();
}

std::string dir_of(const std::string& p);
constexpr long kMaxSamplesFileBytes = 1 << 20;  // 200 rows and their comments fit many times over

// One row of a samples table from its kSampleColumns numbers; `where` names the row in an error.
void sample_row(SampleTable& st, const double* v, int n, const std::string& where, const Section& t) {
  if (n != kSampleColumns)
    t.fail(t.full("file"), where + " has " + std::to_string(n) + " columns, not " + std::to_string(kSampleColumns) +
                               " (t, x, y, z, vx, vy, vz, ax, ay, az)");
  for (int i = 0; i < n; ++i)
    if (!std::isfinite(v[i])) t.fail(t.full("file"), where + " column " + std::to_string(i + 1) + " is not a finite number");
  if (!(v[0] >= 0.0)) t.fail(t.full("file"), where + ": t must be >= 0");
  if (st.rows >= kMaxSamples)
    t.fail(t.full("file"), "has more than " + std::to_string(kMaxSamples) + " rows (" + where + ")");
  if (st.rows > 0 && !(v[0] > st.t[size_t(st.rows - 1)]))
    t.fail(t.full("file"), where + ": t " + std::to_string(v[0]) + " does not follow " +
                               std::to_string(st.t[size_t(st.rows - 1)]) + " (t must be strictly increasing)");
  const size_t k = size_t(st.rows++);
  st.t[k] = v[0];
  st.p[k] = Eigen::Vector3d(v[1], v[2], v[3]);
  st.v[k] = Eigen::Vector3d(v[4], v[5], v[6]);
  st.a[k] = Eigen::Vector3d(v[7], v[8], v[9]);
}

// The rows of a CSV file: comma-separated numbers, one row a line; blank lines and lines starting with #
// are skipped.
void read_samples_csv(const std::string& path, const std::string& shown, SampleTable& st, const Section& t) {
  struct stat info;
  if (::stat(path.c_str(), &info) == 0 && !S_ISREG(info.st_mode)) t.fail(t.full("file"), "\"" + shown + "\" is not a regular file");
  if (::stat(path.c_str(), &info) == 0 && info.st_size > kMaxSamplesFileBytes)
    t.fail(t.full("file"), "\"" + shown + "\" is larger than " + std::to_string(kMaxSamplesFileBytes) + " bytes");
  std::ifstream in(path);
  if (!in) t.fail(t.full("file"), "cannot open \"" + shown + "\"");
  std::string line;
  for (int no = 1; std::getline(in, line); ++no) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    const size_t first = line.find_first_not_of(" \t");
    if (first == std::string::npos || line[first] == '#') continue;
    const std::string where = shown + " line " + std::to_string(no);
    double v[kSampleColumns + 1];
    int n = 0;
    size_t pos = 0;
    while (true) {
      size_t end = line.find(',', pos);
      if (end == std::string::npos) end = line.size();
      size_t a = line.find_first_not_of(" \t", pos), b = line.find_last_not_of(" \t", end == 0 ? 0 : end - 1);
      if (a == std::string::npos || a >= end || b == std::string::npos || b < a)
        t.fail(t.full("file"), where + " column " + std::to_string(n + 1) + " is empty");
      double x;
      const auto r = std::from_chars(line.data() + a, line.data() + b + 1, x);
      if (r.ec != std::errc() || r.ptr != line.data() + b + 1)
        t.fail(t.full("file"), where + " column " + std::to_string(n + 1) + " is not a number: \"" +
                                   line.substr(a, b + 1 - a) + "\"");
      if (n < kSampleColumns + 1) v[n] = x;  // a longer row is refused by its count
      ++n;
      if (end == line.size()) break;
      pos = end + 1;
    }
    sample_row(st, v, n, where, t);
  }
  if (st.rows == 0) t.fail(t.full("file"), "\"" + shown + "\" holds no rows");
}

void read_trajectory(Section t, TrajectoryConfig& tr) {
  std::string kind;
  t.text("kind", kind);
  if (kind.empty()) t.fail(t.full("kind"), "must name the trajectory: line, circle, waypoints or samples");
  if (!parse(kind, tr.kind)) t.fail(t.full("kind"), "must be one of none, line, circle, waypoints, samples, got \"" + kind + "\"");
  t.number("start", tr.start, 0, 1e6);
  if (t.has("from")) tr.has_from = true;
  t.vector<3>("from", tr.from);
  if (t.has("origin_utime")) {
    YAML::Node n = t.child("origin_utime");
    long long v;
    if (!n.IsScalar() || !YAML::convert<long long>::decode(n, v) || v < 0)
      t.fail(t.full("origin_utime"), "must be a non-negative integer (us), got \"" + n.Scalar() + "\"");
    tr.has_origin = true;
    tr.origin_utime = v;
  } else {
    t.child("origin_utime");
  }
  if (tr.kind == TrajectoryKind::Line) {
    if (!t.has("to")) t.fail(t.full("to"), "is needed by a line (its end point, m)");
    t.vector<3>("to", tr.to);
    t.number("duration", tr.duration, 0, 1e6, true);
  } else if (tr.kind == TrajectoryKind::Circle) {
    if (!t.has("center")) t.fail(t.full("center"), "is needed by a circle (its centre, m)");
    t.vector<3>("center", tr.center);
    t.number("radius", tr.radius, 0, 100, true);
    t.vector<3>("normal", tr.normal);
    if (!(tr.normal.norm() > 1e-9)) t.fail(t.full("normal"), "must be a non-zero vector");
    t.number("period", tr.period, 0, 1e6, true);
    t.number("turns", tr.turns, 0, 1e6);
    t.number("ramp", tr.ramp, 0, 1e6);
  } else if (tr.kind == TrajectoryKind::Waypoints) {
    YAML::Node n = t.child("points");
    const std::string want = "must be a list of 1 to " + std::to_string(kMaxWaypoints) + " points [x, y, z] (m)";
    if (!n || !n.IsSequence() || n.size() < 1 || n.size() > size_t(kMaxWaypoints)) t.fail(t.full("points"), want);
    tr.num_points = int(n.size());
    for (size_t k = 0; k < n.size(); ++k) {
      if (!n[k].IsSequence() || n[k].size() != 3) t.fail(t.full("points"), want);
      for (int i = 0; i < 3; ++i) {
        double v;
        if (!n[k][i].IsScalar() || !YAML::convert<double>::decode(n[k][i], v) || !std::isfinite(v))
          t.fail(t.full("points"), want);
        tr.points[k][i] = v;
      }
    }
    t.number("max_velocity", tr.max_velocity, 0, 1e3, true);
    t.number("max_acceleration", tr.max_acceleration, 0, 1e5, true);
    t.number("max_jerk", tr.max_jerk, 0, 1e7, true);
    t.number("dwell", tr.dwell, 0, 1e6);
  } else if (tr.kind == TrajectoryKind::Samples) {
    t.text("file", tr.file);
    auto st = std::make_shared<SampleTable>();
    YAML::Node n = t.child("samples");
    if (n && !n.IsNull()) {  // inline rows, as HDRAC_CONFIG carries them: the file is not read
      if (!n.IsSequence() || n.size() < 1) t.fail(t.full("samples"), "must be a list of rows of " + std::to_string(kSampleColumns) + " numbers");
      for (size_t k = 0; k < n.size(); ++k) {
        const std::string where = "samples row " + std::to_string(k + 1);
        if (!n[k].IsSequence() || n[k].size() > size_t(kSampleColumns + 1))
          t.fail(t.full("file"), where + " is not a row of " + std::to_string(kSampleColumns) + " numbers");
        double v[kSampleColumns + 1];
        for (size_t i = 0; i < n[k].size(); ++i)
          if (!n[k][i].IsScalar() || !YAML::convert<double>::decode(n[k][i], v[i]))
            t.fail(t.full("file"), where + " column " + std::to_string(i + 1) + " is not a number");
        sample_row(*st, v, int(n[k].size()), where, t);
      }
    } else {
      if (tr.file.empty()) t.fail(t.full("file"), "is needed by samples (a CSV file of t, x, y, z, vx, vy, vz, ax, ay, az)");
      // a trajectory that came over the bus names no file the daemon would open
      if (t.src() == "HDRAC_TRAJECTORY") t.fail(t.full("file"), "is not read at run time: give the rows inline (samples)");
      const std::string path = tr.file[0] == '/' ? tr.file : dir_of(t.src()) + "/" + tr.file;
      read_samples_csv(path, tr.file, *st, t);
    }
    tr.samples = std::move(st);
  }
  t.done();
}

bool file_exists(const std::string& p) {
  struct stat st;
  return ::stat(p.c_str(), &st) == 0 && S_ISREG(st.st_mode);
}

std::string dir_of(const std::string& p) {
  const size_t k = p.find_last_of('/');
  return k == std::string::npos ? "." : (k == 0 ? "/" : p.substr(0, k));
}

std::string resolve_robot(const std::string& robot, const std::string& src) {
  if (!robot.empty() && robot[0] == '/') return robot;
  const std::string d = dir_of(src);
  for (const std::string& base : {d, d + "/..", std::string("."), std::string(HDRAC_SOURCE_DIR)}) {
    const std::string c = base + "/" + robot;
    if (file_exists(c)) {
      char real[PATH_MAX];
      return ::realpath(c.c_str(), real) ? std::string(real) : c;
    }
  }
  return robot;  // the model loader names it in its error
}

void apply_set(YAML::Node root, const std::string& set, const std::string& src) {
  const size_t eq = set.find('=');
  if (eq == std::string::npos || eq == 0) throw ConfigError(src + ": --set \"" + set + "\" must read key=value");
  const std::string key = set.substr(0, eq), value = set.substr(eq + 1);
  YAML::Node v;
  try {
    v = YAML::Load(value);
  } catch (const YAML::Exception& e) {
    throw ConfigError(src + ": --set " + key + ": cannot parse \"" + value + "\"");
  }
  std::vector<std::string> parts;
  std::stringstream ss(key);
  for (std::string p; std::getline(ss, p, '.');) parts.push_back(p);
  // yaml-cpp nodes are handles: walk down by reassigning, creating maps as needed
  std::function<void(YAML::Node, size_t)> put = [&](YAML::Node n, size_t i) {
    if (i + 1 == parts.size()) {
      n[parts[i]] = v;
      return;
    }
    if (!n[parts[i]] || !n[parts[i]].IsMap()) n[parts[i]] = YAML::Node(YAML::NodeType::Map);
    put(n[parts[i]], i + 1);
  };
  put(root, 0);
}

Scenario from_node(const YAML::Node& root, const std::string& src) {
  Scenario s;
  Section top(root, "", src);
  top.text("name", s.name);
  top.text("description", s.description);
  if (top.is_map("robot")) {
    Section r = top.section("robot");
    s.robot_mapping = true;
    s.robot.clear();
    r.text("urdf", s.robot);
    r.text("tool_link", s.tool_link);
    r.text("mjcf", s.mjcf);
    r.done();
    if (s.robot.empty()) r.fail("robot.urdf", "must name the robot's URDF");
    if (s.tool_link.empty()) r.fail("robot.tool_link", "must name a link of the URDF");
  } else {
    top.text("robot", s.robot);
  }
  top.text("robot_path", s.robot_path);
  top.number("duration", s.duration, 0, INFINITY, true);
  top.vector<3>("gravity", s.gravity);

  {
    Section c = top.section("controller");
    ControllerConfig& cc = s.controller;
    c.name("scheme", cc.scheme, "rac, darac, drrac, hdrac");
    c.name("variant", cc.variant, "dddlsm, svd, dlsm");
    c.name("task", cc.task, "position, pose");
    c.name("damping", cc.damping, "rho1, rho2, rho3, rho4");
    c.name("orientation_error", cc.orientation_error, "theta, tan_half, sin, sin_half");
    c.name("limits", cc.limits, "ignore, scale");
    c.boolean("position_limits", cc.position_limits);
    c.boolean("arrival_rate", cc.arrival_rate);
    c.number("period", cc.period, 1e-5, 1.0);
    c.number("kp", cc.kp, 0, INFINITY, true);
    c.number("kd", cc.kd, 0, INFINITY, true);
    c.number("delta", cc.delta, 0, INFINITY, true);
    c.integer("watchdog_periods", cc.watchdog_periods, 1, 1000);
    c.number("phase_lag", cc.phase_lag, 0, 1.0);
    if (c.has("hold_q456")) {
      c.vector<3>("hold_q456", cc.hold_q456);
      cc.has_hold = true;
    } else {
      c.child("hold_q456");
    }
    Section d = c.section("damping_params");
    read_shape(d.section("rho1"), cc.damping_params.rho1);
    read_shape(d.section("rho2"), cc.damping_params.rho2);
    read_shape(d.section("rho3"), cc.damping_params.rho3);
    read_shape(d.section("rho4"), cc.damping_params.rho4);
    d.number("s5_scale", cc.damping_params.s5_scale, 0, INFINITY, true);
    d.done();
    c.done();
  }
  {
    Section p = top.section("plant");
    PlantConfig& pc = s.plant;
    p.text("engine", pc.engine);
    if (pc.engine != "ode" && pc.engine != "mujoco")
      p.fail("plant.engine", "must be ode or mujoco, got \"" + pc.engine + "\"");
    p.number("physics_step", pc.physics_step, 1e-6, 0.1);
    p.boolean("enforce_torque_limits", pc.enforce_torque_limits);
    p.boolean("enforce_position_limits", pc.enforce_position_limits);
    std::string action = pc.reject_over_limit ? "reject" : "clip";
    p.text("torque_limit_action", action);
    if (action != "clip" && action != "reject")
      p.fail("plant.torque_limit_action", "must be clip or reject, got \"" + action + "\"");
    pc.reject_over_limit = action == "reject";
    p.number("lockstep_timeout", pc.lockstep_timeout, 0, 60, true);
    p.integer("lockstep_resends", pc.lockstep_resends, 0, 100000);
    p.number("lockstep_max_rate", pc.lockstep_max_rate, 0, 1e7);
    p.integer("stale_periods", pc.stale_periods, 1, 1000);
    Section m = p.section("mismatch");
    m.joint_list("friction", pc.friction);
    m.number("payload", pc.payload, 0, 100);
    m.number("torque_noise", pc.torque_noise, 0, 1000);
    int seed = static_cast<int>(pc.noise_seed);
    m.integer("seed", seed, 0, 2147483647);
    pc.noise_seed = static_cast<unsigned>(seed);
    m.done();
    p.done();
    const double ratio = s.controller.period / pc.physics_step;
    if (std::abs(ratio - std::round(ratio)) > 1e-6 * ratio)
      p.fail("plant.physics_step", "must divide controller.period (" + std::to_string(s.controller.period) + " s)");
  }
  {
    Section i = top.section("initial");
    InitialConfig& ic = s.initial;
    if (i.has("joints")) ic.has_joints = true;
    i.joint_list("joints", ic.joints);
    i.joint_list("velocities", ic.velocities);
    i.number("null_speed", ic.null_speed, -100, 100);
    if (i.has("position")) ic.has_position = true;
    i.vector<3>("position", ic.position);
    i.vector<4>("orientation", ic.orientation);
    std::string arm = ic.arm < 0 ? "right" : "left", elbow = ic.elbow > 0 ? "up" : "down";
    i.text("arm", arm);
    i.text("elbow", elbow);
    if (arm != "right" && arm != "left") i.fail("initial.arm", "must be right or left, got \"" + arm + "\"");
    if (elbow != "up" && elbow != "down") i.fail("initial.elbow", "must be up or down, got \"" + elbow + "\"");
    ic.arm = arm == "right" ? -1 : 1;
    ic.elbow = elbow == "up" ? 1 : -1;
    i.number("singular_offset", ic.singular_offset, -1, 1);
    i.done();
    if (std::abs(ic.orientation.norm() - 1) > 1e-6) i.fail("initial.orientation", "must be a unit quaternion (w, x, y, z)");
    unit(ic.orientation);
  }
  {
    Section t = top.section("target");
    TargetConfig& tc = s.target;
    if (t.has("position")) tc.has_position = true;
    t.vector<3>("position", tc.position);
    t.vector<4>("orientation", tc.orientation);
    t.boolean("use_orientation", tc.use_orientation);
    t.done();
    if (std::abs(tc.orientation.norm() - 1) > 1e-6) t.fail("target.orientation", "must be a unit quaternion (w, x, y, z)");
    unit(tc.orientation);
  }
  {
    Section d = top.section("disturbance");
    DisturbanceConfig& dc = s.disturbance;
    d.boolean("enabled", dc.enabled);
    d.number("time", dc.time, 0);
    d.integer("joint", dc.joint, 1, kMaxJoints);
    d.number("delta_velocity", dc.delta_velocity, -100, 100);
    d.done();
  }
  if (top.has("trajectory")) read_trajectory(top.section("trajectory"), s.trajectory);
  else top.child("trajectory");
  top.done();
  return s;
}

void json_number(std::ostringstream& o, double v) {  // shortest text that parses back to the same bits
  char buf[32];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  o.write(buf, r.ptr - buf);
}
template <typename V>
void json_vector(std::ostringstream& o, const V& v) {
  o << "[";
  for (int i = 0; i < v.size(); ++i) {
    if (i) o << ", ";
    json_number(o, v[i]);
  }
  o << "]";
}
std::string json_string(const std::string& s) {
  std::string r = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\') r += '\\', r += c;
    else if (static_cast<unsigned char>(c) < 0x20) {
      char b[8];
      std::snprintf(b, sizeof b, "\\u%04x", c);
      r += b;
    } else r += c;
  }
  return r + "\"";
}

nlohmann::json vec_json(const Eigen::Vector3d& v) { return nlohmann::json::array({v[0], v[1], v[2]}); }

// Only the keys of the kind, so that a logged trajectory reads back as the same configuration.
nlohmann::json trajectory_json(const TrajectoryConfig& t) {
  nlohmann::json j;
  j["kind"] = to_string(t.kind);
  j["start"] = t.start;
  if (t.has_from) j["from"] = vec_json(t.from);
  if (t.has_origin) j["origin_utime"] = t.origin_utime;
  if (t.kind == TrajectoryKind::Line) {
    j["to"] = vec_json(t.to);
    j["duration"] = t.duration;
  } else if (t.kind == TrajectoryKind::Circle) {
    j["center"] = vec_json(t.center);
    j["radius"] = t.radius;
    j["normal"] = vec_json(t.normal);
    j["period"] = t.period;
    j["turns"] = t.turns;
    j["ramp"] = t.ramp;
  } else if (t.kind == TrajectoryKind::Waypoints) {
    j["points"] = nlohmann::json::array();
    for (int k = 0; k < t.num_points; ++k) j["points"].push_back(vec_json(t.points[k]));
    j["max_velocity"] = t.max_velocity;
    j["max_acceleration"] = t.max_acceleration;
    j["max_jerk"] = t.max_jerk;
    if (t.dwell != 0) j["dwell"] = t.dwell;  // (absent: the layout logged before the key)
  } else if (t.kind == TrajectoryKind::Samples) {
    if (!t.file.empty()) j["file"] = t.file;
    j["samples"] = nlohmann::json::array();
    for (int k = 0; t.samples && k < t.samples->rows; ++k) {
      const size_t i = size_t(k);
      const SampleTable& st = *t.samples;
      j["samples"].push_back({st.t[i], st.p[i][0], st.p[i][1], st.p[i][2], st.v[i][0], st.v[i][1], st.v[i][2],
                              st.a[i][0], st.a[i][1], st.a[i][2]});
    }
  }
  return j;
}

}  // namespace

Scenario parse_scenario(const std::string& text, const std::string& src, const std::vector<std::string>& sets) {
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw ConfigError(src + ": not valid YAML (line " + std::to_string(e.mark.line + 1) + ": " + e.msg + ")");
  }
  if (!root || root.IsNull()) root = YAML::Node(YAML::NodeType::Map);
  if (!root.IsMap()) throw ConfigError(src + ": the file must be a mapping of keys");
  for (const std::string& set : sets) apply_set(root, set, src);
  Scenario s = from_node(root, src);
  if (s.name.empty()) {
    std::string base = src.substr(src.find_last_of('/') + 1);
    s.name = base.substr(0, base.find('.'));
  }
  if (s.robot_path.empty() || !file_exists(s.robot_path)) s.robot_path = resolve_robot(s.robot, src);
  if (!s.mjcf.empty()) {
    s.mjcf = resolve_robot(s.mjcf, src);
    if (s.plant.engine != "mujoco") throw ConfigError(src + ": robot.mjcf needs plant.engine: mujoco");
  }
  for (const auto& [key, value] : {std::pair<const char*, const std::string*>{"name", &s.name}, {"description", &s.description},
                                   {"robot", &s.robot}, {"robot.tool_link", &s.tool_link}, {"robot_path", &s.robot_path}})
    if (!valid_utf8(*value)) throw ConfigError(src + ": " + key + " is not valid UTF-8 text");
  return s;
}

Scenario load_scenario(const std::string& path, const std::vector<std::string>& sets) {
  std::ifstream in(path);
  if (!in) throw ConfigError(path + ": cannot open the configuration file");
  std::stringstream ss;
  ss << in.rdbuf();
  return parse_scenario(ss.str(), path, sets);
}

std::string to_json(const Scenario& s) {
  std::ostringstream o;
  const ControllerConfig& c = s.controller;
  const DampingParams& d = c.damping_params;
  auto shape = [&](const char* name, const DampingShape& sh) {
    o << json_string(name) << ": {\"rho_max\": ";
    json_number(o, sh.rho_max);
    o << ", \"epsilon\": ";
    json_number(o, sh.epsilon);
    o << "}";
  };
  o << "{\"name\": " << json_string(s.name) << ", \"description\": " << json_string(s.description)
    << ", \"robot\": ";
  if (s.robot_mapping)
    o << "{\"urdf\": " << json_string(s.robot) << ", \"tool_link\": " << json_string(s.tool_link)
      << (s.mjcf.empty() ? "" : ", \"mjcf\": " + json_string(s.mjcf)) << "}";
  else
    o << json_string(s.robot);
  o << ", \"robot_path\": " << json_string(s.robot_path) << ", \"duration\": ";
  json_number(o, s.duration);
  o << ", \"gravity\": ";
  json_vector(o, s.gravity);
  o << ",\n \"controller\": {\"scheme\": \"" << to_string(c.scheme) << "\", \"variant\": \"" << to_string(c.variant)
    << "\", \"task\": \"" << to_string(c.task) << "\", \"damping\": \"" << to_string(c.damping)
    << "\", \"orientation_error\": \"" << to_string(c.orientation_error) << "\", \"limits\": \""
    << to_string(c.limits) << "\", \"position_limits\": " << (c.position_limits ? "true" : "false")
    << ", \"arrival_rate\": " << (c.arrival_rate ? "true" : "false")
    << ", \"period\": ";
  json_number(o, c.period);
  o << ", \"kp\": ";
  json_number(o, c.kp);
  o << ", \"kd\": ";
  json_number(o, c.kd);
  o << ", \"delta\": ";
  json_number(o, c.delta);
  o << ", \"watchdog_periods\": " << c.watchdog_periods << ", \"phase_lag\": ";
  json_number(o, c.phase_lag);
  if (c.has_hold) {
    o << ", \"hold_q456\": ";
    json_vector(o, c.hold_q456);
  }
  o << ", \"damping_params\": {";
  shape("rho1", d.rho1);
  o << ", ";
  shape("rho2", d.rho2);
  o << ", ";
  shape("rho3", d.rho3);
  o << ", ";
  shape("rho4", d.rho4);
  o << ", \"s5_scale\": ";
  json_number(o, d.s5_scale);
  o << "}},\n \"plant\": {";
  const PlantConfig& p = s.plant;
  if (p.engine != "ode") o << "\"engine\": " << json_string(p.engine) << ", ";  // the default stays unwritten
  o << "\"physics_step\": ";
  json_number(o, p.physics_step);
  o << ", \"enforce_torque_limits\": " << (p.enforce_torque_limits ? "true" : "false")
    << ", \"enforce_position_limits\": " << (p.enforce_position_limits ? "true" : "false")
    << ", \"torque_limit_action\": \"" << (p.reject_over_limit ? "reject" : "clip") << "\", \"lockstep_timeout\": ";
  json_number(o, p.lockstep_timeout);
  o << ", \"lockstep_max_rate\": ";
  json_number(o, p.lockstep_max_rate);
  o << ", \"lockstep_resends\": " << p.lockstep_resends << ", \"stale_periods\": " << p.stale_periods
    << ", \"mismatch\": {\"friction\": ";
  json_vector(o, p.friction);
  o << ", \"payload\": ";
  json_number(o, p.payload);
  o << ", \"torque_noise\": ";
  json_number(o, p.torque_noise);
  o << ", \"seed\": " << p.noise_seed << "}},\n \"initial\": {";
  const InitialConfig& i = s.initial;
  if (i.has_joints) {
    o << "\"joints\": ";
    json_vector(o, i.joints);
    o << ", ";
  }
  if (i.velocities.size() > 0) {
    o << "\"velocities\": ";
    json_vector(o, i.velocities);
    o << ", ";
  }
  if (i.null_speed != 0) {
    o << "\"null_speed\": ";
    json_number(o, i.null_speed);
    o << ", ";
  }
  if (i.has_position) {
    o << "\"position\": ";
    json_vector(o, i.position);
    o << ", ";
  }
  o << "\"orientation\": ";
  json_vector(o, i.orientation);
  o << ", \"arm\": \"" << (i.arm < 0 ? "right" : "left") << "\", \"elbow\": \"" << (i.elbow > 0 ? "up" : "down")
    << "\", \"singular_offset\": ";
  json_number(o, i.singular_offset);
  o << "},\n \"target\": {";
  if (s.target.has_position) {
    o << "\"position\": ";
    json_vector(o, s.target.position);
    o << ", ";
  }
  o << "\"orientation\": ";
  json_vector(o, s.target.orientation);
  o << ", \"use_orientation\": " << (s.target.use_orientation ? "true" : "false") << "},\n \"disturbance\": {\"enabled\": " << (s.disturbance.enabled ? "true" : "false") << ", \"time\": ";
  json_number(o, s.disturbance.time);
  o << ", \"joint\": " << s.disturbance.joint << ", \"delta_velocity\": ";
  json_number(o, s.disturbance.delta_velocity);
  o << "}";
  if (s.trajectory.kind != TrajectoryKind::None) o << ",\n \"trajectory\": " << trajectory_json(s.trajectory).dump();
  o << "}\n";
  return o.str();
}

}  // namespace hdrac
