// The robot model: one serial chain of six revolute joints read once from a URDF, and the kinematics and
// dynamics every other part of hdrac uses. The Model is immutable after load(); every routine below is a
// pure function of its arguments, allocation-free, on fixed-size Eigen types.
#pragma once

#include <Eigen/Dense>
#include <array>
#include <stdexcept>
#include <string>

namespace hdrac::robot {

constexpr int kDof = 6;
using Vec3 = Eigen::Vector3d;
using Vec6 = Eigen::Matrix<double, 6, 1>;
using Mat3 = Eigen::Matrix3d;
using Mat6 = Eigen::Matrix<double, 6, 6>;
using Mat36 = Eigen::Matrix<double, 3, 6>;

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
  Pose origin;                 // parent link frame -> this joint's frame at q = 0; the axis is its z
  double lower = 0, upper = 0; // position limits, rad
  double effort = 0;           // torque limit, N m
  double velocity = 0;         // speed limit, rad/s
};

struct Link {
  std::string name;
  double mass = 0;               // kg
  Vec3 com = Vec3::Zero();       // centre of mass in the link frame, m
  Mat3 inertia = Mat3::Zero();   // inertia about the centre of mass, link-frame axes, kg m^2
};

// The lengths of Figure 3 (modified DH of the PUMA 560), read back from the URDF's joint origins.
// valid is false when the chain does not have the PUMA's shape; then the closed forms of Table I
// (M, N, S5, J^s, the degenerated-direction solve) are unavailable.
struct PumaGeometry {
  bool valid = false;
  double d2 = 0, b3 = 0, d3 = 0, b4 = 0, d4 = 0, h7 = 0;
};

struct Model {
  std::string source;               // the file it was loaded from
  std::string name;
  std::array<Joint, kDof> joints;
  std::array<Link, kDof> links;     // link i is moved by joint i (frame i)
  Pose tool;                        // frame 6 -> tool frame (the fixed link named "tool")
  int wrist_frame = 3;              // index (0-based) of the joint frame whose origin is the wrist centre
  PumaGeometry puma;

  // Reads and checks a URDF: a serial chain base -> 6 revolute joints -> fixed "tool". Throws ModelError.
  static Model load(const std::string& path);
  static Model from_urdf_string(const std::string& xml, const std::string& source_name);

  Vec6 effort_limits() const;
  Vec6 velocity_limits() const;
  Vec6 lower_limits() const;
  Vec6 upper_limits() const;
};

// Frames of one configuration, base-frame quantities.
struct Kinematics {
  std::array<Pose, kDof> frame;  // frame[i] = pose of joint frame i+1 (link i+1) in the base frame
  Pose tool;                     // pose of the tool frame
  Vec3 wrist_center;             // origin of the wrist frame (joint 4 = 5 = 6 for the PUMA)
};

void forward_kinematics(const Model& m, const Vec6& q, Kinematics& k);

// Geometric Jacobian of the tool frame in the base frame: [v; omega] = J qd.
void tool_jacobian(const Model& m, const Kinematics& k, Mat6& J);
// Linear Jacobian of the wrist centre in the base frame (columns 4..6 are zero for the PUMA).
void wrist_jacobian(const Model& m, const Kinematics& k, Mat36& Jw);
// Jdot*qd of the tool frame ([linear; angular]) and of the wrist centre (linear), base frame.
void tool_jdot_qdot(const Model& m, const Kinematics& k, const Vec6& qd, Vec6& out);
void wrist_jdot_qdot(const Model& m, const Kinematics& k, const Vec6& qd, Vec3& out);

// Table I: J^s = blockdiag(R03^T, R05^T) J (linear velocity in frame 3, angular in frame 5), computed
// from the geometric Jacobian, and its closed form of Step I (requires m.puma.valid).
void jacobian_s(const Kinematics& k, const Mat6& J, Mat6& Js);
void jacobian_s_closed_form(const PumaGeometry& g, const Vec6& q, Mat6& Js);

// Singularity parameters (40)-(42), with N in the Table I form: det J = 0 exactly where M N S5 = 0.
struct Singularity {
  double M = 0;   // b3 (C3 d4 + S3 b4): elbow (fully stretched / folded arm), m^2
  double N = 0;   // S23 d4 - C23 b4 + C2 b3: wrist centre on the joint-1 axis cylinder, m
  double S5 = 0;  // sin q5: wrist (joints 4 and 6 aligned)
};
Singularity singularity(const PumaGeometry& g, const Vec6& q);

// Recursive Newton-Euler: tau = M(q) qdd + f(q, qd), gravity g (base frame, m/s^2) included.
Vec6 inverse_dynamics(const Model& m, const Vec6& q, const Vec6& qd, const Vec6& qdd, const Vec3& gravity);
// The same on the frames of q already computed by forward_kinematics (bit-identical to the call above).
Vec6 inverse_dynamics(const Model& m, const Kinematics& k, const Vec6& qd, const Vec6& qdd, const Vec3& gravity);
// tau = f + M qdd as parts on the frames of q: f = tau(qd, qdd = 0, gravity) and, for each of the n parts,
// Mqdd[p] = M qdd[p] (no velocity terms, no gravity). One pass shares the link inertias in the base frame; equal
// to inverse_dynamics to rounding (not bit for bit).
void inverse_dynamics_parts(const Model& m, const Kinematics& k, const Vec6& qd, const Vec3& gravity,
                            const Vec6* qdd, int n, Vec6& f, Vec6* Mqdd);
// M(q), symmetric positive definite.
Mat6 mass_matrix(const Model& m, const Vec6& q);
// qdd = M(q)^-1 (tau - f(q, qd)).
Vec6 forward_dynamics(const Model& m, const Vec6& q, const Vec6& qd, const Vec6& tau, const Vec3& gravity);
// Kinetic and potential energy (potential zero at the base origin).
double kinetic_energy(const Model& m, const Vec6& q, const Vec6& qd);
double potential_energy(const Model& m, const Vec6& q, const Vec3& gravity);

// Inverse kinematics of the wrist centre on a named branch: arm = -1 right (N < 0, the paper's), +1 left;
// elbow = +1 up (M > 0, the paper's), -1 down. Returns false when the point is out of reach.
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
