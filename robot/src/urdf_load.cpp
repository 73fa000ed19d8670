// URDF -> ModelN through tinyxml2. The URDF is a tree; the model is its path from the root link to the tool
// link, which must hold 6 or 7 revolute (or continuous) joints and any number of fixed ones. Fixed joints on
// the path are folded into the next joint's origin (or the tool pose); every link off the path, and every
// link behind the last moving joint, is merged rigidly into the body it hangs from, its own joints held at 0
// (gripper fingers). A joint axis other than z is folded into a constant rotation of the joint frame, so
// every routine turns about z. Every failure is one line naming the file and the problem.
#include <tinyxml2.h>

#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <set>
#include <sstream>
#include <vector>

#include "hdrac/robot/model.hpp"

namespace hdrac::robot {
namespace {

struct RawJoint {
  std::string name, type, parent, child;
  std::string mimic;  // the joint it mimics (<mimic joint=...>), empty if none
  Pose origin;
  Vec3 axis{1, 0, 0};  // the URDF default
  bool has_limit = false;
  double lower = 0, upper = 0, effort = 0, velocity = 0;
};

struct RawLink {
  std::string name;
  double mass = 0;
  Vec3 com = Vec3::Zero();      // link frame
  Mat3 inertia = Mat3::Zero();  // about the centre of mass, link-frame axes
};

// A pose that knows when it is exactly the identity, so that folding nothing changes no bit.
struct Placement {
  Pose pose;
  bool identity = true;
};
Placement then(const Placement& a, const Pose& b, bool b_identity) {
  if (b_identity) return a;
  if (a.identity) return {b, false};
  return {a.pose * b, false};
}

// The path root -> tool link, before it is sized into a ModelN.
struct Chain {
  std::string name, root, tool_link;
  std::vector<Joint> joints;
  std::vector<Link> links;
  Pose tool;
  std::vector<std::string> locked;
};

[[noreturn]] void fail(const std::string& src, const std::string& what) { throw ModelError(src + ": " + what); }

// The largest magnitude of a length, a mass or an inertia entry (m, kg, kg m^2): far beyond any arm, and
// small enough that the inertias folded from them (m |d|^2) and the dynamics built on them stay finite;
// finite but larger numbers (1e201 m) made the model's mass matrix infinite.
constexpr double kMaxMagnitude = 1e6;

Vec3 parse_vec3(const std::string& src, const char* text, const std::string& where, double bound = INFINITY) {
  Vec3 v = Vec3::Zero();
  if (!text) return v;
  std::istringstream in(text);
  for (int i = 0; i < 3; ++i)
    if (!(in >> v[i]) || !std::isfinite(v[i])) fail(src, where + " needs three finite numbers, got \"" + text + "\"");
  if (v.cwiseAbs().maxCoeff() > bound)
    fail(src, where + " is beyond " + std::to_string(int(bound)) + " in magnitude: \"" + text + "\"");
  std::string rest;
  if (in >> rest) fail(src, where + " has more than three numbers: \"" + std::string(text) + "\"");
  return v;
}

Mat3 rpy_to_matrix(const Vec3& rpy) {
  return (Eigen::AngleAxisd(rpy[2], Vec3::UnitZ()) * Eigen::AngleAxisd(rpy[1], Vec3::UnitY()) *
          Eigen::AngleAxisd(rpy[0], Vec3::UnitX()))
      .toRotationMatrix();
}

Pose parse_origin(const std::string& src, const tinyxml2::XMLElement* parent, const std::string& where) {
  Pose p;
  const tinyxml2::XMLElement* o = parent->FirstChildElement("origin");
  if (!o) return p;
  p.p = parse_vec3(src, o->Attribute("xyz"), where + " origin xyz", kMaxMagnitude);
  p.R = rpy_to_matrix(parse_vec3(src, o->Attribute("rpy"), where + " origin rpy"));
  return p;
}

double number_attr(const std::string& src, const tinyxml2::XMLElement* e, const char* name,
                   const std::string& where, bool required, double bound = INFINITY) {
  const char* t = e ? e->Attribute(name) : nullptr;
  if (!t) {
    if (required) fail(src, where + " lacks attribute " + name);
    return 0.0;
  }
  char* end = nullptr;
  double v = std::strtod(t, &end);
  if (end == t || *end != '\0' || !std::isfinite(v)) fail(src, where + " " + name + " is not a finite number: \"" + t + "\"");
  if (std::abs(v) > bound) fail(src, where + " " + name + " is beyond " + std::to_string(int(bound)) + " in magnitude: \"" + t + "\"");
  return v;
}

bool near(double a, double b) { return std::abs(a - b) < 1e-9; }
bool near(const Mat3& a, const Mat3& b) { return (a - b).cwiseAbs().maxCoeff() < 1e-9; }

Mat3 rot_x(double a) { return Eigen::AngleAxisd(a, Vec3::UnitX()).toRotationMatrix(); }

// A rotation whose z column is the unit vector a: exact (signed permutations) when a is a coordinate axis.
Mat3 align_z_to(const Vec3& a) {
  int k = 0;  // the coordinate axis least aligned with a
  for (int i = 1; i < 3; ++i)
    if (std::abs(a[i]) < std::abs(a[k])) k = i;
  const Vec3 u = a.cross(Vec3::Unit(k)).normalized();
  Mat3 R;
  R.col(0) = u;
  R.col(1) = a.cross(u);
  R.col(2) = a;
  return R;
}

// Inertia of a point mass m at offset d about the origin: m (|d|^2 E - d d^T).
Mat3 point_inertia(double m, const Vec3& d) { return m * (d.squaredNorm() * Mat3::Identity() - d * d.transpose()); }

// Adds a link's inertial, placed at `at` in the body's joint frame, to the body (parallel-axis theorem). The
// first one is copied as it is when its placement is the identity.
void merge_inertial(Link& body, char& empty, const RawLink& l, const Placement& at) {
  if (l.mass == 0 && l.inertia.isZero(0)) return;
  const Vec3 c = at.identity ? l.com : at.pose.apply(l.com);
  const Mat3 I = at.identity ? l.inertia : Mat3(at.pose.R * l.inertia * at.pose.R.transpose());
  if (empty) {
    body.mass = l.mass;
    body.com = c;
    body.inertia = I;
    empty = 0;
    return;
  }
  const double M = body.mass + l.mass;
  const Vec3 C = M > 0 ? Vec3((body.mass * body.com + l.mass * c) / M) : body.com;
  body.inertia = body.inertia + point_inertia(body.mass, body.com - C) + I + point_inertia(l.mass, c - C);
  body.com = C;
  body.mass = M;
}

// A continuous joint may omit its <limit>, or the limit its effort and velocity; 0 is read the same way
// (many URDFs write effort="0" velocity="0" for "not given"). Both mean no limit: +infinity, which the
// controller's limit-aware law and the plant's drive read alike (robot/README.md).
double unbounded_if_unset(double limit) { return limit > 0 ? limit : std::numeric_limits<double>::infinity(); }

bool moving(const std::string& type) { return type == "revolute" || type == "continuous"; }

Chain read_chain(const std::string& xml, const std::string& src, const std::string& tool_link) {
  tinyxml2::XMLDocument doc;
  if (doc.Parse(xml.data(), xml.size()) != tinyxml2::XML_SUCCESS)
    fail(src, std::string("malformed XML: ") + (doc.ErrorStr() ? doc.ErrorStr() : "parse error"));
  const tinyxml2::XMLElement* robot = doc.FirstChildElement("robot");
  if (!robot) fail(src, "no <robot> element");

  Chain c;
  c.name = robot->Attribute("name") ? robot->Attribute("name") : "";
  c.tool_link = tool_link;

  std::map<std::string, RawLink> links;
  std::vector<std::string> link_order;
  for (auto* e = robot->FirstChildElement("link"); e; e = e->NextSiblingElement("link")) {
    const char* name = e->Attribute("name");
    if (!name) fail(src, "a <link> has no name");
    RawLink l;
    l.name = name;
    if (auto* in = e->FirstChildElement("inertial")) {
      const std::string where = std::string("link ") + name + " inertial";
      Pose o = parse_origin(src, in, where);
      l.mass = number_attr(src, in->FirstChildElement("mass"), "value", where + " mass", true, kMaxMagnitude);
      const auto* I = in->FirstChildElement("inertia");
      if (!I) fail(src, where + " has no <inertia>");
      Mat3 Ii;
      Ii << number_attr(src, I, "ixx", where, true, kMaxMagnitude), number_attr(src, I, "ixy", where, true, kMaxMagnitude),
          number_attr(src, I, "ixz", where, true, kMaxMagnitude), 0, number_attr(src, I, "iyy", where, true, kMaxMagnitude),
          number_attr(src, I, "iyz", where, true, kMaxMagnitude), 0, 0, number_attr(src, I, "izz", where, true, kMaxMagnitude);
      Ii(1, 0) = Ii(0, 1);
      Ii(2, 0) = Ii(0, 2);
      Ii(2, 1) = Ii(1, 2);
      if (l.mass < 0) fail(src, where + " has a negative mass");
      l.com = o.p;
      l.inertia = o.R * Ii * o.R.transpose();
    }
    if (!links.emplace(name, l).second) fail(src, std::string("link ") + name + " is defined twice");
    link_order.push_back(name);
  }

  std::vector<RawJoint> joints;
  std::set<std::string> joint_names;
  std::map<std::string, size_t> parent_joint;           // child link -> the joint that carries it
  std::map<std::string, std::vector<size_t>> children;  // parent link -> its child joints, in file order
  for (auto* e = robot->FirstChildElement("joint"); e; e = e->NextSiblingElement("joint")) {
    RawJoint j;
    j.name = e->Attribute("name") ? e->Attribute("name") : "";
    j.type = e->Attribute("type") ? e->Attribute("type") : "";
    const std::string where = "joint " + j.name;
    auto* p = e->FirstChildElement("parent");
    auto* ch = e->FirstChildElement("child");
    if (!p || !p->Attribute("link") || !ch || !ch->Attribute("link")) fail(src, where + " lacks a parent or child link");
    j.parent = p->Attribute("link");
    j.child = ch->Attribute("link");
    if (!links.count(j.parent) || !links.count(j.child)) fail(src, where + " names a link that does not exist");
    j.origin = parse_origin(src, e, where);
    if (auto* a = e->FirstChildElement("axis")) j.axis = parse_vec3(src, a->Attribute("xyz"), where + " axis");
    if (!joint_names.insert(j.name).second) fail(src, where + " is defined twice");
    if (auto* mim = e->FirstChildElement("mimic")) {
      j.mimic = mim->Attribute("joint") ? mim->Attribute("joint") : "";
      if (j.mimic.empty()) fail(src, where + " has a <mimic> without a joint attribute");
    }
    if (auto* lim = e->FirstChildElement("limit")) {
      j.has_limit = true;
      j.lower = number_attr(src, lim, "lower", where + " limit", false);
      j.upper = number_attr(src, lim, "upper", where + " limit", false);
      j.effort = number_attr(src, lim, "effort", where + " limit", j.type == "revolute");
      j.velocity = number_attr(src, lim, "velocity", where + " limit", j.type == "revolute");
      if (j.effort < 0 || j.velocity < 0) fail(src, where + " limit effort and velocity must not be negative");
    } else if (j.type == "revolute") {
      fail(src, where + " is revolute but has no <limit>");
    }
    if (parent_joint.count(j.child)) fail(src, "link " + j.child + " has two parent joints");
    parent_joint[j.child] = joints.size();
    children[j.parent].push_back(joints.size());
    joints.push_back(j);
  }

  for (const std::string& name : link_order)
    if (!parent_joint.count(name)) {
      if (!c.root.empty()) fail(src, "two root links (" + c.root + ", " + name + "): not a single tree");
      c.root = name;
    }
  if (c.root.empty()) fail(src, "no root link");

  const std::string chain_words = "the chain from " + c.root + " to " + tool_link;
  if (!links.count(tool_link)) {
    // Say what is wrong with a plain serial chain that lacks the tool link, joint by joint.
    std::string at = c.root;
    int revolute = 0;
    while (children.count(at) && children.at(at).size() == 1) {
      const RawJoint& j = joints[children.at(at)[0]];
      if (!moving(j.type) && j.type != "fixed")
        fail(src, "joint " + j.name + " has type \"" + j.type + "\"; only revolute, continuous and fixed are supported");
      revolute += moving(j.type);
      at = j.child;
    }
    fail(src, "no link named \"" + tool_link + "\" (the tool link; the chain from " + c.root + " ends at " + at +
                  " after " + std::to_string(revolute) + " revolute joints)");
  }

  // The path, root first.
  std::vector<size_t> path;
  for (std::string at = tool_link; at != c.root; at = joints[parent_joint.at(at)].parent) {
    if (path.size() > joints.size()) fail(src, "the joints form a cycle");
    path.insert(path.begin(), parent_joint.at(at));
  }

  std::map<std::string, int> body_of;         // link -> index of the moving body it is part of (-1: the base)
  std::map<std::string, Placement> place_of;  // link -> its frame in that body's joint frame
  body_of[c.root] = -1;
  place_of[c.root] = Placement{};
  Placement P;  // the current link in the current body's frame
  for (size_t idx : path) {
    const RawJoint& j = joints[idx];
    if (j.type == "fixed") {
      P = then(P, j.origin, false);
    } else if (moving(j.type)) {
      const std::string where = "joint " + j.name;
      if (!j.mimic.empty())
        fail(src, where + " mimics joint " + j.mimic + " on " + chain_words +
                      "; a <mimic> joint is supported only off the chain (held at 0 and merged)");
      const double n = j.axis.norm();
      if (!(std::abs(n - 1) < 1e-6)) fail(src, where + " axis must be a unit vector");
      Joint out;
      out.name = j.name;
      out.axis = n == 1 ? j.axis : Vec3(j.axis / n);
      const bool along_z = out.axis == Vec3::UnitZ();
      if (!along_z) out.align = align_z_to(out.axis);
      Placement at = then(P, j.origin, false);
      at = then(at, Pose{out.align, Vec3::Zero()}, along_z);
      out.origin = at.pose;
      if (j.type == "continuous") {
        out.lower = -std::numeric_limits<double>::infinity();
        out.upper = std::numeric_limits<double>::infinity();
      } else {
        out.lower = j.lower;
        out.upper = j.upper;
        if (!(j.lower < j.upper)) fail(src, where + " limit lower must be below upper");
      }
      out.effort = unbounded_if_unset(j.effort);
      out.velocity = unbounded_if_unset(j.velocity);
      c.joints.push_back(out);
      Link l;
      l.name = j.child;
      c.links.push_back(l);
      P = Placement{Pose{out.align.transpose(), Vec3::Zero()}, along_z};
    } else {
      fail(src, "joint " + j.name + " has type \"" + j.type + "\"; only revolute, continuous and fixed joints can be on " +
                    chain_words);
    }
    body_of[j.child] = int(c.joints.size()) - 1;
    place_of[j.child] = P;
  }
  if (c.joints.empty()) fail(src, chain_words + " has no revolute joint");
  c.tool = P.pose;

  // Links off the path hang from the body of their parent, their joints held at 0. In file order, so the
  // merge below is reproducible; a parent is always placed before its children by the sweep.
  std::vector<std::string> pending;
  for (const std::string& name : link_order)
    if (!body_of.count(name)) pending.push_back(name);
  while (!pending.empty()) {
    std::vector<std::string> later;
    for (const std::string& name : pending) {
      const RawJoint& j = joints[parent_joint.at(name)];
      if (!body_of.count(j.parent)) {
        later.push_back(name);
        continue;
      }
      body_of[name] = body_of.at(j.parent);
      place_of[name] = then(place_of.at(j.parent), j.origin, false);
      if (j.type != "fixed") c.locked.push_back(j.name);
    }
    if (later.size() == pending.size()) fail(src, "link " + later.front() + " is not connected to the root link");
    pending.swap(later);
  }

  // Each body: its own link first (as it is when its frame is the joint frame), then the rest in file order.
  std::vector<char> empty(c.links.size(), 1);
  for (size_t i = 0; i < c.links.size(); ++i) {
    const std::string& own = c.links[i].name;
    merge_inertial(c.links[i], empty[i], links.at(own), place_of.at(own));
  }
  for (const std::string& name : link_order) {
    const int b = body_of.at(name);
    if (b < 0 || name == c.links[size_t(b)].name) continue;
    merge_inertial(c.links[size_t(b)], empty[size_t(b)], links.at(name), place_of.at(name));
  }
  for (const Link& l : c.links)
    if (l.mass <= 0) fail(src, "link " + l.name + " needs a positive mass (with the links fixed to it)");
  return c;
}

std::string read_file(const std::string& path) {
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (!f) fail(path, "cannot open the file");
  std::string xml;
  char buf[4096];
  size_t n;
  while ((n = std::fread(buf, 1, sizeof buf, f)) > 0) xml.append(buf, n);
  std::fclose(f);
  return xml;
}

// Figure 3's lengths, if the joint origins have the PUMA 560's modified-DH shape.
PumaGeometry read_puma_geometry(const Model& m) {
  PumaGeometry g;
  const auto& j = m.joints;
  const double h = M_PI / 2;
  bool ok = near(j[0].origin.R, Mat3::Identity()) && j[0].origin.p.norm() < 1e-9 &&
            near(j[1].origin.R, rot_x(-h)) && near(j[1].origin.p.x(), 0) && near(j[1].origin.p.z(), 0) &&
            near(j[2].origin.R, Mat3::Identity()) && near(j[2].origin.p.y(), 0) &&
            near(j[3].origin.R, rot_x(h)) && near(j[3].origin.p.z(), 0) &&
            near(j[4].origin.R, rot_x(-h)) && j[4].origin.p.norm() < 1e-9 &&
            near(j[5].origin.R, rot_x(h)) && j[5].origin.p.norm() < 1e-9 &&
            near(m.tool.R, Mat3::Identity()) && near(m.tool.p.x(), 0) && near(m.tool.p.y(), 0);
  if (!ok) return g;
  g.d2 = j[1].origin.p.y();
  g.b3 = j[2].origin.p.x();
  g.d3 = -j[2].origin.p.z();
  g.b4 = -j[3].origin.p.x();
  g.d4 = -j[3].origin.p.y();
  g.h7 = m.tool.p.z();
  g.valid = g.b3 > 0 && g.d4 > 0;
  return g;
}

// The first joint frame whose origin lies on the axes of all later joints. Checked at q = 0, which holds for
// every q: each later axis is fixed in the body before it, and the point is on every axis in between.
template <int N>
int find_wrist_frame(const ModelN<N>& m) {
  KinematicsN<N> k;
  forward_kinematics(m, VecOf<N>::Zero(), k);
  for (int w = 1; w < N; ++w) {
    bool on_all = true;
    for (int j = w + 1; j < N && on_all; ++j) {
      const Vec3 d = k.frame[size_t(w)].p - k.frame[size_t(j)].p, z = k.frame[size_t(j)].R.col(2);
      on_all = (d - d.dot(z) * z).norm() < 1e-9;
    }
    if (on_all) return w;
  }
  return N - 1;
}

template <int N>
ModelN<N> from_chain(Chain&& c, const std::string& src) {
  if (int(c.joints.size()) != N)
    fail(src, "the chain from " + c.root + " to " + c.tool_link + " has " + std::to_string(c.joints.size()) +
                  " revolute joints; this model needs " + std::to_string(N) + " (load_any picks the size)");
  ModelN<N> m;
  m.source = src;
  m.name = c.name;
  m.root_link = c.root;
  m.tool_link = c.tool_link;
  for (int i = 0; i < N; ++i) {
    m.joints[size_t(i)] = std::move(c.joints[size_t(i)]);
    m.links[size_t(i)] = std::move(c.links[size_t(i)]);
  }
  m.tool = c.tool;
  m.locked_joints = std::move(c.locked);
  m.wrist_frame = find_wrist_frame(m);
  if constexpr (N == 6) m.puma = read_puma_geometry(m);
  return m;
}

}  // namespace

template <int N>
ModelN<N> ModelN<N>::load(const std::string& path, const std::string& tool_link) {
  return from_urdf_string(read_file(path), path, tool_link);
}

template <int N>
ModelN<N> ModelN<N>::from_urdf_string(const std::string& xml, const std::string& src, const std::string& tool_link) {
  return from_chain<N>(read_chain(xml, src, tool_link), src);
}

AnyModel any_from_urdf_string(const std::string& xml, const std::string& src, const std::string& tool_link) {
  Chain c = read_chain(xml, src, tool_link);
  if (c.joints.size() == 7) return from_chain<7>(std::move(c), src);
  if (c.joints.size() == 6) return from_chain<6>(std::move(c), src);
  fail(src, "the chain from " + c.root + " to " + tool_link + " has " + std::to_string(c.joints.size()) +
                " revolute joints; 6 or 7 are supported");
}

AnyModel load_any(const std::string& path, const std::string& tool_link) {
  return any_from_urdf_string(read_file(path), path, tool_link);
}

int urdf_dof(const std::string& path, const std::string& tool_link) {
  return int(read_chain(read_file(path), path, tool_link).joints.size());
}

template <int N>
typename ModelN<N>::Vec ModelN<N>::effort_limits() const {
  Vec v;
  for (int i = 0; i < N; ++i) v[i] = joints[size_t(i)].effort;
  return v;
}
template <int N>
typename ModelN<N>::Vec ModelN<N>::lower_limits() const {
  Vec v;
  for (int i = 0; i < N; ++i) v[i] = joints[size_t(i)].lower;
  return v;
}
template <int N>
typename ModelN<N>::Vec ModelN<N>::upper_limits() const {
  Vec v;
  for (int i = 0; i < N; ++i) v[i] = joints[size_t(i)].upper;
  return v;
}
template <int N>
typename ModelN<N>::Vec ModelN<N>::velocity_limits() const {
  Vec v;
  for (int i = 0; i < N; ++i) v[i] = joints[size_t(i)].velocity;
  return v;
}

template struct ModelN<6>;
template struct ModelN<7>;

}  // namespace hdrac::robot
