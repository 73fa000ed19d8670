#include "hdrac/plant/world.hpp"

#include "hdrac/plant/payload.hpp"

#include <ode/ode.h>
#include <ode/version.h>

#include <cmath>
#include <cstdarg>
#include <cstdio>
#include <cstdlib>
#include <stdexcept>

namespace hdrac::plant {
namespace {
int g_ode_users = 0;

// ODE's fatal errors and failed internal assertions would abort() with a core dump; report them in one
// line and exit with the plant's fault status instead.
void ode_fatal(int num, const char* msg, va_list ap) {
  std::fprintf(stderr, "hdrac-plant: fault: ODE error %d: ", num);
  std::vfprintf(stderr, msg, ap);
  std::fprintf(stderr, "; stopping\n");
  std::_Exit(3);
}

void to_ode(const Mat3& R, dMatrix3 out) {
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) out[4 * r + c] = R(r, c);
    out[4 * r + 3] = 0;
  }
}
Mat3 from_ode(const dReal* R) {
  Mat3 m;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) m(r, c) = R[4 * r + c];
  return m;
}
Vec3 v3(const dReal* p) { return Vec3(p[0], p[1], p[2]); }

}  // namespace

template <int N>
struct WorldN<N>::Impl {
  dWorldID world = nullptr;
  std::array<dBodyID, N> body{};
  std::array<dJointID, N> hinge{};
  std::array<dJointFeedback, N> feedback{};
  bool gyro_explicit = true;
};

template <int N>
WorldN<N>::WorldN(const robot::ModelN<N>& model, const WorldOptions& opt) : impl_(new Impl), model_(model) {
  static_assert(sizeof(dReal) == 8, "hdrac needs ODE in double precision");
  if (g_ode_users++ == 0) {
    dInitODE2(0);
    dSetErrorHandler(ode_fatal);
    dSetDebugHandler(ode_fatal);
  }
  Impl& w = *impl_;
  w.gyro_explicit = !opt.ode_gyroscopic;
  w.world = dWorldCreate();
  dWorldSetGravity(w.world, opt.gravity.x(), opt.gravity.y(), opt.gravity.z());
  dWorldSetERP(w.world, opt.erp);
  dWorldSetCFM(w.world, opt.cfm);
  dWorldSetAutoDisableFlag(w.world, 0);

  links_ = model.links;
  if (opt.payload > 0) links_[N - 1] = with_point_mass(links_[N - 1], model.tool.p, opt.payload);

  robot::KinematicsN<N> k;
  robot::forward_kinematics(model, Vec::Zero(), k);
  for (int i = 0; i < N; ++i) {
    const robot::Link& l = links_[size_t(i)];
    if (!(l.mass > 0)) throw std::runtime_error("plant: link " + l.name + " has no mass; ODE needs one on every link");
    dBodyID b = dBodyCreate(w.world);
    dMass m;
    const Mat3& I = l.inertia;
    dMassSetParameters(&m, l.mass, 0, 0, 0, I(0, 0), I(1, 1), I(2, 2), I(0, 1), I(0, 2), I(1, 2));
    if (!dMassCheck(&m)) throw std::runtime_error("plant: the inertia of link " + l.name + " is not physical");
    dBodySetMass(b, &m);
    dBodySetGyroscopicMode(b, opt.ode_gyroscopic ? 1 : 0);
    const Vec3 c = k.frame[size_t(i)].apply(l.com);
    dBodySetPosition(b, c.x(), c.y(), c.z());
    dMatrix3 R;
    to_ode(k.frame[size_t(i)].R, R);
    dBodySetRotation(b, R);
    w.body[size_t(i)] = b;
  }
  for (int i = 0; i < N; ++i) {
    dJointID j = dJointCreateHinge(w.world, nullptr);
    // body1 = the child link, body2 = its parent (or the world): +torque turns the child about the axis.
    dJointAttach(j, w.body[size_t(i)], i > 0 ? w.body[size_t(i - 1)] : nullptr);
    const Vec3 o = k.frame[size_t(i)].p, a = k.frame[size_t(i)].R.col(2);
    dJointSetHingeAnchor(j, o.x(), o.y(), o.z());
    dJointSetHingeAxis(j, a.x(), a.y(), a.z());
    dJointSetHingeParam(j, dParamFMax, 0);
    dJointSetHingeParam(j, dParamVel, 0);
    dJointSetFeedback(j, &w.feedback[size_t(i)]);
    w.hinge[size_t(i)] = j;
  }
  read_joints();
}

template <int N>
WorldN<N>::~WorldN() {
  if (impl_->world) dWorldDestroy(impl_->world);
  if (--g_ode_users == 0) dCloseODE();
}

template <int N>
void WorldN<N>::set_state(const Vec& q, const Vec& qd) {
  robot::KinematicsN<N> k;
  robot::forward_kinematics(model_, q, k);
  for (int i = 0; i < N; ++i) {
    dBodyID b = impl_->body[size_t(i)];
    const Vec3 c = k.frame[size_t(i)].apply(links_[size_t(i)].com);
    dBodySetPosition(b, c.x(), c.y(), c.z());
    dMatrix3 R;
    to_ode(k.frame[size_t(i)].R, R);
    dBodySetRotation(b, R);
  }
  q_ = q;
  set_velocity(qd);
}

template <int N>
void WorldN<N>::set_velocity(const Vec& qd) {
  robot::KinematicsN<N> k;
  robot::forward_kinematics(model_, q_, k);
  Vec3 w = Vec3::Zero();
  for (int i = 0; i < N; ++i) {
    const Vec3 c = k.frame[size_t(i)].apply(links_[size_t(i)].com);
    w += k.frame[size_t(i)].R.col(2) * qd[i];
    Vec3 v = Vec3::Zero();
    for (int j = 0; j <= i; ++j) v += k.frame[size_t(j)].R.col(2).cross(c - k.frame[size_t(j)].p) * qd[j];
    dBodySetLinearVel(impl_->body[size_t(i)], v.x(), v.y(), v.z());
    dBodySetAngularVel(impl_->body[size_t(i)], w.x(), w.y(), w.z());
  }
  qd_ = qd;
}

template <int N>
void WorldN<N>::set_brake(bool on, const Vec& limit) {
  braking_ = on;
  for (int i = 0; i < N; ++i) {
    dJointSetHingeParam(impl_->hinge[size_t(i)], dParamVel, 0);
    dJointSetHingeParam(impl_->hinge[size_t(i)], dParamFMax, on ? limit[i] : 0.0);
  }
}

template <int N>
bool WorldN<N>::step(double dt, const Vec& tau) {
  Impl& w = *impl_;
  for (int i = 0; i < N; ++i) {
    dJointAddHingeTorque(w.hinge[size_t(i)], tau[i]);
    if (w.gyro_explicit) {
      dBodyID b = w.body[size_t(i)];
      const Mat3 R = from_ode(dBodyGetRotation(b));
      const Vec3 om = v3(dBodyGetAngularVel(b));
      const Vec3 t = -om.cross(R * links_[size_t(i)].inertia * R.transpose() * om);
      dBodyAddTorque(b, t.x(), t.y(), t.z());
    }
  }
  if (!dWorldStep(w.world, dt)) return false;
  read_joints();
  for (int i = 0; i < N; ++i) {
    if (braking_) {
      // The hinge's locking rows act perpendicular to the axis, so the axial part of the joint's torque on
      // the child about the anchor is the motor's. ODE's feedback gives the force f1 and the torque t1 on
      // body 1 about its centre of mass: move t1 to the anchor first.
      dVector3 ax, an;
      dJointGetHingeAxis(w.hinge[size_t(i)], ax);
      dJointGetHingeAnchor(w.hinge[size_t(i)], an);
      const dJointFeedback& f = w.feedback[size_t(i)];
      const Vec3 r = v3(an) - v3(dBodyGetPosition(w.body[size_t(i)]));
      const Vec3 t = v3(f.t1) - r.cross(v3(f.f1));
      brake_tau_[i] = t.dot(v3(ax));
    } else {
      brake_tau_[i] = 0;
    }
  }
  return std::isfinite(q_.sum()) && std::isfinite(qd_.sum());
}

template <int N>
void WorldN<N>::read_joints() {
  for (int i = 0; i < N; ++i) {
    const double a = dJointGetHingeAngle(impl_->hinge[size_t(i)]);
    q_[i] += std::remainder(a - q_[i], 2 * M_PI);
    qd_[i] = dJointGetHingeAngleRate(impl_->hinge[size_t(i)]);
  }
}

template <int N>
double WorldN<N>::joint_separation() const {
  double worst = 0;
  for (int i = 0; i < N; ++i) {
    dVector3 a1, a2;
    dJointGetHingeAnchor(impl_->hinge[size_t(i)], a1);
    dJointGetHingeAnchor2(impl_->hinge[size_t(i)], a2);
    worst = std::max(worst, std::sqrt((a1[0] - a2[0]) * (a1[0] - a2[0]) + (a1[1] - a2[1]) * (a1[1] - a2[1]) +
                                      (a1[2] - a2[2]) * (a1[2] - a2[2])));
  }
  return worst;
}

template <int N>
std::string WorldN<N>::engine_version() const {
  return dODE_VERSION;
}

template class WorldN<6>;
template class WorldN<7>;

}  // namespace hdrac::plant
