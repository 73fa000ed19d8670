// Section "controller_tick": the core tick of every scheme x form x task, timed per tick over configurations
// spread over the workspace (near-singular ones included), against the same tick built from Orocos KDL
// (kdl_peer.hpp), interleaved in blocks so that load on the machine falls on both alike; the same tick with
// controller.limits: scale (the URDF's limits kept) in a third interleaved block, against the ignore tick.
// Also the model routines one by one against KDL's, and the allocation count around the ticks (must be 0 for
// hdrac, both ticks); and the 7-joint Panda's tick against its KDL peer (arm_7dof); and the controller node's
// tick with each kind of trajectory against the step target (trajectory_tick). And count_ticks_main, the
// ticks that bench/instructions.py counts under callgrind (the core's, its KDL peer's, with either limits mode,
// and the node's with each kind of trajectory; and the two forms of the pose task's smallest singular triplet).
#include <kdl/chainiksolvervel_wdls.hpp>

#include <algorithm>
#include <cmath>
#include <random>
#include <sstream>
#include <vector>

#include <nlohmann/json.hpp>

#include <hdrac/runtime/clock.hpp>
#include <hdrac/control/controller.hpp>
#include <hdrac/control/singular.hpp>
#include <hdrac/config/config_io.hpp>
#include <hdrac/config/initial_state.hpp>
#include <hdrac/runtime/joint_codec.hpp>

#include "controller_node.hpp"

#include "alloc_count.h"
#include "bench.hpp"
#include "kdl_peer.hpp"
#include "stats.hpp"

namespace hdrac::bench {

TickReference g_tick_reference;

namespace {

using common::mono_ns;
using control::Input;
using control::Output;
using robot::Vec6;

// One tick's input: a configuration and the targets for both tasks.
struct Sample {
  Vec6 q, qd;
  Vec3 target_pose, target_wc;
  control::Vec4 target_orientation;
  Vec3 hold;
  int kind;  // 0 random, 1 near M = 0, 2 near N = 0, 3 near S5 = 0, 4 all three
};

const char* kKindNames[] = {"random", "near_M0", "near_N0", "near_S5_0", "near_all"};

double wrap(double a) { return std::atan2(std::sin(a), std::cos(a)); }

// N(q2) for a fixed q3, Table I's form.
double n_of(const robot::PumaGeometry& g, double q2, double q3) {
  return std::sin(q2 + q3) * g.d4 - std::cos(q2 + q3) * g.b4 + std::cos(q2) * g.b3;
}

// A q2 in [lo, hi] with N(q2, q3) = 0, by a scan and bisection; false when there is none.
bool solve_n0(const robot::PumaGeometry& g, double q3, double lo, double hi, std::mt19937_64& rng, double& q2) {
  const int n = 64;
  std::vector<double> roots;
  double a = lo, fa = n_of(g, a, q3);
  for (int i = 1; i <= n; ++i) {
    const double b = lo + (hi - lo) * i / n, fb = n_of(g, b, q3);
    if ((fa <= 0) != (fb <= 0)) {
      double x0 = a, x1 = b, f0 = fa;
      for (int k = 0; k < 60; ++k) {
        const double m = 0.5 * (x0 + x1), fm = n_of(g, m, q3);
        if ((f0 <= 0) == (fm <= 0)) {
          x0 = m;
          f0 = fm;
        } else {
          x1 = m;
        }
      }
      roots.push_back(0.5 * (x0 + x1));
    }
    a = b;
    fa = fb;
  }
  if (roots.empty()) return false;
  q2 = roots[std::uniform_int_distribution<size_t>(0, roots.size() - 1)(rng)];
  return true;
}

std::vector<Sample> make_samples(const robot::Model& m, int count, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0), u01(0.0, 1.0);
  const Vec6 lo = m.lower_limits(), hi = m.upper_limits();
  const robot::PumaGeometry& g = m.puma;
  // C3 d4 + S3 b4 = 0: tan q3 = -d4 / b4; of the two roots the one inside the limits.
  double q3_m0 = std::atan2(g.d4, -g.b4);
  if (q3_m0 < lo[2] || q3_m0 > hi[2]) q3_m0 = wrap(q3_m0 + M_PI);
  std::vector<Sample> out;
  out.reserve(count);
  for (int i = 0; i < count; ++i) {
    Sample s;
    // 60 % anywhere within the limits, 10 % near each singularity, 10 % near all three at once.
    const int r = i % 10;
    s.kind = r < 6 ? 0 : r - 5;
    for (int j = 0; j < 6; ++j) s.q[j] = lo[j] + (hi[j] - lo[j]) * u01(rng);
    const double tiny = std::pow(10.0, -1.0 - 4.0 * u01(rng));  // 1e-5 .. 1e-1 rad off the singular value
    if (s.kind == 1 || s.kind == 4) s.q[2] = q3_m0 + tiny * (u(rng) < 0 ? -1 : 1) * 0.1;
    if (s.kind == 2 || s.kind == 4) {
      double q2;
      if (solve_n0(g, s.q[2], lo[1], hi[1], rng, q2)) s.q[1] = q2 + tiny * (u(rng) < 0 ? -1 : 1) * 0.1;
    }
    if (s.kind == 3 || s.kind == 4) s.q[4] = tiny * (u(rng) < 0 ? -1 : 1) * 0.1;
    for (int j = 0; j < 6; ++j) s.qd[j] = 1.0 * u(rng);
    robot::Kinematics k;
    robot::forward_kinematics(m, s.q, k);
    const Vec3 dp(u(rng), u(rng), u(rng));
    s.target_pose = k.tool.p + 0.3 * dp;
    s.target_wc = k.wrist_center + 0.3 * dp;
    // A target orientation up to ~90 degrees from the current one.
    const Eigen::AngleAxisd turn(0.5 * M_PI * u01(rng), Vec3(u(rng), u(rng), u(rng) + 1e-3).normalized());
    s.target_orientation = robot::quaternion_from_rotation(turn.toRotationMatrix() * k.tool.R);
    s.hold = s.q.tail<3>() + 0.05 * Vec3(u(rng), u(rng), u(rng));
    out.push_back(s);
  }
  return out;
}

void fill_input(const Sample& s, Task task, Input& in) {
  in.q = s.q;
  in.qd = s.qd;
  in.target_position = task == Task::Pose ? s.target_pose : s.target_wc;
  in.target_orientation = s.target_orientation;
  in.use_orientation = task == Task::Pose;
  in.hold_q456 = s.hold;
}

struct Combo {
  Scheme scheme;
  Variant variant;
  Task task;
  ControllerConfig config(Limits limits = Limits::Ignore) const {
    ControllerConfig c;
    c.scheme = scheme;
    c.variant = variant;
    c.task = task;
    c.limits = limits;
    return c;
  }
};

std::vector<Input> inputs_for(const std::vector<Sample>& samples, Task task) {
  std::vector<Input> inputs(samples.size());
  for (size_t i = 0; i < samples.size(); ++i) fill_input(samples[i], task, inputs[i]);
  return inputs;
}

volatile double g_sink;

// Times `ticks` calls of f(sample), one per tick, over the samples in blocks of `block` starting at `start`.
template <class F, class In, class Out>
void time_block(F&& f, const std::vector<In>& inputs, int64_t start, int64_t block, std::vector<int32_t>& ns,
                Out& out) {
  double sink = 0;
  const int64_t n = int64_t(inputs.size());
  for (int64_t t = start; t < start + block; ++t) {
    const In& in = inputs[size_t(t % n)];
    const int64_t t0 = mono_ns();
    f(in, out);
    const int64_t t1 = mono_ns();
    ns.push_back(int32_t(t1 - t0));
    sink += out.tau[0];
  }
  g_sink = g_sink + sink;
}

// Per-call time of a short routine: p50 over batches of `batch` calls, ns per call.
template <class F>
double per_call_ns(F&& f, int batches, int batch) {
  std::vector<double> v;
  v.reserve(batches);
  for (int b = 0; b < batches; ++b) {
    const int64_t t0 = mono_ns();
    for (int i = 0; i < batch; ++i) f(i);
    const int64_t t1 = mono_ns();
    v.push_back(double(t1 - t0) / batch);
  }
  return summarize(v).p50;
}

void components(const robot::Model& m, const std::vector<Sample>& samples, bool quick, Json& j) {
  KdlPeer peer(m, ControllerConfig(), Vec3(0, 0, -9.81));
  // Short batches, so that few of them are preempted on a loaded machine; the p50 over batches.
  const int batches = quick ? 200 : 4000, batch = 10;
  const size_t n = samples.size();
  robot::Kinematics k;
  robot::Mat6 J;
  Vec6 v6;
  double sink = 0;
  auto S = [&](int i) -> const Sample& { return samples[size_t(i) % n]; };
  j.begin_object("components");
  j.kv("what", "ns per call, p50 over batches of 10 calls cycling through the configurations");
  const double h_fk = per_call_ns([&](int i) { robot::forward_kinematics(m, S(i).q, k); sink += k.tool.p[0]; }, batches, batch);
  const double k_fk = per_call_ns([&](int i) { peer.set_state(S(i).q, S(i).qd); peer.fk_all(); sink += peer.frames()[6].p.x(); }, batches, batch);
  const double h_jac = per_call_ns([&](int i) { robot::forward_kinematics(m, S(i).q, k); robot::tool_jacobian(m, k, J); sink += J(0, 0); }, batches, batch);
  const double k_jac = per_call_ns([&](int i) { peer.set_state(S(i).q, S(i).qd); peer.jacobian(); sink += peer.jac()(0, 0); }, batches, batch);
  const double h_jd = per_call_ns([&](int i) { robot::forward_kinematics(m, S(i).q, k); robot::tool_jdot_qdot(m, k, S(i).qd, v6); sink += v6[0]; }, batches, batch);
  const double k_jd = per_call_ns([&](int i) { peer.set_state(S(i).q, S(i).qd); peer.jdot_qdot(); sink += peer.jdqd().vel.x(); }, batches, batch);
  const Vec6 qdd = Vec6::Constant(0.3);
  const Vec3 g(0, 0, -9.81);
  const double h_rne = per_call_ns([&](int i) { v6 = robot::inverse_dynamics(m, S(i).q, S(i).qd, qdd, g); sink += v6[0]; }, batches, batch);
  const double k_rne = per_call_ns([&](int i) { peer.set_state(S(i).q, S(i).qd); peer.rne(qdd); sink += peer.torque()(0); }, batches, batch);
  std::vector<robot::Mat6> Js(n);
  for (size_t i = 0; i < n; ++i) {
    robot::forward_kinematics(m, samples[i].q, k);
    robot::tool_jacobian(m, k, Js[i]);
  }
  const double svd_full = per_call_ns([&](int i) {
    const Eigen::JacobiSVD<robot::Mat6> svd(Js[size_t(i) % n], Eigen::ComputeFullU | Eigen::ComputeFullV);
    sink += svd.singularValues()[5] + svd.matrixV()(0, 0);
  }, batches, batch);
  const double svd_values = per_call_ns([&](int i) {
    const Eigen::JacobiSVD<robot::Mat6> svd(Js[size_t(i) % n]);
    sink += svd.singularValues()[5];
  }, batches, batch);
  // KDL's own damped least-squares velocity IK, as a reference.
  KDL::Chain chain = kdl_chain(m);
  KDL::ChainIkSolverVel_wdls wdls(chain);
  wdls.setLambda(0.02);
  KDL::JntArray kq(6), kqd(6);
  KDL::Twist tw(KDL::Vector(0.1, -0.2, 0.05), KDL::Vector(0.01, 0.02, -0.03));
  const double k_wdls = per_call_ns([&](int i) {
    for (int a = 0; a < 6; ++a) kq(a) = S(i).q[a];
    wdls.CartToJnt(kq, tw, kqd);
    sink += kqd(0);
  }, batches, batch);
  g_sink = g_sink + sink;
  auto row = [&](const char* key, double h, double kd) {
    j.begin_object(key).kv("hdrac_ns", h).kv("kdl_ns", kd).kv("ratio", ratio(h, kd)).end_object();
  };
  row("forward_kinematics", h_fk, k_fk);
  row("tool_jacobian_with_fk", h_jac, k_jac);
  row("tool_jdot_qdot_with_fk", h_jd, k_jd);
  row("inverse_dynamics_rne", h_rne, k_rne);
  j.kv("eigen_jacobisvd_6x6_full_uv_ns", svd_full);
  j.kv("eigen_jacobisvd_6x6_values_only_ns", svd_values);
  j.kv("kdl_chainiksolvervel_wdls_ns", k_wdls);
  j.end_object();
}

// The largest difference between hdrac's and KDL's model routines over the samples (both built from one
// model): it says the peer computes the same thing.
void agreement(const robot::Model& m, const std::vector<Sample>& samples, Json& j) {
  KdlPeer peer(m, ControllerConfig(), Vec3(0, 0, -9.81));
  double d_fk = 0, d_jac = 0, d_jd = 0, d_rne = 0;
  robot::Kinematics k;
  robot::Mat6 J;
  Vec6 jd;
  const Vec6 qdd = Vec6::Constant(0.3);
  for (const Sample& s : samples) {
    robot::forward_kinematics(m, s.q, k);
    robot::tool_jacobian(m, k, J);
    robot::tool_jdot_qdot(m, k, s.qd, jd);
    const Vec6 tau = robot::inverse_dynamics(m, s.q, s.qd, qdd, Vec3(0, 0, -9.81));
    peer.set_state(s.q, s.qd);
    peer.fk_all();
    peer.jacobian();
    peer.jdot_qdot();
    peer.rne(qdd);
    const KDL::Frame& f = peer.frames()[6];
    for (int a = 0; a < 3; ++a) {
      d_fk = std::max(d_fk, std::fabs(f.p(a) - k.tool.p[a]));
      for (int b = 0; b < 3; ++b) d_fk = std::max(d_fk, std::fabs(f.M(a, b) - k.tool.R(a, b)));
    }
    d_jac = std::max(d_jac, (J - robot::Mat6(peer.jac().data)).cwiseAbs().maxCoeff());
    const KDL::Twist& t = peer.jdqd();
    Vec6 kjd;
    kjd << t.vel.x(), t.vel.y(), t.vel.z(), t.rot.x(), t.rot.y(), t.rot.z();
    d_jd = std::max(d_jd, (jd - kjd).cwiseAbs().maxCoeff());
    d_rne = std::max(d_rne, (tau - Vec6(peer.torque().data)).cwiseAbs().maxCoeff());
  }
  j.begin_object("peer_agreement")
      .kv("what", "max |hdrac - KDL| over the configurations (same chain, same state)")
      .kv("tool_pose", d_fk)
      .kv("tool_jacobian", d_jac)
      .kv("tool_jdot_qdot", d_jd)
      .kv("rne_torque_Nm", d_rne)
      .end_object();
}

// The limit-aware law's cost: each scheme x form x task with controller.limits: scale against the same tick
// with ignore, interleaved in blocks; the delta of the p50s is what the scaling adds.
void limits_cost(const robot::Model& m, const std::vector<Sample>& samples, const std::vector<Combo>& combos,
                 int64_t ticks, Json& j) {
  const Vec3 gravity(0, 0, -9.81);
  const control::JointLimits lim = control::JointLimits::of(m);
  long allocs = 0;
  double worst_delta_p50 = -1e9;
  int64_t scaled_ticks = 0, all_ticks = 0;
  j.begin_object("limits_scale");
  j.kv("what", "controller.limits: scale against ignore, same inputs, blocks of 1000 ticks alternating; "
               "delta = p50(scale) - p50(ignore)");
  j.begin_array("cases");
  for (const Combo& cb : combos) {
    const control::Controller paper(m, cb.config(), gravity), scaled(m, cb.config(Limits::Scale), gravity);
    const std::vector<Input> inputs = inputs_for(samples, cb.task);
    int64_t n_scaled = 0;
    double worst = 0;  // largest |tau_i| / effort_i: must stay <= 1 unless flagged infeasible
    for (const Input& in : inputs) {
      Output o;
      scaled.step(in, o);
      if (o.diag.limits.scale[2] < 1.0) ++n_scaled;
      if (!o.diag.limits.infeasible) worst = std::max(worst, (o.tau.cwiseAbs().cwiseQuotient(lim.effort)).maxCoeff());
    }
    scaled_ticks += n_scaled;
    all_ticks += int64_t(inputs.size());
    std::vector<int32_t> ti, ts;
    ti.reserve(size_t(ticks));
    ts.reserve(size_t(ticks));
    Output out;
    for (int64_t start = 0; start < ticks; start += 1000) {
      const int64_t n = std::min<int64_t>(1000, ticks - start);
      time_block([&](const Input& in, Output& ot) { paper.step(in, ot); }, inputs, start, n, ti, out);
      hdrac_alloc_counting(1);
      const long a0 = hdrac_alloc_count();
      time_block([&](const Input& in, Output& ot) { scaled.step(in, ot); }, inputs, start, n, ts, out);
      allocs += hdrac_alloc_count() - a0;
      hdrac_alloc_counting(0);
    }
    const Summary si = summarize(ti), ss = summarize(ts);
    worst_delta_p50 = std::max(worst_delta_p50, (ss.p50 - si.p50) * 1e-3);
    j.begin_object();
    j.kv("scheme", to_string(cb.scheme)).kv("variant", to_string(cb.variant)).kv("task", to_string(cb.task));
    write_us(j, "ignore", si);
    write_us(j, "scale", ss);
    j.kv("delta_p50_us", (ss.p50 - si.p50) * 1e-3).kv("delta_p99_us", (ss.p99 - si.p99) * 1e-3);
    j.kv("configurations_with_pull_scaled", n_scaled).kv("max_torque_over_effort", worst);
    j.end_object();
  }
  j.end_array();
  j.kv("max_delta_p50_us", worst_delta_p50);
  j.kv("share_of_configurations_scaled", all_ticks ? double(scaled_ticks) / double(all_ticks) : 0.0);
  j.kv("allocations_in_scaled_ticks", int64_t(allocs));
  j.end_object();
}

// The 7-joint Panda (robot/panda.urdf): the N-joint law's tick (svd, dlsm x 4 schemes x 2 tasks: the tool
// frame, 6 x 7, and the tool point, 3 x 7) against the same law on KDL's model routines (KdlArmPeer), in
// interleaved blocks as above; configurations uniform within the joint limits.
void arm_cases(const Options& o, Json& j) {
  using In = control::InputN<7>;
  using Out = control::OutputN<7>;
  const robot::Model7 m = robot::Model7::load(o.source_dir + "/robot/panda.urdf");
  const Vec3 gravity(0, 0, -9.81);
  std::mt19937_64 rng(20261217);
  std::uniform_real_distribution<double> u(-1.0, 1.0), u01(0.0, 1.0);
  const robot::Vec7 lo = m.lower_limits(), hi = m.upper_limits();
  std::vector<In> pose_in, point_in;
  for (int i = 0; i < o.configs; ++i) {
    In in;
    for (int k = 0; k < 7; ++k) {
      in.q[k] = lo[k] + (hi[k] - lo[k]) * u01(rng);
      in.qd[k] = u(rng);
    }
    robot::Kinematics7 k;
    robot::forward_kinematics(m, in.q, k);
    in.target_position = k.tool.p + 0.3 * Vec3(u(rng), u(rng), u(rng));
    const Eigen::AngleAxisd turn(0.5 * M_PI * u01(rng), Vec3(u(rng), u(rng), u(rng) + 1e-3).normalized());
    in.target_orientation = robot::quaternion_from_rotation(turn.toRotationMatrix() * k.tool.R);
    in.use_orientation = true;
    pose_in.push_back(in);
    in.use_orientation = false;
    point_in.push_back(in);
  }
  j.begin_object("arm_7dof");
  j.kv("robot", "robot/panda.urdf").kv("configurations", int64_t(o.configs)).kv("ticks_per_case", o.ticks);
  long allocs = 0;
  double worst = 0;
  j.begin_array("cases");
  for (Task t : {Task::Position, Task::Pose})
    for (Variant v : {Variant::SVD, Variant::DLSM})
      for (Scheme sc : {Scheme::RAC, Scheme::DARAC, Scheme::DRRAC, Scheme::HDRAC}) {
        const ControllerConfig cfg = Combo{sc, v, t}.config();
        const control::ControllerN<7> ctl(m, cfg, gravity);
        KdlArmPeer<7> peer(m, cfg, gravity);
        const std::vector<In>& inputs = t == Task::Pose ? pose_in : point_in;
        double tau_diff = 0;
        for (const In& in : inputs) {
          Out a, b;
          ctl.step(in, a);
          peer.step(in, b);
          tau_diff = std::max(tau_diff, ((a.tau - b.tau).cwiseAbs() / (1.0 + a.tau.cwiseAbs().maxCoeff())).maxCoeff());
        }
        worst = std::max(worst, tau_diff);
        std::vector<int32_t> th, tp;
        th.reserve(size_t(o.ticks));
        tp.reserve(size_t(o.ticks));
        Out out;
        for (int64_t start = 0; start < o.ticks; start += 1000) {
          const int64_t n = std::min<int64_t>(1000, o.ticks - start);
          hdrac_alloc_counting(1);
          const long a0 = hdrac_alloc_count();
          time_block([&](const In& in, Out& ot) { ctl.step(in, ot); }, inputs, start, n, th, out);
          allocs += hdrac_alloc_count() - a0;
          hdrac_alloc_counting(0);
          time_block([&](const In& in, Out& ot) { peer.step(in, ot); }, inputs, start, n, tp, out);
        }
        const Summary sh = summarize(th), sp = summarize(tp);
        j.begin_object();
        j.kv("scheme", to_string(sc)).kv("variant", to_string(v)).kv("task", to_string(t));
        write_us(j, "hdrac", sh);
        write_us(j, "kdl_peer", sp);
        write_ratios(j, "ratio_hdrac_over_peer", sh, sp);
        j.kv("max_rel_torque_diff_vs_peer", tau_diff);
        j.end_object();
      }
  j.end_array();
  j.kv("allocations_in_hdrac_ticks", int64_t(allocs)).kv("max_rel_torque_diff_vs_peer", worst);
  j.end_object();
}

// The trajectory kinds of trajectory_tick and of the instructions section's node cases.
struct TrajectoryKindCase {
  const char* name;
  const char* task;
  const char* block;
};
const TrajectoryKindCase kTrajectoryKinds[] = {
    {"line", "position", "trajectory: {kind: line, to: [0.15, -0.15, 0.6], duration: 2.0}\n"},
    {"waypoints", "position", "trajectory: {kind: waypoints, points: [[0.15, -0.15, 0.6], [0.3, 0.1, 0.5]], max_velocity: 1.0}\n"},
    {"samples", "position", "trajectory: {kind: samples, file: path-through-hole-samples.csv}\n"},
    {"waypoints_oriented", "pose",
     "trajectory: {kind: waypoints, points: [[0.15, -0.15, 0.6, 0.8660254037844387, 0, 0, 0.5], [0.3, 0.1, 0.5]], "
     "max_velocity: 1.0}\n"},
    {"samples_oriented", "pose",
     "trajectory: {kind: samples, samples: ["
     "[0.0, 0.15, -0.15, 0.6, 0, 0, 0, 0, 0, 0, 1, 0, 0, 0, 0, 0, 0.5, 0, 0, 0], "
     "[0.9, 0.2, -0.1, 0.6, 0.1, 0.1, 0, 0, 0, 0, 0.98, 0, 0.198997487421324, 0, 0.3, 0.4, 0.2, 0.1, 0, 0], "
     "[1.8, 0.25, -0.05, 0.6, 0, 0, 0, 0, 0, 0, 0.9, 0.3, 0.3, 0.1, 0, 0, 0, 0, 0, 0]]}\n"},
};

// Counted only in instructions: waypoints_oriented started mid-turn, as a run-time replacement logs it (its
// first segment the position and the rotation vector timed from the start's rates).
const TrajectoryKindCase kReplacementKind = {
    "waypoints_oriented_moving", "pose",
    "trajectory: {kind: waypoints, points: [[0.15, -0.15, 0.6, 0.8660254037844387, 0, 0, 0.5], [0.3, 0.1, 0.5]], "
    "max_velocity: 1.0, from_velocity: [0.2, 0, 0, 0, 0.3, 0], from_acceleration: [0, 0.5, 0, 0.4, 0, 0]}\n"};

// The node's scenario without its trajectory: hdrac dddlsm in `task`, the step target.
std::string node_base(const char* task) {
  return std::string("controller: {scheme: hdrac, variant: dddlsm, task: ") + task + ", damping: rho2}\n" +
         "initial: {position: [-0.1, 0.2, 0.8], arm: right, elbow: up}\n" +
         "target: {position: [0.15, -0.15, 0.6], use_orientation: true}\n";
}

// 600 made-up states 3 ms apart about the start joints: the first 1.8 s of the motion.
std::vector<hdrac::joint_state_t> node_states(const std::string& src) {
  const Scenario step_sc = parse_scenario(node_base("position"), src);
  const robot::Model m = robot::Model::load(step_sc.robot_path);
  const robot::Vec6 q0 = initial_joints(m, step_sc);
  std::vector<hdrac::joint_state_t> states(600);
  for (size_t k = 0; k < states.size(); ++k) {
    hdrac::joint_state_t& st = states[k];
    common::prepare(st, 6);
    st.utime = int64_t(k) * 3000;
    st.seq = int64_t(k);
    st.position.resize(6);
    st.velocity.resize(6);
    st.torque_applied.assign(6, 0.0);
    for (int i = 0; i < 6; ++i) {
      st.position[size_t(i)] = q0[i] + 0.05 * std::sin(0.01 * double(k) * (i + 1));
      st.velocity[size_t(i)] = 0.05 * 0.01 * (i + 1) / 0.003 * std::cos(0.01 * double(k) * (i + 1));
    }
  }
  return states;
}

// The controller node's tick (controller_node.hpp: the law, the set-point, the command) with a trajectory
// against the same node with the step target, on the same made-up states, in interleaved blocks of 1000
// ticks; the states' utime cycles over the motion's first 1.8 s, so every trajectory tick evaluates a
// moving set-point. Allocations counted around both. The waypoints with orientations (R_d, omega_d, omega_d'
// on a 60 degree turn) and the samples with them (the axis of omega turning between the rows) run in the pose
// task, against the step target of the pose task.
void trajectory_cases(const Options& o, Json& j) {
  const std::string src = o.source_dir + "/scenarios/bench.yaml";  // (samples: the file resolves there)
  const auto base = node_base;
  const auto& kinds = kTrajectoryKinds;
  const std::vector<hdrac::joint_state_t> states = node_states(src);
  j.begin_object("trajectory_tick");
  j.kv("what", "ControllerNode::tick, hdrac dddlsm (position task; waypoints_oriented, samples_oriented: pose task), "
              "with a trajectory against the step target of the same task");
  j.kv("ticks_per_case", o.ticks);
  long allocs = 0;
  double worst = 0;
  j.begin_array("cases");
  for (const auto& kd : kinds) {
    controller::ControllerNode with(parse_scenario(base(kd.task) + kd.block, src)), step(parse_scenario(base(kd.task), src));
    hdrac::joint_torque_t cmd;
    common::prepare(cmd, 6);
    with.tick(states[0], cmd);  // the first tick captures the origin and times the waypoints
    step.tick(states[0], cmd);
    std::vector<int32_t> tw, ts;
    tw.reserve(size_t(o.ticks));
    ts.reserve(size_t(o.ticks));
    double sink = 0;
    auto block = [&](controller::ControllerNode& node, int64_t start, int64_t n, std::vector<int32_t>& ns) {
      for (int64_t t = start; t < start + n; ++t) {
        const hdrac::joint_state_t& st = states[size_t(t % int64_t(states.size()))];
        const int64_t t0 = mono_ns();
        node.tick(st, cmd);
        const int64_t t1 = mono_ns();
        ns.push_back(int32_t(t1 - t0));
        sink += cmd.torque[0];
      }
    };
    for (int64_t start = 0; start < o.ticks; start += 1000) {
      const int64_t n = std::min<int64_t>(1000, o.ticks - start);
      hdrac_alloc_counting(1);
      const long a0 = hdrac_alloc_count();
      block(step, start, n, ts);
      block(with, start, n, tw);
      allocs += hdrac_alloc_count() - a0;
      hdrac_alloc_counting(0);
    }
    g_sink = g_sink + sink;
    const Summary sw = summarize(tw), ss = summarize(ts);
    worst = std::max(worst, (sw.p50 - ss.p50) * 1e-3);
    j.begin_object();
    j.kv("kind", kd.name);
    write_us(j, "step_target", ss);
    write_us(j, "trajectory", sw);
    j.kv("task", kd.task);
    j.kv("delta_p50_us", (sw.p50 - ss.p50) * 1e-3).kv("delta_p99_us", (sw.p99 - ss.p99) * 1e-3);
    j.kv("ratio_p50", ss.p50 > 0 ? sw.p50 / ss.p50 : 0.0);
    j.end_object();
  }
  j.end_array();
  j.kv("max_delta_p50_us", worst).kv("allocations_in_node_ticks", int64_t(allocs));
  j.end_object();
}

}  // namespace

void section_tick(const Options& o, Json& j) {
  j.begin_object("controller_tick");
  const int depth = j.depth();
  try {
    const robot::Model model = robot::Model::load(o.source_dir + "/robot/puma560.urdf");
    const Vec3 gravity(0, 0, -9.81);
    const std::vector<Sample> samples = make_samples(model, o.configs, 20261213);
    {
      int kinds[5] = {0, 0, 0, 0, 0};
      int near_delta = 0;
      for (const Sample& s : samples) {
        ++kinds[s.kind];
        const robot::Singularity sg = robot::singularity(model.puma, s.q);
        if (std::min({std::fabs(sg.M), std::fabs(sg.N), std::fabs(sg.S5)}) < 0.02) ++near_delta;
      }
      j.begin_object("configurations").kv("count", int64_t(samples.size()));
      for (int i = 0; i < 5; ++i) j.kv(kKindNames[i], kinds[i]);
      j.kv("min_singularity_param_below_delta_0.02", near_delta);
      j.kv("joint_speeds", "uniform in [-1, 1] rad/s");
      j.kv("targets", "controlled point + up to 0.3 m per axis; orientation up to 90 deg away (pose)");
      j.end_object();
    }
    j.kv("ticks_per_case", o.ticks);
    j.kv("timing", "clock_gettime(CLOCK_MONOTONIC) around each call; blocks of 1000 ticks alternate hdrac / peer");
    {
      std::vector<int32_t> v;
      for (int i = 0; i < 10000; ++i) {
        const int64_t a = mono_ns(), b = mono_ns();
        v.push_back(int32_t(b - a));
      }
      j.kv("clock_overhead_p50_ns", summarize(v).p50);
    }

    std::vector<Combo> combos;
    for (Task t : {Task::Position, Task::Pose})
      for (Variant v : {Variant::DDDLSM, Variant::SVD, Variant::DLSM})
        for (Scheme s : {Scheme::RAC, Scheme::DARAC, Scheme::DRRAC, Scheme::HDRAC}) combos.push_back({s, v, t});

    long allocs_hdrac = 0, allocs_peer = 0;
    int64_t total_hdrac_ticks = 0;
    double worst_tau_diff = 0;
    struct ScaleCase {
      Combo cb;
      Summary ignore, scale;
      int scaled, bounded;
    };
    std::vector<ScaleCase> scale_cases;
    j.begin_array("cases");
    for (const Combo& cb : combos) {
      const ControllerConfig cfg = cb.config();
      const control::Controller ctl(model, cfg, gravity);
      ControllerConfig cfg_scale = cfg;
      cfg_scale.limits = Limits::Scale;
      const control::Controller ctl_scale(model, cfg_scale, gravity);
      KdlPeer peer(model, cfg, gravity);
      const std::vector<Input> inputs = inputs_for(samples, cb.task);
      // The two ticks agree (same law, model routines from two libraries).
      double tau_diff = 0;
      int statuses[5] = {0, 0, 0, 0, 0};
      for (const Input& in : inputs) {
        Output a, b;
        const control::Status sa = ctl.step(in, a);
        peer.step(in, b);
        ++statuses[int(sa)];
        tau_diff = std::max(tau_diff, ((a.tau - b.tau).cwiseAbs() / (1.0 + a.tau.cwiseAbs().maxCoeff())).maxCoeff());
      }
      worst_tau_diff = std::max(worst_tau_diff, tau_diff);
      // the inputs on which scale changes the law's command, and those on which it evaluates the approach bound
      int scaled = 0, bounded = 0;
      for (const Input& in : inputs) {
        Output a;
        ctl_scale.step(in, a);
        const control::LimitReport& r = a.diag.limits;
        scaled += r.scale[0] < 1 || r.scale[1] < 1 || r.scale[2] < 1 || r.approach_cut < 1 || r.approach_brake > 0;
        bounded += std::isfinite(r.approach_bound);
      }
      std::vector<int32_t> th, tp, ts;
      th.reserve(size_t(o.ticks));
      tp.reserve(size_t(o.ticks));
      ts.reserve(size_t(o.ticks));
      Output out;
      const int64_t block = 1000;
      for (int64_t start = 0; start < o.ticks; start += block) {
        const int64_t n = std::min(block, o.ticks - start);
        hdrac_alloc_counting(1);
        const long a0 = hdrac_alloc_count();
        time_block([&](const Input& in, Output& ot) { ctl.step(in, ot); }, inputs, start, n, th, out);
        const long a1 = hdrac_alloc_count();
        time_block([&](const Input& in, Output& ot) { peer.step(in, ot); }, inputs, start, n, tp, out);
        const long a2 = hdrac_alloc_count();
        time_block([&](const Input& in, Output& ot) { ctl_scale.step(in, ot); }, inputs, start, n, ts, out);
        const long a3 = hdrac_alloc_count();
        hdrac_alloc_counting(0);
        allocs_hdrac += (a1 - a0) + (a3 - a2);
        allocs_peer += a2 - a1;
      }
      total_hdrac_ticks += 2 * o.ticks;
      const Summary sh = summarize(th), sp = summarize(tp);
      scale_cases.push_back({cb, sh, summarize(ts), scaled, bounded});
      if (cb.scheme == Scheme::HDRAC && cb.variant == Variant::DDDLSM && cb.task == Task::Position) {
        g_tick_reference.valid = true;
        g_tick_reference.hdrac_dddlsm_position_p50_ns = sh.p50;
      }
      j.begin_object();
      j.kv("scheme", to_string(cb.scheme)).kv("variant", to_string(cb.variant)).kv("task", to_string(cb.task));
      write_us(j, "hdrac", sh);
      write_us(j, "kdl_peer", sp);
      write_ratios(j, "ratio_hdrac_over_peer", sh, sp);
      j.kv("max_rel_torque_diff_vs_peer", tau_diff);
      j.begin_object("status_counts")
          .kv("ok", statuses[0])
          .kv("singular", statuses[2])
          .kv("orientation_undefined", statuses[3])
          .kv("non_finite", statuses[4])
          .end_object();
      j.end_object();
    }
    j.end_array();
    j.kv("limits_scale_what", "controller.limits: scale against ignore, same inputs, interleaved blocks; "
                              "inputs_scaled: inputs whose command the limits change (the rest send the law's own "
                              "command), inputs_bound_evaluated: those on which the approach bound is computed");
    j.begin_array("limits_scale");
    for (const ScaleCase& c : scale_cases) {
      j.begin_object();
      j.kv("scheme", to_string(c.cb.scheme)).kv("variant", to_string(c.cb.variant)).kv("task", to_string(c.cb.task));
      write_us(j, "ignore", c.ignore);
      write_us(j, "scale", c.scale);
      j.kv("scale_minus_ignore_p50_us", (c.scale.p50 - c.ignore.p50) / 1e3);
      j.kv("scale_minus_ignore_p99_us", (c.scale.p99 - c.ignore.p99) / 1e3);
      j.kv("inputs_scaled", c.scaled).kv("inputs_bound_evaluated", c.bounded);
      j.end_object();
    }
    j.end_array();
    j.begin_object("allocations")
        .kv("hdrac_ticks", total_hdrac_ticks)
        .kv("hdrac_core_tick", int64_t(allocs_hdrac))
        .kv("kdl_peer_tick", int64_t(allocs_peer))
        .kv("what", "heap allocations (malloc/calloc/realloc/aligned, operator new included) counted on the timing thread around every timed tick")
        .end_object();
    j.kv("max_rel_torque_diff_vs_peer", worst_tau_diff);
    agreement(model, samples, j);
    limits_cost(model, samples, combos, o.quick ? o.ticks : std::max<int64_t>(o.ticks / 4, 1000), j);
    components(model, samples, o.quick, j);
    arm_cases(o, j);
    trajectory_cases(o, j);
    j.kv("ok", true);
  } catch (const std::exception& e) {
    j.close_to(depth);
    j.kv("ok", false).kv("error", e.what());
  }
  j.end_object();
}

// The only code callgrind counts (--toggle-collect=hdrac_bench_counted_*): n ticks over the inputs, in order.
extern "C" __attribute__((noinline)) double hdrac_bench_counted_core(const control::Controller* c,
                                                                    const Input* in, int64_t n_in, int64_t n,
                                                                    Output* out) {
  double sink = 0;
  for (int64_t t = 0; t < n; ++t) {
    c->step(in[t % n_in], *out);
    sink += out->tau[0];
  }
  return sink;
}

extern "C" __attribute__((noinline)) double hdrac_bench_counted_kdl(KdlPeer* p, const Input* in, int64_t n_in,
                                                                   int64_t n, Output* out) {
  double sink = 0;
  for (int64_t t = 0; t < n; ++t) {
    p->step(in[t % n_in], *out);
    sink += out->tau[0];
  }
  return sink;
}

extern "C" __attribute__((noinline)) double hdrac_bench_counted_node(controller::ControllerNode* node,
                                                                    const hdrac::joint_state_t* st, int64_t n_st,
                                                                    int64_t n, hdrac::joint_torque_t* cmd) {
  double sink = 0;
  for (int64_t t = 0; t < n; ++t) {
    node->tick(st[t % n_st], *cmd);
    sink += cmd->torque[0];
  }
  return sink;
}

extern "C" __attribute__((noinline)) double hdrac_bench_counted_singular(bool direct, const robot::Mat6* J,
                                                                        const double* abs_det, int64_t n_in,
                                                                        int64_t n) {
  double sink = 0, s;
  Vec6 u, v;
  for (int64_t t = 0; t < n; ++t) {
    const int64_t i = t % n_in;
    if (direct) {
      if (!control::smallest_singular_6x6_direct(J[i], abs_det[i], s, u, v)) control::smallest_singular_6x6_eigen(J[i], abs_det[i], s, u, v);
    } else {
      control::smallest_singular_6x6_eigen(J[i], abs_det[i], s, u, v);
    }
    sink += s + v[0];
  }
  return sink;
}

// spec singular:direct|eigen: n calls of the dddlsm pose task's smallest singular triplet (singular.hpp) on the
// tool Jacobians of the core cases' 200 configurations, the direct form (the eigen-solve where it refuses) or
// the eigen-solve alone
static int count_singular(const std::string& source_dir, const std::string& form, int64_t n) {
  if ((form != "direct" && form != "eigen") || n <= 0) {
    std::fprintf(stderr, "hdrac-bench --count-ticks: want singular:direct|eigen and N > 0, got '%s' %lld\n",
                 form.c_str(), static_cast<long long>(n));
    return 2;
  }
  const robot::Model model = robot::Model::load(source_dir + "/robot/puma560.urdf");
  const std::vector<Sample> samples = make_samples(model, 200, 20261213);
  std::vector<robot::Mat6> J(samples.size());
  std::vector<double> abs_det(samples.size());
  int64_t refused = 0;
  for (size_t i = 0; i < samples.size(); ++i) {
    robot::Kinematics k;
    robot::forward_kinematics(model, samples[i].q, k);
    robot::tool_jacobian(model, k, J[i]);
    const robot::Singularity sg = robot::singularity(model.puma, samples[i].q);
    abs_det[i] = std::fabs(sg.M * sg.N * sg.S5);
    double s;
    Vec6 u, v;
    refused += !control::smallest_singular_6x6_direct(J[i], abs_det[i], s, u, v);
  }
  const double sink = hdrac_bench_counted_singular(form == "direct", J.data(), abs_det.data(), int64_t(J.size()), n);
  const nlohmann::json report = {{"ticks", n}, {"configurations", J.size()}, {"direct_refused", refused}, {"checksum", sink}};
  std::printf("%s\n", report.dump().c_str());
  return 0;
}

// spec node:KIND: n ticks of the controller node with trajectory_tick's KIND, or step_position, step_pose (the
// step target of that task), over its states from the first (whose tick, which captures the origin and
// times the waypoints, is not counted)
static int count_node_ticks(const std::string& source_dir, const std::string& kind, int64_t n) {
  std::string text;
  if (kind == "step_position" || kind == "step_pose") text = node_base(kind == "step_pose" ? "pose" : "position");
  for (const TrajectoryKindCase& kd : kTrajectoryKinds)
    if (kind == kd.name) text = node_base(kd.task) + kd.block;
  if (kind == kReplacementKind.name) text = node_base(kReplacementKind.task) + kReplacementKind.block;
  if (text.empty() || n <= 0) {
    std::fprintf(stderr, "hdrac-bench --count-ticks: want node:KIND (step_position, step_pose, a trajectory_tick "
                         "kind or waypoints_oriented_moving) and N > 0, got '%s' %lld\n", kind.c_str(), static_cast<long long>(n));
    return 2;
  }
  const std::string src = source_dir + "/scenarios/bench.yaml";
  const std::vector<hdrac::joint_state_t> states = node_states(src);
  controller::ControllerNode node(parse_scenario(text, src));
  hdrac::joint_torque_t cmd;
  common::prepare(cmd, 6);
  node.tick(states[0], cmd);
  const double sink = hdrac_bench_counted_node(&node, states.data(), int64_t(states.size()), n, &cmd);
  const nlohmann::json report = {{"ticks", n}, {"states", states.size()}, {"checksum", sink}};
  std::printf("%s\n", report.dump().c_str());
  return 0;
}

int count_ticks_main(const std::string& source_dir, const std::string& spec, int64_t n) {
  // spec: hdrac|kdl:SCHEME:VARIANT:TASK[:scale], e.g. hdrac:HDRAC:dddlsm:position (scale: controller.limits:
  // scale, the URDF's limits; hdrac only), node:KIND, or singular:FORM
  if (spec.rfind("node:", 0) == 0) return count_node_ticks(source_dir, spec.substr(5), n);
  if (spec.rfind("singular:", 0) == 0) return count_singular(source_dir, spec.substr(9), n);
  std::vector<std::string> f;
  std::stringstream ss(spec);
  for (std::string x; std::getline(ss, x, ':');) f.push_back(x);
  Combo cb{Scheme::HDRAC, Variant::DDDLSM, Task::Position};
  const bool scale = f.size() == 5 && f[4] == "scale" && f[0] == "hdrac";
  if ((f.size() != 4 && !scale) || (f[0] != "hdrac" && f[0] != "kdl") || !hdrac::parse(f[1], cb.scheme) ||
      !hdrac::parse(f[2], cb.variant) || !hdrac::parse(f[3], cb.task) || n <= 0) {
    std::fprintf(stderr, "hdrac-bench --count-ticks: want hdrac|kdl:SCHEME:VARIANT:TASK, or hdrac:SCHEME:VARIANT:TASK:scale, and N > 0, got '%s' %lld\n",
                 spec.c_str(), static_cast<long long>(n));
    return 2;
  }
  const robot::Model model = robot::Model::load(source_dir + "/robot/puma560.urdf");
  const Vec3 gravity(0, 0, -9.81);
  const std::vector<Input> inputs = inputs_for(make_samples(model, 200, 20261213), cb.task);
  const ControllerConfig cfg = cb.config(scale ? Limits::Scale : Limits::Ignore);
  Output out;
  double sink;
  int64_t fallbacks = 0;  // configurations whose bound direction came from the eigen-solve (singular.hpp)
  if (f[0] == "hdrac") {
    const control::Controller ctl(model, cfg, gravity);
    for (const Input& in : inputs) {
      ctl.step(in, out);
      fallbacks += out.diag.limits.direction_fallback;
    }
    sink = hdrac_bench_counted_core(&ctl, inputs.data(), int64_t(inputs.size()), n, &out);
  } else {
    KdlPeer peer(model, cfg, gravity);
    sink = hdrac_bench_counted_kdl(&peer, inputs.data(), int64_t(inputs.size()), n, &out);
  }
  nlohmann::json report = {{"ticks", n}, {"configurations", inputs.size()}, {"checksum", sink}};
  if (scale) report["direction_fallbacks"] = fallbacks;
  std::printf("%s\n", report.dump().c_str());
  return 0;
}

}  // namespace hdrac::bench
