#include "hdrac/plant/mujoco_world.hpp"

#include "hdrac/plant/payload.hpp"

#include <mujoco/mujoco.h>
#include <tinyxml2.h>

#include <Eigen/Eigenvalues>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <algorithm>
#include <fstream>
#include <sstream>

namespace hdrac::plant {
using robot::Mat3;
using robot::Vec3;
namespace {

// MuJoCo's fatal errors would exit() without a word of the plant: report them in one line with the plant's
// fault status.
void mujoco_fatal(const char* msg) {
  std::fprintf(stderr, "hdrac-plant: fault: MuJoCo error: %s; stopping\n", msg);
  std::_Exit(3);
}
void mujoco_warning(const char* msg) { std::fprintf(stderr, "hdrac-plant: MuJoCo warning: %s\n", msg); }

struct Handlers {
  Handlers() {
    mju_user_error = mujoco_fatal;
    mju_user_warning = mujoco_warning;
  }
};

std::string num(double v) {
  char b[40];
  std::snprintf(b, sizeof b, "%.17g", v);
  return b;
}

tinyxml2::XMLElement* child_named(tinyxml2::XMLElement* root, const char* tag, const std::string& name) {
  for (tinyxml2::XMLElement* e = root->FirstChildElement(tag); e; e = e->NextSiblingElement(tag))
    if (const char* n = e->Attribute("name"); n && name == n) return e;
  return nullptr;
}

std::string one_line(std::string s) {
  for (char& ch : s)
    if (ch == '\n') ch = ' ';
  while (!s.empty() && s.back() == ' ') s.pop_back();
  return s;
}

}  // namespace

template <int N>
MujocoUrdf mujoco_urdf(const robot::ModelN<N>& model) {
  static Handlers handlers;
  tinyxml2::XMLDocument doc;
  if (doc.LoadFile(model.source.c_str()) != tinyxml2::XML_SUCCESS)
    throw MujocoError(model.source + ": cannot read the URDF");
  tinyxml2::XMLElement* robot = doc.FirstChildElement("robot");
  if (!robot) throw MujocoError(model.source + ": no <robot> element");
  MujocoUrdf out;
  for (const std::string& j : model.locked_joints)  // held at 0, as the model holds them
    if (tinyxml2::XMLElement* e = child_named(robot, "joint", j)) e->SetAttribute("type", "fixed");
  for (tinyxml2::XMLElement* link = robot->FirstChildElement("link"); link; link = link->NextSiblingElement("link")) {
    tinyxml2::XMLElement* inertial = link->FirstChildElement("inertial");
    tinyxml2::XMLElement* inertia = inertial ? inertial->FirstChildElement("inertia") : nullptr;
    if (!inertia) continue;
    auto at = [&](const char* a) { return inertia->DoubleAttribute(a, 0.0); };
    Mat3 I;
    I << at("ixx"), at("ixy"), at("ixz"), at("ixy"), at("iyy"), at("iyz"), at("ixz"), at("iyz"), at("izz");
    const Vec3 e = Eigen::SelfAdjointEigenSolver<Mat3>(I).eigenvalues();  // ascending
    if (!(e[0] > 0) || e[0] + e[1] >= e[2]) continue;  // consistent (or MuJoCo's own error for a non-positive one)
    const double c = e[2] - e[0] - e[1] + 0.01 * I.trace();
    for (const char* a : {"ixx", "iyy", "izz"}) inertia->SetAttribute(a, num(at(a) + c).c_str());
    out.shifts.push_back({link->Attribute("name") ? link->Attribute("name") : "", c});
  }
  tinyxml2::XMLPrinter pr;
  doc.Print(&pr);
  out.xml = pr.CStr();
  return out;
}

template <int N>
void write_mjcf(const robot::ModelN<N>& model, const std::string& path) {
  const MujocoUrdf urdf = mujoco_urdf(model);
  std::string xml = urdf.xml;
  const size_t robot = xml.find("<robot");
  const size_t open_end = robot == std::string::npos ? robot : xml.find('>', robot);
  if (open_end == std::string::npos) throw MujocoError(model.source + ": no <robot> element");
  // the fixed links (the tool frame) stay bodies of their own, so that robot.tool_link names one
  xml.insert(open_end + 1, "<mujoco><compiler fusestatic=\"false\" discardvisual=\"true\" inertiafromgeom=\"false\" "
                           "balanceinertia=\"false\"/></mujoco>");
  const std::string tmp = path + ".urdf";
  {
    std::ofstream out(tmp);
    out << xml;
    if (!out) throw MujocoError(tmp + ": cannot write");
  }
  char err[1024] = "";
  mjModel* m = mj_loadXML(tmp.c_str(), nullptr, err, sizeof err);
  std::remove(tmp.c_str());
  if (!m) throw MujocoError(model.source + ": MuJoCo cannot compile it: " + one_line(err));
  for (const auto& [name, c] : urdf.shifts) {
    const int b = mj_name2id(m, mjOBJ_BODY, name.c_str());
    if (b >= 0)
      for (int k = 0; k < 3; ++k) m->body_inertia[3 * b + k] -= c;
  }
  const int ok = mj_saveLastXML(path.c_str(), m, err, sizeof err);
  mj_deleteModel(m);
  if (!ok) throw MujocoError(path + ": " + one_line(err));
}

template <int N>
struct MujocoWorldN<N>::Impl {
  mjModel* m = nullptr;
  mjData* d = nullptr;
  std::array<int, N> qadr{}, dadr{};
};

template <int N>
MujocoWorldN<N>::MujocoWorldN(const robot::ModelN<N>& model, const MujocoOptions& opt, const Vec& check_q)
    : impl_(new Impl), model_(with_payload(model, opt.payload)) {
  char err[1024] = "";
  mjSpec* spec = nullptr;
  std::vector<std::pair<std::string, double>> shifts;
  const std::string source = opt.mjcf.empty() ? model.source : opt.mjcf;
  if (opt.mjcf.empty()) {
    MujocoUrdf urdf = mujoco_urdf(model);
    spec = mj_parseXMLString(urdf.xml.c_str(), nullptr, err, sizeof err);
    if (!spec) throw MujocoError(source + ": MuJoCo cannot read it: " + one_line(err));
    shifts = std::move(urdf.shifts);
    spec->compiler.inertiafromgeom = mjINERTIAFROMGEOM_FALSE;
    spec->compiler.balanceinertia = 0;
    spec->compiler.discardvisual = 1;
    std::string dir = model.source;
    const size_t slash = dir.rfind('/');
    dir = slash == std::string::npos ? "." : dir.substr(0, slash);
    mjs_setString(spec->compiler.meshdir, dir.c_str());
  } else {
    static Handlers handlers;
    spec = mj_parseXML(opt.mjcf.c_str(), nullptr, err, sizeof err);
    if (!spec) throw MujocoError(source + ": MuJoCo cannot read it: " + one_line(err));
    const char* tool = model.tool_link.c_str();
    if (!mjs_findBody(spec, tool) && !mjs_findElement(spec, mjOBJ_SITE, tool)) {
      mj_deleteSpec(spec);
      throw MujocoError(source + ": no body or site named " + model.tool_link + " (robot.tool_link)");
    }
    // The same compile-time shift of inconsistent principal moments as for a URDF (an MJCF that MuJoCo
    // wrote from the PUMA's URDF carries link 1's and link 3's moments as the URDF gives them).
    for (mjsElement* e = mjs_firstElement(spec, mjOBJ_BODY); e; e = mjs_nextElement(spec, e)) {
      mjsBody* b = mjs_asBody(e);
      const bool full = !std::isnan(b->fullinertia[0]);
      Mat3 I = Mat3::Zero();
      if (full) {
        const double* f = b->fullinertia;  // xx yy zz xy xz yz
        I << f[0], f[3], f[4], f[3], f[1], f[5], f[4], f[5], f[2];
      } else {
        I.diagonal() << b->inertia[0], b->inertia[1], b->inertia[2];
      }
      const Vec3 ev = Eigen::SelfAdjointEigenSolver<Mat3>(I).eigenvalues();
      if (!(b->mass > 0) || !(ev[0] > 0) || ev[0] + ev[1] >= ev[2]) continue;
      const double c = ev[2] - ev[0] - ev[1] + 0.01 * I.trace();
      for (int k = 0; k < 3; ++k) (full ? b->fullinertia : b->inertia)[k] += c;
      shifts.push_back({mjs_getString(mjs_getName(e)), c});
    }
  }
  spec->option.timestep = opt.timestep;
  for (int k = 0; k < 3; ++k) spec->option.gravity[k] = opt.gravity[k];
  spec->option.integrator = mjINT_RK4;
  spec->option.disableflags |= mjDSBL_CONTACT;
  for (mjsElement* e = mjs_firstElement(spec, mjOBJ_JOINT); e; e = mjs_nextElement(spec, e)) {
    mjsJoint* j = mjs_asJoint(e);
    j->limited = mjLIMITED_FALSE;
    j->actfrclimited = mjLIMITED_FALSE;
    j->armature = 0;
    j->frictionloss = 0;
    for (double& c : j->damping) c = 0;
    for (double& c : j->stiffness) c = 0;
  }
  mjModel* m = mj_compile(spec, nullptr);
  if (!m) {
    const std::string why = one_line(mjs_getError(spec));
    mj_deleteSpec(spec);
    throw MujocoError(source + ": MuJoCo cannot compile it: " + why);
  }
  mj_deleteSpec(spec);
  impl_->m = m;
  for (const auto& [name, c] : shifts) {  // back to the URDF's moments: c E is the same in every frame
    const int b = mj_name2id(m, mjOBJ_BODY, name.c_str());
    if (b < 0) throw MujocoError(source + ": link " + name + " has no body of its own in MuJoCo's model");
    for (int k = 0; k < 3; ++k) m->body_inertia[3 * b + k] -= c;
  }
  impl_->d = mj_makeData(m);
  if (m->nv != N || m->nq != N)
    throw MujocoError(source + ": MuJoCo's model has " + std::to_string(m->nv) + " degrees of freedom, the chain " +
                      std::to_string(N) + " joints");
  int last_body = -1;
  for (int i = 0; i < N; ++i) {
    const int id = mj_name2id(m, mjOBJ_JOINT, model.joints[size_t(i)].name.c_str());
    if (id < 0 || m->jnt_type[id] != mjJNT_HINGE)
      throw MujocoError(source + ": MuJoCo's model has no hinge " + model.joints[size_t(i)].name);
    impl_->qadr[size_t(i)] = m->jnt_qposadr[id];
    impl_->dadr[size_t(i)] = m->jnt_dofadr[id];
    last_body = m->jnt_bodyid[id];
  }
  if (opt.payload > 0) add_payload(last_body, opt.payload);
  mj_setConst(m, impl_->d);
  for (const Vec& q : {Vec(Vec::Zero()), check_q}) {
    const double e = mass_matrix_error(q);
    if (!(e <= opt.mass_tolerance)) {
      char b[200];
      std::snprintf(b, sizeof b, ": MuJoCo's mass matrix differs from the model's by %.3g relative (tolerance %.3g)", e,
                    opt.mass_tolerance);
      throw MujocoError(source + b);
    }
  }
  set_state(Vec::Zero(), Vec::Zero());
}

template <int N>
void MujocoWorldN<N>::add_payload(int body, double kg) {
  mjModel* m = impl_->m;
  mjData* d = impl_->d;
  for (int i = 0; i < N; ++i) d->qpos[impl_->qadr[size_t(i)]] = 0;
  mj_kinematics(m, d);
  robot::KinematicsN<N> k;
  robot::forward_kinematics(model_, Vec::Zero(), k);
  const Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>> Rb(d->xmat + 9 * body);
  const Vec3 p = Rb.transpose() * (k.tool.p - Vec3(d->xpos[3 * body], d->xpos[3 * body + 1], d->xpos[3 * body + 2]));
  double ri[9];
  mju_quat2Mat(ri, m->body_iquat + 4 * body);
  const Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>> Ri(ri);
  robot::Link l;
  l.mass = m->body_mass[body];
  l.com = Vec3(m->body_ipos[3 * body], m->body_ipos[3 * body + 1], m->body_ipos[3 * body + 2]);
  l.inertia = Ri * Vec3(m->body_inertia[3 * body], m->body_inertia[3 * body + 1], m->body_inertia[3 * body + 2]).asDiagonal() *
              Ri.transpose();
  l = with_point_mass(l, p, kg);
  const Eigen::SelfAdjointEigenSolver<Mat3> es(l.inertia);
  Eigen::Matrix<double, 3, 3, Eigen::RowMajor> axes = es.eigenvectors();
  if (axes.determinant() < 0) axes.col(2) *= -1;
  mju_mat2Quat(m->body_iquat + 4 * body, axes.data());
  for (int c = 0; c < 3; ++c) {
    m->body_inertia[3 * body + c] = es.eigenvalues()[c];
    m->body_ipos[3 * body + c] = l.com[c];
  }
  m->body_mass[body] = l.mass;
  m->body_sameframe[body] = mjSAMEFRAME_NONE;  // the inertial frame has moved off the body's
}

template <int N>
MujocoWorldN<N>::~MujocoWorldN() {
  if (impl_->d) mj_deleteData(impl_->d);
  if (impl_->m) mj_deleteModel(impl_->m);
}

template <int N>
std::string MujocoWorldN<N>::engine_version() const {
  return mj_versionString();
}

template <int N>
int MujocoWorldN<N>::nq() const {
  return impl_->m->nq;
}

template <int N>
void MujocoWorldN<N>::set_state(const Vec& q, const Vec& qd) {
  for (int i = 0; i < N; ++i) {
    impl_->d->qpos[impl_->qadr[size_t(i)]] = q[i];
    impl_->d->qvel[impl_->dadr[size_t(i)]] = qd[i];
  }
  mj_forward(impl_->m, impl_->d);
  read();
}

template <int N>
void MujocoWorldN<N>::set_velocity(const Vec& qd) {
  set_state(q_, qd);
}

template <int N>
void MujocoWorldN<N>::set_brake(bool on, const Vec& limit) {
  braking_ = on;
  brake_limit_ = limit;
}

template <int N>
bool MujocoWorldN<N>::step(double dt, const Vec& tau) {
  mjModel* m = impl_->m;
  mjData* d = impl_->d;
  if (std::abs(dt - m->opt.timestep) > 1e-12 * m->opt.timestep) throw MujocoError("MuJoCo world: step dt differs from its timestep");
  Vec t = tau;
  brake_tau_.setZero();
  if (braking_) {
    // The torque that stops every joint within this step, M (-qd / dt) + bias, each within its limit.
    mj_forward(m, d);
    mjtNum M[N * N];
    mj_fullM(m, d, M);
    for (int i = 0; i < N; ++i) {
      const int di = impl_->dadr[size_t(i)];
      double s = d->qfrc_bias[di];
      for (int j = 0; j < N; ++j) s -= M[di * N + impl_->dadr[size_t(j)]] * d->qvel[impl_->dadr[size_t(j)]] / dt;
      brake_tau_[i] = std::clamp(s, -brake_limit_[i], brake_limit_[i]);
    }
    t += brake_tau_;
  }
  for (int i = 0; i < N; ++i) d->qfrc_applied[impl_->dadr[size_t(i)]] = t[i];
  const int bad = d->warning[mjWARN_BADQACC].number;
  mj_step(m, d);
  read();
  return d->warning[mjWARN_BADQACC].number == bad && std::isfinite(q_.sum()) && std::isfinite(qd_.sum());
}

template <int N>
void MujocoWorldN<N>::read() {
  for (int i = 0; i < N; ++i) {
    q_[i] = impl_->d->qpos[impl_->qadr[size_t(i)]];
    qd_[i] = impl_->d->qvel[impl_->dadr[size_t(i)]];
  }
}

template <int N>
robot::MatOf<N> MujocoWorldN<N>::mass_matrix(const Vec& q) {
  mjModel* m = impl_->m;
  mjData* d = mj_makeData(m);
  for (int i = 0; i < N; ++i) d->qpos[impl_->qadr[size_t(i)]] = q[i];
  mj_forward(m, d);
  mjtNum M[N * N];
  mj_fullM(m, d, M);
  mj_deleteData(d);
  robot::MatOf<N> out;
  for (int i = 0; i < N; ++i)
    for (int j = 0; j < N; ++j) out(i, j) = M[impl_->dadr[size_t(i)] * N + impl_->dadr[size_t(j)]];
  return out;
}

template <int N>
double MujocoWorldN<N>::mass_matrix_error(const Vec& q) {
  const robot::MatOf<N> ref = robot::mass_matrix(model_, q);
  return (mass_matrix(q) - ref).cwiseAbs().maxCoeff() / ref.cwiseAbs().maxCoeff();
}

template MujocoUrdf mujoco_urdf(const robot::ModelN<6>&);
template MujocoUrdf mujoco_urdf(const robot::ModelN<7>&);
template void write_mjcf(const robot::ModelN<6>&, const std::string&);
template void write_mjcf(const robot::ModelN<7>&, const std::string&);
template class MujocoWorldN<6>;
template class MujocoWorldN<7>;

}  // namespace hdrac::plant
