// URDF -> Model through tinyxml2. The chain must be: root link -> 6 revolute joints about their z axes ->
// one fixed joint -> link "tool". Every failure is one line naming the file and the problem.
#include <tinyxml2.h>

#include <cmath>
#include <cstdio>
#include <map>
#include <sstream>
#include <vector>

#include "hdrac/robot/model.hpp"

namespace hdrac::robot {
namespace {

struct RawJoint {
  std::string name, type, parent, child;
  Pose origin;
  Vec3 axis{0, 0, 1};
  double lower = 0, upper = 0, effort = 0, velocity = 0;
};

[[noreturn]] void fail(const std::string& src, const std::string& what) {
  throw ModelError(src + ": " + what);
}

Vec3 parse_vec3(const std::string& src, const char* text, const std::string& where) {
  Vec3 v = Vec3::Zero();
  if (!text) return v;
  std::istringstream in(text);
  for (int i = 0; i < 3; ++i)
    if (!(in >> v[i]) || !std::isfinite(v[i])) fail(src, where + " needs three finite numbers, got \"" + text + "\"");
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
  p.p = parse_vec3(src, o->Attribute("xyz"), where + " origin xyz");
  p.R = rpy_to_matrix(parse_vec3(src, o->Attribute("rpy"), where + " origin rpy"));
  return p;
}

double number_attr(const std::string& src, const tinyxml2::XMLElement* e, const char* name,
                   const std::string& where, bool required) {
  const char* t = e ? e->Attribute(name) : nullptr;
  if (!t) {
    if (required) fail(src, where + " lacks attribute " + name);
    return 0.0;
  }
  char* end = nullptr;
  double v = std::strtod(t, &end);
  if (end == t || *end != '\0' || !std::isfinite(v)) fail(src, where + " " + name + " is not a finite number: \"" + t + "\"");
  return v;
}

bool near(double a, double b) { return std::abs(a - b) < 1e-9; }
bool near(const Mat3& a, const Mat3& b) { return (a - b).cwiseAbs().maxCoeff() < 1e-9; }

Mat3 rot_x(double a) { return Eigen::AngleAxisd(a, Vec3::UnitX()).toRotationMatrix(); }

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

}  // namespace

Model Model::load(const std::string& path) {
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (!f) fail(path, "cannot open the file");
  std::string xml;
  char buf[4096];
  size_t n;
  while ((n = std::fread(buf, 1, sizeof buf, f)) > 0) xml.append(buf, n);
  std::fclose(f);
  return from_urdf_string(xml, path);
}

Model Model::from_urdf_string(const std::string& xml, const std::string& src) {
  tinyxml2::XMLDocument doc;
  if (doc.Parse(xml.data(), xml.size()) != tinyxml2::XML_SUCCESS)
    fail(src, std::string("malformed XML: ") + (doc.ErrorStr() ? doc.ErrorStr() : "parse error"));
  const tinyxml2::XMLElement* robot = doc.FirstChildElement("robot");
  if (!robot) fail(src, "no <robot> element");

  Model m;
  m.source = src;
  m.name = robot->Attribute("name") ? robot->Attribute("name") : "";

  std::map<std::string, Link> links;
  for (auto* e = robot->FirstChildElement("link"); e; e = e->NextSiblingElement("link")) {
    const char* name = e->Attribute("name");
    if (!name) fail(src, "a <link> has no name");
    Link l;
    l.name = name;
    if (auto* in = e->FirstChildElement("inertial")) {
      const std::string where = std::string("link ") + name + " inertial";
      Pose o = parse_origin(src, in, where);
      l.mass = number_attr(src, in->FirstChildElement("mass"), "value", where + " mass", true);
      const auto* I = in->FirstChildElement("inertia");
      if (!I) fail(src, where + " has no <inertia>");
      Mat3 Ii;
      Ii << number_attr(src, I, "ixx", where, true), number_attr(src, I, "ixy", where, true),
          number_attr(src, I, "ixz", where, true), 0, number_attr(src, I, "iyy", where, true),
          number_attr(src, I, "iyz", where, true), 0, 0, number_attr(src, I, "izz", where, true);
      Ii(1, 0) = Ii(0, 1);
      Ii(2, 0) = Ii(0, 2);
      Ii(2, 1) = Ii(1, 2);
      if (l.mass < 0) fail(src, where + " has a negative mass");
      l.com = o.p;
      l.inertia = o.R * Ii * o.R.transpose();
    }
    if (!links.emplace(name, l).second) fail(src, std::string("link ") + name + " is defined twice");
  }

  std::map<std::string, RawJoint> by_parent;  // parent link -> its one child joint
  std::map<std::string, int> child_count;
  for (auto* e = robot->FirstChildElement("joint"); e; e = e->NextSiblingElement("joint")) {
    RawJoint j;
    j.name = e->Attribute("name") ? e->Attribute("name") : "";
    j.type = e->Attribute("type") ? e->Attribute("type") : "";
    const std::string where = "joint " + j.name;
    auto* p = e->FirstChildElement("parent");
    auto* c = e->FirstChildElement("child");
    if (!p || !p->Attribute("link") || !c || !c->Attribute("link")) fail(src, where + " lacks a parent or child link");
    j.parent = p->Attribute("link");
    j.child = c->Attribute("link");
    if (!links.count(j.parent) || !links.count(j.child)) fail(src, where + " names a link that does not exist");
    j.origin = parse_origin(src, e, where);
    if (auto* a = e->FirstChildElement("axis")) j.axis = parse_vec3(src, a->Attribute("xyz"), where + " axis");
    if (auto* lim = e->FirstChildElement("limit")) {
      j.lower = number_attr(src, lim, "lower", where + " limit", false);
      j.upper = number_attr(src, lim, "upper", where + " limit", false);
      j.effort = number_attr(src, lim, "effort", where + " limit", j.type == "revolute");
      j.velocity = number_attr(src, lim, "velocity", where + " limit", j.type == "revolute");
    } else if (j.type == "revolute") {
      fail(src, where + " is revolute but has no <limit>");
    }
    if (by_parent.count(j.parent)) fail(src, "link " + j.parent + " has two child joints: not a serial chain");
    if (++child_count[j.child] > 1) fail(src, "link " + j.child + " has two parent joints");
    by_parent.emplace(j.parent, j);
  }

  std::string root;
  for (auto& [name, l] : links)
    if (!child_count.count(name)) {
      if (!root.empty()) fail(src, "two root links (" + root + ", " + name + "): not a single serial chain");
      root = name;
    }
  if (root.empty()) fail(src, "no root link");

  std::string at = root;
  int revolute = 0;
  bool have_tool = false;
  while (by_parent.count(at)) {
    const RawJoint& j = by_parent.at(at);
    if (j.type == "revolute") {
      if (have_tool) fail(src, "joint " + j.name + " comes after the fixed tool joint");
      if (revolute == kDof) fail(src, "more than 6 revolute joints");
      if ((j.axis - Vec3::UnitZ()).norm() > 1e-12)
        fail(src, "joint " + j.name + " axis must be \"0 0 1\" (joint frames carry the axis as z)");
      if (!(j.lower < j.upper)) fail(src, "joint " + j.name + " limit lower must be below upper");
      Joint& out = m.joints[revolute];
      out.name = j.name;
      out.origin = j.origin;
      out.lower = j.lower;
      out.upper = j.upper;
      out.effort = j.effort;
      out.velocity = j.velocity;
      m.links[revolute] = links.at(j.child);
      ++revolute;
    } else if (j.type == "fixed") {
      if (revolute != kDof) fail(src, "fixed joint " + j.name + " before the 6th revolute joint");
      if (have_tool) fail(src, "more than one fixed joint after joint 6");
      if (j.child != "tool") fail(src, "the fixed joint after joint 6 must lead to a link named \"tool\"");
      m.tool = j.origin;
      have_tool = true;
    } else {
      fail(src, "joint " + j.name + " has type \"" + j.type + "\"; only revolute and fixed are supported");
    }
    at = j.child;
  }
  if (revolute != kDof)
    fail(src, "the chain has " + std::to_string(revolute) + " revolute joints; a serial chain of 6 is required");
  if (!have_tool) fail(src, "no fixed joint to a link named \"tool\" after joint 6");
  if (by_parent.size() != static_cast<size_t>(kDof + 1)) fail(src, "joints outside the serial chain");
  for (int i = 0; i < kDof; ++i)
    if (m.links[i].mass <= 0) fail(src, "link " + m.links[i].name + " needs a positive mass");

  m.puma = read_puma_geometry(m);
  return m;
}

Vec6 Model::effort_limits() const {
  Vec6 v;
  for (int i = 0; i < kDof; ++i) v[i] = joints[i].effort;
  return v;
}
Vec6 Model::velocity_limits() const {
  Vec6 v;
  for (int i = 0; i < kDof; ++i) v[i] = joints[i].velocity;
  return v;
}
Vec6 Model::lower_limits() const {
  Vec6 v;
  for (int i = 0; i < kDof; ++i) v[i] = joints[i].lower;
  return v;
}
Vec6 Model::upper_limits() const {
  Vec6 v;
  for (int i = 0; i < kDof; ++i) v[i] = joints[i].upper;
  return v;
}

}  // namespace hdrac::robot
