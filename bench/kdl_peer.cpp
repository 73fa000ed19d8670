#include "kdl_peer.hpp"

#include <hdrac/control/law.hpp>

namespace hdrac::bench {
namespace {

using control::Status;

KDL::Vector kv(const Vec3& v) { return KDL::Vector(v.x(), v.y(), v.z()); }
KDL::Rotation kr(const Mat3& R) {
  return KDL::Rotation(R(0, 0), R(0, 1), R(0, 2), R(1, 0), R(1, 1), R(1, 2), R(2, 0), R(2, 1), R(2, 2));
}
KDL::Frame kf(const robot::Pose& p) { return KDL::Frame(kr(p.R), kv(p.p)); }
Mat3 em(const KDL::Rotation& R) {
  Mat3 m;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) m(i, j) = R(i, j);
  return m;
}
Vec3 ev(const KDL::Vector& v) { return Vec3(v.x(), v.y(), v.z()); }

}  // namespace

template <int N>
KDL::Chain kdl_chain(const robot::ModelN<N>& m) {
  KDL::Chain chain;
  for (int i = 0; i < N; ++i) {
    const robot::Pose& o = m.joints[i].origin;
    const robot::Link& l = m.links[i];
    const KDL::Joint joint(m.joints[i].name, kv(o.p), kv(o.R.col(2)), KDL::Joint::RotAxis);
    const Mat3& I = l.inertia;
    const KDL::RotationalInertia Ic(I(0, 0), I(1, 1), I(2, 2), I(0, 1), I(0, 2), I(1, 2));
    chain.addSegment(KDL::Segment(l.name, joint, kf(o), KDL::RigidBodyInertia(l.mass, kv(l.com), Ic)));
  }
  chain.addSegment(KDL::Segment("tool", KDL::Joint("tool_fixed", KDL::Joint::Fixed), kf(m.tool)));
  return chain;
}

template KDL::Chain kdl_chain(const robot::ModelN<6>&);
template KDL::Chain kdl_chain(const robot::ModelN<7>&);

KdlSolvers::KdlSolvers(KDL::Chain chain, const Vec3& gravity) : chain_(std::move(chain)) {
  fk_ = std::make_unique<KDL::ChainFkSolverPos_recursive>(chain_);
  jac_ = std::make_unique<KDL::ChainJntToJacSolver>(chain_);
  jacdot_ = std::make_unique<KDL::ChainJntToJacDotSolver>(chain_);
  jacdot_->setHybridRepresentation();
  rne_ = std::make_unique<KDL::ChainIdSolver_RNE>(chain_, kv(gravity));
  const unsigned nj = chain_.getNrOfJoints();
  q_.resize(nj);
  qd_.resize(nj);
  qdd_.resize(nj);
  tau_.resize(nj);
  qv_.resize(nj);
  J_.resize(nj);
  f_ext_.assign(chain_.getNrOfSegments(), KDL::Wrench::Zero());
  frames_.resize(chain_.getNrOfSegments());
}

KdlPeer::KdlPeer(const robot::Model& m, const ControllerConfig& c, const Vec3& gravity)
    : KdlSolvers(kdl_chain(m), gravity), model_(m), c_(c), g_(gravity) {}

void KdlPeer::set_state(const robot::Vec6& q, const robot::Vec6& qd) {
  for (int i = 0; i < robot::kDof; ++i) {
    q_(i) = q[i];
    qd_(i) = qd[i];
    qv_.q(i) = q[i];
    qv_.qdot(i) = qd[i];
  }
}
void KdlPeer::fk_all() { fk_->JntToCart(q_, frames_); }
void KdlPeer::jacobian() { jac_->JntToJac(q_, J_); }
void KdlPeer::jdot_qdot() { jacdot_->JntToJacDot(qv_, jdqd_); }
void KdlPeer::rne(const robot::Vec6& qdd) {
  for (int i = 0; i < robot::kDof; ++i) qdd_(i) = qdd[i];
  rne_->CartToJnt(q_, qd_, qdd_, f_ext_, tau_);
}

Status KdlPeer::step(const control::Input& in, control::Output& out) {
  out = control::Output();
  control::Vec4 q_d;
  if (control::check_input(in, q_d) != Status::Ok) return Status::BadInput;
  set_state(in.q, in.qd);
  fk_->JntToCart(q_, frames_);
  const KDL::Frame& tool = frames_[robot::kDof];
  control::TaskKinematics k;
  k.tool_p = ev(tool.p);
  k.tool_R = em(tool.M);
  k.wrist_center = ev(frames_[model_.wrist_frame].p);
  k.R03 = em(frames_[2].M);
  k.R05 = em(frames_[4].M);
  if (c_.task == Task::Pose) {
    jac_->JntToJac(q_, J_);
    k.J = J_.data;
    jacdot_->JntToJacDot(qv_, jdqd_);
    k.jdqd << jdqd_.vel.x(), jdqd_.vel.y(), jdqd_.vel.z(), jdqd_.rot.x(), jdqd_.rot.y(), jdqd_.rot.z();
  } else {
    jac_->JntToJac(q_, J_, model_.wrist_frame + 1);
    k.J.topLeftCorner<3, 3>() = J_.data.block<3, 3>(0, 0);
    jacdot_->JntToJacDot(qv_, jdqd_, model_.wrist_frame + 1);
    k.jdqd.head<3>() = ev(jdqd_.vel);
  }
  control::Diagnostics& d = out.diag;
  d.ee_position = k.tool_p;
  {
    double x, y, z, w;
    tool.M.GetQuaternion(x, y, z, w);
    d.ee_orientation = control::Vec4(w, x, y, z);
  }
  d.wrist_center = k.wrist_center;
  Vec6 qdd;
  const Status s = control::task_law(model_, c_, in, q_d, k, qdd, d);
  for (int i = 0; i < robot::kDof; ++i) qdd_(i) = qdd[i];
  rne_->CartToJnt(q_, qd_, qdd_, f_ext_, tau_);
  return control::finish_tick(s, qdd, tau_.data, out);
}

template <int N>
KdlArmPeer<N>::KdlArmPeer(const robot::ModelN<N>& m, const ControllerConfig& c, const Vec3& gravity)
    : KdlSolvers(kdl_chain(m), gravity), c_(c) {}

template <int N>
Status KdlArmPeer<N>::step(const control::InputN<N>& in, control::OutputN<N>& out) {
  out = control::OutputN<N>();
  control::Vec4 q_d;
  if (control::check_input(in, q_d) != Status::Ok) return Status::BadInput;
  for (int i = 0; i < N; ++i) {
    q_(i) = qv_.q(i) = in.q[i];
    qd_(i) = qv_.qdot(i) = in.qd[i];
  }
  fk_->JntToCart(q_, frames_);
  const KDL::Frame& tool = frames_[N];
  control::ArmKinematics<N> k;
  k.tool_p = ev(tool.p);
  k.tool_R = em(tool.M);
  jac_->JntToJac(q_, J_);
  k.J = J_.data;
  jacdot_->JntToJacDot(qv_, jdqd_);
  k.jdqd << jdqd_.vel.x(), jdqd_.vel.y(), jdqd_.vel.z(), jdqd_.rot.x(), jdqd_.rot.y(), jdqd_.rot.z();
  control::DiagnosticsN<N>& d = out.diag;
  d.ee_position = k.tool_p;
  {
    double x, y, z, w;
    tool.M.GetQuaternion(x, y, z, w);
    d.ee_orientation = control::Vec4(w, x, y, z);
  }
  robot::VecOf<N> qdd;
  const Status s = control::arm_task_law(c_, in, q_d, k, qdd, d);
  for (int i = 0; i < N; ++i) qdd_(i) = qdd[i];
  rne_->CartToJnt(q_, qd_, qdd_, f_ext_, tau_);
  return control::finish_tick(s, qdd, robot::VecOf<N>(tau_.data), out);
}

template class KdlArmPeer<7>;

}  // namespace hdrac::bench
