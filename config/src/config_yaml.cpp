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
#include <map>
#include <set>
#include <sstream>
#include <utility>
#include <climits>
#include <cstdlib>
#include <cstring>
#include <sys/stat.h>

#include "hdrac/config/config_io.hpp"
#include "hdrac/config/config_schema.hpp"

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
  void integer(const std::string& key, long long& out, long long lo, long long hi) {
    YAML::Node n = child(key);
    if (!n || n.IsNull()) return;
    long long v;
    if (!n.IsScalar() || !YAML::convert<long long>::decode(n, v)) fail(full(key), "must be an integer, got \"" + dump(n) + "\"");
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
  // The index of the name given among `f`'s names; -1 when the key is absent or empty.
  int choice(const std::string& key, const Field& f) {
    std::string s;
    text(key, s);
    if (s.empty()) return -1;
    for (int i = 0; i < f.num_names; ++i)
      if (s == f.names[i]) return i;
    fail(full(key), "must be one of " + f.choices() + ", got \"" + s + "\"");
  }
  void vector(const std::string& key, double* out, int size) {
    YAML::Node n = child(key);
    if (!n || n.IsNull()) return;
    const std::string N = std::to_string(size);
    if (!n.IsSequence() || n.size() != static_cast<size_t>(size))
      fail(full(key), "must be a list of " + N + " numbers, got \"" + dump(n) + "\"");
    for (int i = 0; i < size; ++i) {
      double v;
      if (!n[i].IsScalar() || !YAML::convert<double>::decode(n[i], v) || !std::isfinite(v))
        fail(full(key), "must be a list of " + N + " finite numbers, got \"" + dump(n) + "\"");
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

std::string dir_of(const std::string& p);
constexpr long kMaxSamplesFileBytes = 1 << 20;  // 200 rows and their comments fit many times over

// One row of a samples table from its kSampleColumns numbers; `where` names the row in an error.
void sample_row(SampleTable& st, const double* v, int n, const std::string& where, const Section& t) {
  if (n != kSampleColumns && n != kSampleColumnsOriented)
    t.fail(t.full("file"), where + " has " + std::to_string(n) + " columns, not " + std::to_string(kSampleColumns) +
                               " (t, x, y, z, vx, vy, vz, ax, ay, az) or " + std::to_string(kSampleColumnsOriented) +
                               " (then qw, qx, qy, qz, wx, wy, wz, alx, aly, alz)");
  const bool oriented = n == kSampleColumnsOriented;
  if (st.rows > 0 && oriented != st.oriented)
    t.fail(t.full("file"), where + " has " + std::to_string(n) + " columns, the rows before it " +
                               std::to_string(st.oriented ? kSampleColumnsOriented : kSampleColumns));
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
  st.oriented = oriented;
  if (oriented) {
    Eigen::Vector4d q(v[10], v[11], v[12], v[13]);
    if (std::abs(q.norm() - 1) > 1e-6)
      t.fail(t.full("file"), where + " columns 11-14 (qw, qx, qy, qz) are not a unit quaternion");
    unit(q);
    st.q[k] = q;
    st.w[k] = Eigen::Vector3d(v[14], v[15], v[16]);
    st.dw[k] = Eigen::Vector3d(v[17], v[18], v[19]);
  }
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
    double v[kSampleColumnsOriented + 1];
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
      if (n < kSampleColumnsOriented + 1) v[n] = x;  // a longer row is refused by its count
      ++n;
      if (end == line.size()) break;
      pos = end + 1;
    }
    sample_row(st, v, n, where, t);
  }
  if (st.rows == 0) t.fail(t.full("file"), "\"" + shown + "\" holds no rows");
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


// The sections of one file, each read once: a key's section is made when its first key is read, and every
// section is checked for unknown keys at the end.
class Sections {
 public:
  Sections(const YAML::Node& root, const std::string& src) { all_.emplace("", Section(root, "", src)); }
  Section& at(const std::string& path) {
    auto it = all_.find(path);
    if (it != all_.end()) return it->second;
    const size_t dot = path.find_last_of('.');
    Section& parent = at(dot == std::string::npos ? "" : path.substr(0, dot));
    Section made = parent.section(dot == std::string::npos ? path : path.substr(dot + 1));
    return all_.emplace(path, std::move(made)).first->second;
  }
  void done() const {
    for (auto it = all_.rbegin(); it != all_.rend(); ++it) it->second.done();
  }

 private:
  std::map<std::string, Section> all_;
};

void read_points(Section& t, const std::string& key, TrajectoryConfig& tr) {
  YAML::Node n = t.child(key);
  const std::string want = "must be a list of 1 to " + std::to_string(kMaxWaypoints) +
                           " points [x, y, z] (m) or [x, y, z, qw, qx, qy, qz] (with the tool orientation)";
  if (!n || !n.IsSequence() || n.size() < 1 || n.size() > size_t(kMaxWaypoints)) t.fail(t.full(key), want);
  tr.num_points = int(n.size());
  for (size_t k = 0; k < n.size(); ++k) {
    if (!n[k].IsSequence() || (n[k].size() != 3 && n[k].size() != 7)) t.fail(t.full(key), want);
    double v[7];
    for (size_t i = 0; i < n[k].size(); ++i)
      if (!n[k][i].IsScalar() || !YAML::convert<double>::decode(n[k][i], v[i]) || !std::isfinite(v[i]))
        t.fail(t.full(key), want);
    tr.points[k] = Eigen::Vector3d(v[0], v[1], v[2]);
    tr.point_oriented[k] = n[k].size() == 7;
    if (tr.point_oriented[k]) {
      Eigen::Vector4d q(v[3], v[4], v[5], v[6]);
      if (std::abs(q.norm() - 1) > 1e-6)
        t.fail(t.full(key), "point " + std::to_string(k + 1) + ": its orientation is not a unit quaternion (w, x, y, z)");
      unit(q);
      tr.point_orientation[k] = q;
    }
  }
}

// Inline rows, as HDRAC_CONFIG carries them (then the file is not read).
void read_rows(Section& t, const std::string& key, TrajectoryConfig& tr) {
  YAML::Node n = t.child(key);
  if (!n || n.IsNull()) return;
  const std::string want = " of " + std::to_string(kSampleColumns) + " or " + std::to_string(kSampleColumnsOriented) + " numbers";
  if (!n.IsSequence() || n.size() < 1) t.fail(t.full(key), "must be a list of rows" + want);
  auto st = std::make_shared<SampleTable>();
  for (size_t k = 0; k < n.size(); ++k) {
    const std::string where = "samples row " + std::to_string(k + 1);
    if (!n[k].IsSequence() || n[k].size() > size_t(kSampleColumnsOriented + 1))
      t.fail(t.full("file"), where + " is not a row" + want);
    double v[kSampleColumnsOriented + 1];
    for (size_t i = 0; i < n[k].size(); ++i)
      if (!n[k][i].IsScalar() || !YAML::convert<double>::decode(n[k][i], v[i]))
        t.fail(t.full("file"), where + " column " + std::to_string(i + 1) + " is not a number");
    sample_row(*st, v, int(n[k].size()), where, t);
  }
  tr.samples = std::move(st);
}

// One key of the table from its section into s.
void read_field(const Field& f, Section& sec, const std::string& leaf, Scenario& s) {
  if (f.required && !sec.has(leaf)) sec.fail(sec.full(leaf), f.required);
  const bool given = sec.has(leaf);
  switch (f.type) {
    case FieldType::Number: sec.number(leaf, f.number(s), f.lo, f.hi, f.lo_open); break;
    case FieldType::Integer: {
      long long v = f.get_int(s);
      sec.integer(leaf, v, f.ilo, f.ihi);
      f.set_int(s, v);
      break;
    }
    case FieldType::Boolean: sec.boolean(leaf, f.boolean(s)); break;
    case FieldType::Text: sec.text(leaf, f.text(s)); break;
    case FieldType::Choice: {
      const int i = sec.choice(leaf, f);
      if (i >= 0) f.set_choice(s, i);
      else if (f.required) sec.fail(sec.full(leaf), f.required);
      break;
    }
    case FieldType::Vector: sec.vector(leaf, f.vector(s), f.size); break;
    case FieldType::JointList: sec.joint_list(leaf, f.joints(s)); break;
    case FieldType::Points: read_points(sec, leaf, s.trajectory); break;
    case FieldType::Rows: read_rows(sec, leaf, s.trajectory); break;
  }
  if (given && f.given) f.given(s);
}

bool starts_with(const char* key, const char* prefix) { return std::strncmp(key, prefix, std::strlen(prefix)) == 0; }

// Whether the table's key applies to s as read so far (or as it is, when writing): the robot's string or
// mapping form, the trajectory's block and its kind.
bool applies(const Field& f, const Scenario& s, bool has_trajectory) {
  if (std::strcmp(f.key, "robot") == 0) return !s.robot_mapping;
  if (starts_with(f.key, "robot.")) return s.robot_mapping;
  if (starts_with(f.key, "trajectory.")) return has_trajectory && (f.kind == TrajectoryKind::None || f.kind == s.trajectory.kind);
  return true;
}

// Checks that tie keys together, after every key is read.
void check(Scenario& s, Sections& sec, const std::string& src) {
  if (s.robot_mapping) {
    if (s.robot.empty()) sec.at("robot").fail("robot.urdf", "must name the robot's URDF");
    if (s.tool_link.empty()) sec.at("robot").fail("robot.tool_link", "must name a link of the URDF");
  }
  const double ratio = s.controller.period / s.plant.physics_step;
  if (std::abs(ratio - std::round(ratio)) > 1e-6 * ratio)
    sec.at("plant").fail("plant.physics_step", "must divide controller.period (" + std::to_string(s.controller.period) + " s)");
  for (auto [key, q] : {std::pair<const char*, Eigen::Vector4d*>{"initial.orientation", &s.initial.orientation},
                        {"target.orientation", &s.target.orientation}}) {
    if (std::abs(q->norm() - 1) > 1e-6) sec.at("").fail(key, "must be a unit quaternion (w, x, y, z)");
    unit(*q);
  }
  TrajectoryConfig& tr = s.trajectory;
  if (tr.has_from_orientation) {
    if (std::abs(tr.from_orientation.norm() - 1) > 1e-6)
      sec.at("trajectory").fail("trajectory.from_orientation", "must be a unit quaternion (w, x, y, z)");
    unit(tr.from_orientation);
  }
  if (tr.has_from_rates) {
    const char* key = "trajectory.from_velocity";
    if (tr.kind != TrajectoryKind::Line && tr.kind != TrajectoryKind::Waypoints)
      sec.at("trajectory").fail(key, "is taken by a line or waypoints only (a circle and samples start at rest)");
    if (tr.start != 0)
      sec.at("trajectory").fail(key, "needs start 0 (the motion would rest on its start point until start)");
    if (tr.from_velocity.cwiseAbs().maxCoeff() > 1e3)
      sec.at("trajectory").fail(key, "must be at most 1000 (m/s, rad/s) in each component");
    if (tr.from_acceleration.cwiseAbs().maxCoeff() > 1e5)
      sec.at("trajectory").fail("trajectory.from_acceleration", "must be at most 1e5 (m/s^2, rad/s^2) in each component");
  }
  if (tr.kind == TrajectoryKind::Circle && !(tr.normal.norm() > 1e-9))
    sec.at("trajectory").fail("trajectory.normal", "must be a non-zero vector");
  if (tr.kind == TrajectoryKind::Samples && !tr.samples) {
    Section& t = sec.at("trajectory");
    if (tr.file.empty()) t.fail(t.full("file"), "is needed by samples (a CSV file of t, x, y, z, vx, vy, vz, ax, ay, az)");
    // a trajectory that came over the bus names no file the daemon would open
    if (src == "HDRAC_TRAJECTORY") t.fail(t.full("file"), "is not read at run time: give the rows inline (samples)");
    auto st = std::make_shared<SampleTable>();
    read_samples_csv(tr.file[0] == '/' ? tr.file : dir_of(src) + "/" + tr.file, tr.file, *st, t);
    tr.samples = std::move(st);
  }
}

Scenario from_node(const YAML::Node& root, const std::string& src) {
  Scenario s;
  Sections sec(root, src);
  Section& top = sec.at("");
  if (top.is_map("robot")) {
    s.robot_mapping = true;
    s.robot.clear();
  }
  const bool has_trajectory = top.has("trajectory");
  if (!has_trajectory) top.child("trajectory");
  for (const Field& f : config_fields()) {
    if (!applies(f, s, has_trajectory)) continue;
    const std::string key = f.key;
    const size_t dot = key.find_last_of('.');
    read_field(f, sec.at(dot == std::string::npos ? "" : key.substr(0, dot)),
               dot == std::string::npos ? key : key.substr(dot + 1), s);
  }
  sec.done();
  check(s, sec, src);
  return s;
}

using Json = nlohmann::ordered_json;

Json field_json(const Field& f, const Scenario& cs) {
  Scenario& s = const_cast<Scenario&>(cs);  // the accessors are read here, never written
  switch (f.type) {
    case FieldType::Number: return f.number(s);
    case FieldType::Integer: return f.get_int(s);
    case FieldType::Boolean: return f.boolean(s);
    case FieldType::Text: return f.text(s);
    case FieldType::Choice: return f.names[f.get_choice(s)];
    case FieldType::Vector: return std::vector<double>(f.vector(s), f.vector(s) + f.size);
    case FieldType::JointList: {
      const JointList& v = f.joints(s);
      return std::vector<double>(v.data(), v.data() + v.size());
    }
    case FieldType::Points: {
      Json j = Json::array();
      for (int k = 0; k < s.trajectory.num_points; ++k) {
        const Eigen::Vector3d& p = s.trajectory.points[k];
        Json point = {p[0], p[1], p[2]};
        if (s.trajectory.point_oriented[k])
          for (int i = 0; i < 4; ++i) point.push_back(s.trajectory.point_orientation[k][i]);
        j.push_back(std::move(point));
      }
      return j;
    }
    case FieldType::Rows: {
      Json j = Json::array();
      for (int k = 0; s.trajectory.samples && k < s.trajectory.samples->rows; ++k) {
        const size_t i = size_t(k);
        const SampleTable& st = *s.trajectory.samples;
        Json row = {st.t[i], st.p[i][0], st.p[i][1], st.p[i][2], st.v[i][0], st.v[i][1], st.v[i][2], st.a[i][0],
                    st.a[i][1], st.a[i][2]};
        if (st.oriented) {
          for (int c = 0; c < 4; ++c) row.push_back(st.q[i][c]);
          for (int c = 0; c < 3; ++c) row.push_back(st.w[i][c]);
          for (int c = 0; c < 3; ++c) row.push_back(st.dw[i][c]);
        }
        j.push_back(std::move(row));
      }
      return j;
    }
  }
  return nullptr;
}

// The layout of HDRAC_CONFIG: ", " and ": " between items, each top-level block on a line of its own.
void write(std::string& out, const Json& v, int depth) {
  if (v.is_object()) {
    out += '{';
    bool first = true;
    for (auto it = v.begin(); it != v.end(); ++it) {
      if (!first) out += depth == 0 && it.value().is_object() && it.key() != "robot" ? ",\n " : ", ";
      first = false;
      out += Json(it.key()).dump(-1, ' ', false, Json::error_handler_t::replace);
      out += ": ";
      write(out, it.value(), depth + 1);
    }
    out += '}';
  } else if (v.is_array()) {
    out += '[';
    for (size_t i = 0; i < v.size(); ++i) {
      if (i) out += ", ";
      write(out, v[i], depth + 1);
    }
    out += ']';
  } else {
    out += v.dump(-1, ' ', false, Json::error_handler_t::replace);
  }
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

namespace {

Json config_json(const Scenario& s) {
  Json root = Json::object();
  const bool has_trajectory = s.trajectory.kind != TrajectoryKind::None;
  for (const Field& f : config_fields()) {
    if (!applies(f, s, has_trajectory) || (f.present && !f.present(s))) continue;
    Json* at = &root;
    const std::string key = f.key;
    size_t from = 0;
    for (size_t dot; (dot = key.find('.', from)) != std::string::npos; from = dot + 1) at = &(*at)[key.substr(from, dot - from)];
    (*at)[key.substr(from)] = field_json(f, s);
  }
  return root;
}

std::string text(const Json& root) {
  std::string out;
  write(out, root, 0);
  return out + "\n";
}

}  // namespace

std::string to_json(const Scenario& s) { return text(config_json(s)); }

std::string to_json(const Scenario& s, const std::string& engine_version) {
  Json root = config_json(s), plant = Json::object();
  for (auto it = root["plant"].begin(); it != root["plant"].end(); ++it) {
    plant[it.key()] = it.value();
    if (it.key() == "engine") plant["engine_version"] = engine_version;
  }
  root["plant"] = std::move(plant);
  return text(root);
}

void apply_lockstep(Scenario& s) { s.controller.measured_interval = false; }

}  // namespace hdrac
