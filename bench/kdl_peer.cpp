#include "kdl_peer.hpp"

#include <hdrac/control/damping.hpp>
#include <hdrac/control/dddlsm.hpp>
#include <hdrac/control/orientation.hpp>

#include <algorithm>
#include <cmath>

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

// The law as controller.cpp writes it (same arithmetic, so the two ticks differ only in the model routines).
struct LawResult {
  double sigma_min = 0, rho = 0, rho_M = 0, rho_N = 0, rho_S5 = 0, rho_r = 0;
  bool singular = false;
};

double scheme_rho_r(Scheme s, double sigma_min, const ControllerConfig& c) {
  switch (s) {
    case Scheme::HDRAC: return control::velocity_damping_rate(sigma_min, c.period, c.delta);
    case Scheme::DRRAC: return 1.0 / c.period;
    case Scheme::RAC:
    case Scheme::DARAC: return 0.0;
  }
  return 0.0;
}

template <int n>
LawResult svd_law(const ControllerConfig& c, const Eigen::JacobiSVD<Eigen::Matrix<double, n, n>>& svd,
                  const Eigen::Matrix<double, n, 1>& a, const Eigen::Matrix<double, n, 1>& qd,
                  Eigen::Matrix<double, n, 1>& qdd) {
  LawResult r;
  const auto& s = svd.singularValues();
  r.sigma_min = s[n - 1];
  const bool damped = c.scheme != Scheme::RAC;
  const double rho_min = damped ? control::damping_factor(c.damping, c.damping_params, r.sigma_min) : 0.0;
  r.rho = r.rho_M = rho_min;
  r.rho_r = scheme_rho_r(c.scheme, r.sigma_min, c);
  if (!damped && !(r.sigma_min >= control::kRacSingularTolerance)) {
    r.singular = true;
    return r;
  }
  const auto& U = svd.matrixU();
  const auto& V = svd.matrixV();
  qdd.setZero();
  for (int i = 0; i < n; ++i) {
    double rho_i = 0.0;
    if (damped)
      rho_i = c.variant == Variant::SVD ? control::damping_factor(c.damping, c.damping_params, s[i]) : rho_min;
    const double coef = control::damped_inverse(s[i], rho_i) * U.col(i).dot(a) -
                        r.rho_r * control::damped_share(s[i], rho_i) * V.col(i).dot(qd);
    qdd += coef * V.col(i);
  }
  return r;
}

LawResult dd_settings(const ControllerConfig& c, const robot::Singularity& sg, bool with_s5) {
  LawResult r;
  r.sigma_min = std::min(std::fabs(sg.M), std::fabs(sg.N));
  if (with_s5) r.sigma_min = std::min(r.sigma_min, std::fabs(sg.S5));
  if (c.scheme != Scheme::RAC) {
    r.rho_M = control::damping_factor(c.damping, c.damping_params, sg.M);
    r.rho_N = control::damping_factor(c.damping, c.damping_params, sg.N);
    r.rho_S5 = with_s5 ? control::damping_factor_s5(c.damping, c.damping_params, sg.S5) : 0.0;
  }
  r.rho = std::max(r.rho_M, std::max(r.rho_N, r.rho_S5));
  r.rho_r = scheme_rho_r(c.scheme, r.sigma_min, c);
  r.singular = c.scheme == Scheme::RAC && !(r.sigma_min >= control::kRacSingularTolerance);
  return r;
}

}  // namespace

KDL::Chain kdl_chain(const robot::Model& m) {
  KDL::Chain chain;
  for (int i = 0; i < robot::kDof; ++i) {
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

KdlPeer::KdlPeer(const robot::Model& m, const ControllerConfig& c, const Vec3& gravity)
    : model_(m), c_(c), g_(gravity), chain_(kdl_chain(m)) {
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
  const ControllerConfig& c = c_;
  out = control::Output();
  control::Diagnostics& d = out.diag;
  if (!(in.q.allFinite() && in.qd.allFinite() && in.target_position.allFinite() &&
        in.target_orientation.allFinite() && in.desired_velocity.allFinite() &&
        in.desired_acceleration.allFinite() && in.hold_q456.allFinite()))
    return Status::BadInput;
  const double qn = in.target_orientation.norm();
  if (!(qn > 1e-9)) return Status::BadInput;
  const control::Vec4 q_d = in.target_orientation / qn;

  set_state(in.q, in.qd);
  fk_->JntToCart(q_, frames_);
  const KDL::Frame& tool = frames_[robot::kDof];
  const Mat3 R_tool = em(tool.M);
  const Vec3 p_tool = ev(tool.p);
  const Vec3 wc = ev(frames_[model_.wrist_frame].p);
  d.ee_position = p_tool;
  {
    double x, y, z, w;
    tool.M.GetQuaternion(x, y, z, w);
    d.ee_orientation = control::Vec4(w, x, y, z);
  }
  d.wrist_center = wc;
  d.target_position = in.target_position;
  d.target_orientation = q_d;
  robot::Singularity sg;
  if (model_.puma.valid) sg = robot::singularity(model_.puma, in.q);
  d.M = sg.M;
  d.N = sg.N;
  d.S5 = sg.S5;

  Vec6 qdd = Vec6::Zero();
  LawResult law;
  Status status = Status::Ok;
  const bool dd = c.variant == Variant::DDDLSM;

  if (c.task == Task::Pose) {
    d.task_dof = 6;
    d.controlled_point = p_tool;
    jac_->JntToJac(q_, J_);
    const Mat6 J = J_.data;
    jacdot_->JntToJacDot(qv_, jdqd_);
    Vec6 jdqd;
    jdqd << jdqd_.vel.x(), jdqd_.vel.y(), jdqd_.vel.z(), jdqd_.rot.x(), jdqd_.rot.y(), jdqd_.rot.z();
    const Vec6 v = J * in.qd;
    Vec6 eps;
    eps.head<3>() = in.target_position - p_tool;
    eps.tail<3>().setZero();
    double theta = 0.0;
    if (in.use_orientation) {
      const Mat3 R_d = em(KDL::Rotation::Quaternion(q_d[1], q_d[2], q_d[3], q_d[0]));
      Vec3 e;
      if (!control::orientation_error(c.orientation_error, R_tool, R_d, e, theta))
        status = Status::OrientationUndefined;
      eps.tail<3>() = e;
      d.orientation_error = theta;
    }
    const Vec6 a = in.desired_acceleration + c.kd * (in.desired_velocity - v) + c.kp * eps - jdqd;
    const Eigen::JacobiSVD<Mat6> svd(J, Eigen::ComputeFullU | Eigen::ComputeFullV);
    for (int i = 0; i < 6; ++i) d.singular_values[i] = svd.singularValues()[i];
    if (dd) {
      law = dd_settings(c, sg, true);
      if (!law.singular) {
        Vec6 abar;
        abar.head<3>() = em(frames_[2].M).transpose() * (a.head<3>() + law.rho_r * v.head<3>());
        abar.tail<3>() = em(frames_[4].M).transpose() * (a.tail<3>() + law.rho_r * v.tail<3>());
        Vec6 xi;
        control::dddlsm_solve_pose(model_.puma, in.q, abar, {law.rho_M, law.rho_N, law.rho_S5}, xi);
        qdd = xi - law.rho_r * in.qd;
      }
    } else {
      law = svd_law<6>(c, svd, a, in.qd, qdd);
    }
    const Mat6 A = J.transpose() * J + law.rho * law.rho * Mat6::Identity();
    d.lyapunov = 0.5 * c.kp * eps.head<3>().squaredNorm() +
                 (in.use_orientation ? c.kp * control::orientation_potential(c.orientation_error, theta) : 0.0) +
                 0.5 * in.qd.dot(A * in.qd);
  } else {
    d.task_dof = 3;
    d.controlled_point = wc;
    jac_->JntToJac(q_, J_, model_.wrist_frame + 1);
    const Mat3 J = J_.data.block<3, 3>(0, 0);
    jacdot_->JntToJacDot(qv_, jdqd_, model_.wrist_frame + 1);
    const Vec3 jdqd = ev(jdqd_.vel);
    const Vec3 qd3 = in.qd.head<3>();
    const Vec3 v = J * qd3;
    const Vec3 eps = in.target_position - wc;
    const Vec3 a = in.desired_acceleration.head<3>() + c.kd * (in.desired_velocity.head<3>() - v) + c.kp * eps - jdqd;
    const Eigen::JacobiSVD<Mat3> svd(J, Eigen::ComputeFullU | Eigen::ComputeFullV);
    for (int i = 0; i < 6; ++i) d.singular_values[i] = i < 3 ? svd.singularValues()[i] : 0.0;
    Vec3 qdd3 = Vec3::Zero();
    if (dd) {
      law = dd_settings(c, sg, false);
      if (!law.singular) {
        const Vec3 abar = em(frames_[2].M).transpose() * (a + law.rho_r * v);
        Vec3 xi;
        control::dddlsm_solve_position(model_.puma, in.q, abar, {law.rho_M, law.rho_N, 0.0}, xi);
        qdd3 = xi - law.rho_r * qd3;
      }
    } else {
      law = svd_law<3>(c, svd, a, qd3, qdd3);
    }
    qdd.head<3>() = qdd3;
    qdd.tail<3>() = c.kp * (in.hold_q456 - in.q.tail<3>()) - c.kd * in.qd.tail<3>();
    const Mat3 A = J.transpose() * J + law.rho * law.rho * Mat3::Identity();
    d.lyapunov = 0.5 * c.kp * eps.squaredNorm() + 0.5 * qd3.dot(A * qd3);
  }
  d.position_error = (in.target_position - d.controlled_point).norm();
  d.sigma_min = law.sigma_min;
  d.rho = law.rho;
  d.rho_M = law.rho_M;
  d.rho_N = law.rho_N;
  d.rho_S5 = law.rho_S5;
  d.rho_r = law.rho_r;

  if (law.singular) status = Status::Singular;
  if (status == Status::Ok && !qdd.allFinite()) status = Status::NonFiniteOutput;
  if (status != Status::Ok) qdd = -c.kd * in.qd;
  for (int i = 0; i < robot::kDof; ++i) qdd_(i) = qdd[i];
  rne_->CartToJnt(q_, qd_, qdd_, f_ext_, tau_);
  Vec6 tau = tau_.data;
  if (!tau.allFinite()) {
    status = Status::NonFiniteOutput;
    qdd.setZero();
    tau.setZero();
  }
  out.qdd = qdd;
  out.tau = tau;
  d.qdd = qdd;
  d.torque = tau;
  return status;
}

}  // namespace hdrac::bench
