// The robot model: one serial chain of N revolute joints (N = 6 or 7) read once from a URDF, and the
// kinematics and dynamics every other part of hdrac uses. A ModelN is immutable after load(); every routine
// below is a pure function of its arguments, allocation-free, on fixed-size Eigen types. The routines are
// templates on N, compiled for N = 6 and 7 in the library; robot::Model is the 6-joint model (the PUMA 560
// and every 6-DOF caller), robot::Model7 the 7-joint one. load_any() reads a URDF whose joint count is not
// known beforehand.
//
// Frames: joint frame i is the frame of joint i whose z axis is the joint's axis; it moves with link i.
// Where the URDF's axis is z (the PUMA, the Panda) it is the URDF child link's frame itself; otherwise it is
// that frame turned by the constant rotation Joint::align (link_pose() gives the URDF link's frame).
#pragma once

#include <Eigen/Dense>
#include <array>
#include <stdexcept>
#include <string>
#include <variant>
#include <vector>

namespace hdrac::robot {

constexpr int kDof = 6;     // joints of robot::Model
constexpr int kMaxDof = 7;  // the most any model has
using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;

// Sizes of an N-joint model. Used in parameter lists as VecOf<N> etc., which never take part in deducing N
// (it comes from the model argument), so Eigen expressions convert as they did for the 6-joint API.
template <int N>
struct Dims {
  using Vec = Eigen::Matrix<double, N, 1>;
  using Mat = Eigen::Matrix<double, N, N>;
  using Jacobian = Eigen::Matrix<double, 6, N>;       // [v; omega] = J qd
  using PointJacobian = Eigen::Matrix<double, 3, N>;  // v = Jp qd
};
template <int N> using VecOf = typename Dims<N>::Vec;
template <int N> using MatOf = typename Dims<N>::Mat;
template <int N> using JacobianOf = typename Dims<N>::Jacobian;
template <int N> using PointJacobianOf = typename Dims<N>::PointJacobian;

using Vec6 = Eigen::Matrix<double, 6, 1>;
using Mat6 = Eigen::Matrix<double, 6, 6>;
using Mat36 = Eigen::Matrix<double, 3, 6>;
using Vec7 = Eigen::Matrix<double, 7, 1>;
using Mat7 = Eigen::Matrix<double, 7, 7>;
using Mat67 = Eigen::Matrix<double, 6, 7>;
using Mat37 = Eigen::Matrix<double, 3, 7>;

// A rigid transform: x_parent = R * x_child + p.
struct Pose {
  Mat3 R = Mat3::Identity();
  Vec3 p = Vec3::Zero();
  Pose operator*(const Pose& o) const { return {R * o.R, R * o.p + p}; }
  Vec3 apply(const Vec3& x) const { return R * x + p; }
};

// One-line error naming the file and the problem.
struct ModelError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

struct Joint {
  std::string name;
  Pose origin;                  // joint frame i-1 (the root link's frame for joint 1) -> joint frame i at q = 0,
                                // with the fixed joints between them folded in; the axis is its z
  Vec3 axis{0, 0, 1};           // the URDF's axis (unit), in the URDF child link's frame
  Mat3 align = Mat3::Identity();// URDF child link frame -> joint frame (align * e_z = axis); I when axis is z
  double lower = 0, upper = 0;  // position limits, rad (+-infinity for a continuous joint)
  double effort = 0;            // torque limit, N m (+inf: none in the URDF)
  double velocity = 0;          // speed limit, rad/s (+inf: none in the URDF)
};

// The rigid body moved by one joint: its URDF child link with every link fixed to it merged in (links on
// the chain behind fixed joints, links off the chain, whose joints are held at 0).
struct Link {
  std::string name;              // the URDF child link of the joint
  double mass = 0;               // kg
  Vec3 com = Vec3::Zero();       // centre of mass in the joint frame, m
  Mat3 inertia = Mat3::Zero();   // inertia about the centre of mass, joint-frame axes, kg m^2
};

// The lengths of Figure 3 (modified DH of the PUMA 560), read back from the URDF's joint origins.
// valid is false when the chain does not have the PUMA's shape (always for 7 joints); then the closed forms
// of Table I (M, N, S5, J^s, the degenerated-direction solve) and the IK are unavailable.
struct PumaGeometry {
  bool valid = false;
  double d2 = 0, b3 = 0, d3 = 0, b4 = 0, d4 = 0, h7 = 0;
};

template <int N>
struct ModelN {
  static_assert(N == 6 || N == 7, "hdrac models have 6 or 7 joints");
  static constexpr int dof = N;
  using Vec = VecOf<N>;
  using Mat = MatOf<N>;
  using Jacobian = JacobianOf<N>;
  using PointJacobian = PointJacobianOf<N>;

  std::string source;               // the file it was loaded from
  std::string name;
  std::string root_link;            // the URDF's root link: the base frame
  std::string tool_link = "tool";   // the URDF link that is the tool frame
  std::array<Joint, N> joints;
  std::array<Link, N> links;        // link i is moved by joint i (frame i)
  Pose tool;                        // joint frame N -> tool frame
  // Index (0-based) of the joint frame whose origin is the wrist point: the first frame whose origin lies on
  // the axes of every later joint (joint 4 = 5 = 6 for the PUMA: 3); the last frame when there is none.
  // The wrist point's Jacobian columns from wrist_frame on are zero.
  int wrist_frame = 3;
  PumaGeometry puma;
  std::vector<std::string> locked_joints;  // moving joints off the chain (e.g. gripper fingers), held at 0

  // Reads and checks a URDF: the chain root link -> `tool_link` must hold exactly N revolute (or
  // continuous) joints; fixed joints on it are folded in. Throws ModelError (one line, naming the file).
  static ModelN load(const std::string& path, const std::string& tool_link = "tool");
  static ModelN from_urdf_string(const std::string& xml, const std::string& source_name,
                                 const std::string& tool_link = "tool");

  Vec effort_limits() const;
  Vec lower_limits() const;
  Vec upper_limits() const;
  Vec velocity_limits() const;
};
using Model = ModelN<6>;
using Model7 = ModelN<7>;

// A model of either size, for code that learns the joint count from the URDF: std::visit over it.
using AnyModel = std::variant<Model, Model7>;
AnyModel load_any(const std::string& path, const std::string& tool_link = "tool");
AnyModel any_from_urdf_string(const std::string& xml, const std::string& source_name,
                              const std::string& tool_link = "tool");
// The number of revolute joints between the root and `tool_link` (what load_any() picks the size by).
int urdf_dof(const std::string& path, const std::string& tool_link = "tool");

// Frames of one configuration, base-frame quantities.
template <int N>
struct KinematicsN {
  std::array<Pose, N> frame;  // frame[i] = pose of joint frame i+1 (link i+1) in the base frame
  Pose tool;                  // pose of the tool frame
  Vec3 wrist_center;          // origin of the wrist frame (joint 4 = 5 = 6 for the PUMA)
};
using Kinematics = KinematicsN<6>;
using Kinematics7 = KinematicsN<7>;

template <int N>
void forward_kinematics(const ModelN<N>& m, const VecOf<N>& q, KinematicsN<N>& k);
// The URDF frame of link i+1 (the child link of joint i+1): frame[i] turned back by joints[i].align.
template <int N>
Pose link_pose(const ModelN<N>& m, const KinematicsN<N>& k, int i) {
  return {k.frame[size_t(i)].R * m.joints[size_t(i)].align.transpose(), k.frame[size_t(i)].p};
}

// Geometric Jacobian of the tool frame in the base frame: [v; omega] = J qd.
template <int N>
void tool_jacobian(const ModelN<N>& m, const KinematicsN<N>& k, JacobianOf<N>& J);
// Linear Jacobian of the wrist centre in the base frame (columns from wrist_frame on are zero).
template <int N>
void wrist_jacobian(const ModelN<N>& m, const KinematicsN<N>& k, PointJacobianOf<N>& Jw);
// Jdot*qd of the tool frame ([linear; angular]) and of the wrist centre (linear), base frame.
template <int N>
void tool_jdot_qdot(const ModelN<N>& m, const KinematicsN<N>& k, const VecOf<N>& qd, Vec6& out);
template <int N>
void wrist_jdot_qdot(const ModelN<N>& m, const KinematicsN<N>& k, const VecOf<N>& qd, Vec3& out);

// Table I: J^s = blockdiag(R03^T, R05^T) J (linear velocity in frame 3, angular in frame 5), computed
// from the geometric Jacobian, and its closed form of Step I (requires m.puma.valid). PUMA only.
void jacobian_s(const Kinematics& k, const Mat6& J, Mat6& Js);
void jacobian_s_closed_form(const PumaGeometry& g, const Vec6& q, Mat6& Js);

// Singularity parameters (40)-(42), with N in the Table I form: det J = 0 exactly where M N S5 = 0. PUMA only.
struct Singularity {
  double M = 0;   // b3 (C3 d4 + S3 b4): elbow (fully stretched / folded arm), m^2
  double N = 0;   // S23 d4 - C23 b4 + C2 b3: wrist centre on the joint-1 axis cylinder, m
  double S5 = 0;  // sin q5: wrist (joints 4 and 6 aligned)
};
Singularity singularity(const PumaGeometry& g, const Vec6& q);

// Recursive Newton-Euler: tau = M(q) qdd + f(q, qd), gravity g (base frame, m/s^2) included.
template <int N>
VecOf<N> inverse_dynamics(const ModelN<N>& m, const VecOf<N>& q, const VecOf<N>& qd, const VecOf<N>& qdd,
                          const Vec3& gravity);
// The same on the frames of q already computed by forward_kinematics (bit-identical to the call above).
template <int N>
VecOf<N> inverse_dynamics(const ModelN<N>& m, const KinematicsN<N>& k, const VecOf<N>& qd, const VecOf<N>& qdd,
                          const Vec3& gravity);
// tau = f + M qdd as parts on the frames of q: f = tau(qd, qdd = 0, gravity) and, for each of the n parts,
// Mqdd[p] = M qdd[p] (no velocity terms, no gravity). One pass shares the link inertias in the base frame; equal
// to inverse_dynamics to rounding (not bit for bit).
template <int N>
void inverse_dynamics_parts(const ModelN<N>& m, const KinematicsN<N>& k, const VecOf<N>& qd, const Vec3& gravity,
                            const VecOf<N>* qdd, int n, VecOf<N>& f, VecOf<N>* Mqdd);
// M(q), symmetric positive definite.
template <int N>
MatOf<N> mass_matrix(const ModelN<N>& m, const VecOf<N>& q);
// qdd = M(q)^-1 (tau - f(q, qd)).
template <int N>
VecOf<N> forward_dynamics(const ModelN<N>& m, const VecOf<N>& q, const VecOf<N>& qd, const VecOf<N>& tau,
                          const Vec3& gravity);
// Kinetic and potential energy (potential zero at the base origin).
template <int N>
double kinetic_energy(const ModelN<N>& m, const VecOf<N>& q, const VecOf<N>& qd);
template <int N>
double potential_energy(const ModelN<N>& m, const VecOf<N>& q, const Vec3& gravity);

// Inverse kinematics of the wrist centre on a named branch: arm = -1 right (N < 0, the paper's), +1 left;
// elbow = +1 up (M > 0, the paper's), -1 down. Returns false when the point is out of reach. PUMA only.
bool wrist_ik(const PumaGeometry& g, const Vec3& wrist_center, int arm, int elbow, double& q1, double& q2,
              double& q3);

// Inverse kinematics of the tool pose on a branch (arm, elbow as above; wrist = +1 for q5 >= 0, -1 for
// q5 <= 0). The spherical wrist: frames 4..6 turn by Rx(90) Rz(q4) Ry(q5) Rz(q6) relative to frame 3 (ZYZ).
// At q5 = 0 (wrist singular) q4 is set to 0. Returns false when out of reach or the model is not a PUMA.
bool pose_ik(const Model& m, const Pose& tool, int arm, int elbow, int wrist, Vec6& q);

// Unit quaternion (w, x, y, z) of a rotation matrix and back.
Eigen::Vector4d quaternion_from_rotation(const Mat3& R);
Mat3 rotation_from_quaternion(const Eigen::Vector4d& wxyz);

}  // namespace hdrac::robot
