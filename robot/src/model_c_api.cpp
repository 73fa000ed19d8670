#include <cstring>

#include "hdrac/robot/model.hpp"
#include "hdrac/robot/model_c.h"

using namespace hdrac::robot;

struct hdrac_model {
  AnyModel model;
};

namespace {

template <int N>
VecOf<N> vn(const double* a) {
  return Eigen::Map<const VecOf<N>>(a);
}
Vec3 v3(const double* a) { return Eigen::Map<const Vec3>(a); }
template <typename M>
void put(const M& m, double* out) {  // row-major
  for (int r = 0; r < m.rows(); ++r)
    for (int c = 0; c < m.cols(); ++c) out[r * m.cols() + c] = m(r, c);
}

// Runs f(model) on the model of whichever size it is.
template <typename F>
int with(const hdrac_model_t* m, F&& f) {
  return std::visit([&](const auto& model) { return f(model); }, m->model);
}

hdrac_model_t* load(const char* path, const char* tool, char* err, int err_len) {
  try {
    if (!path) throw ModelError("(null): no URDF path given");
    return new hdrac_model{load_any(path, tool ? tool : "tool")};
  } catch (const std::exception& e) {
    if (err && err_len > 0) {
      std::strncpy(err, e.what(), static_cast<size_t>(err_len) - 1);
      err[err_len - 1] = '\0';
    }
    return nullptr;
  }
}

template <int N>
int frame_pose(const ModelN<N>& m, const double* q, int i, bool link, double* pos, double* rot) {
  if (i < 1 || i > N) return HDRAC_E_ARG;
  KinematicsN<N> k;
  forward_kinematics(m, vn<N>(q), k);
  const Pose f = link ? link_pose(m, k, i - 1) : k.frame[size_t(i - 1)];
  if (pos) put(f.p, pos);
  if (rot) put(f.R, rot);
  return HDRAC_OK;
}

}  // namespace

extern "C" {

hdrac_model_t* hdrac_model_load(const char* path, char* err, int err_len) { return load(path, nullptr, err, err_len); }
hdrac_model_t* hdrac_model_load_tool(const char* path, const char* tool, char* err, int err_len) {
  return load(path, tool, err, err_len);
}

void hdrac_model_free(hdrac_model_t* m) { delete m; }

int hdrac_model_dof(const hdrac_model_t* m) {
  if (!m) return HDRAC_E_ARG;
  return with(m, [](const auto& model) { return model.dof; });
}

int hdrac_model_wrist_frame(const hdrac_model_t* m) {
  if (!m) return HDRAC_E_ARG;
  return with(m, [](const auto& model) { return model.wrist_frame; });
}

int hdrac_model_puma_geometry(const hdrac_model_t* m, double out[6]) {
  if (!m || !out) return HDRAC_E_ARG;
  const Model* six = std::get_if<Model>(&m->model);
  if (!six || !six->puma.valid) return HDRAC_E_MODEL;
  const PumaGeometry& g = six->puma;
  const double v[6] = {g.d2, g.b3, g.d3, g.b4, g.d4, g.h7};
  std::memcpy(out, v, sizeof v);
  return HDRAC_OK;
}

int hdrac_model_limits(const hdrac_model_t* m, double* lower, double* upper, double* effort) {
  if (!m) return HDRAC_E_ARG;
  return with(m, [&](const auto& model) {
    for (int i = 0; i < model.dof; ++i) {
      if (lower) lower[i] = model.joints[size_t(i)].lower;
      if (upper) upper[i] = model.joints[size_t(i)].upper;
      if (effort) effort[i] = model.joints[size_t(i)].effort;
    }
    return HDRAC_OK;
  });
}

int hdrac_model_fk(const hdrac_model_t* m, const double* q, double tool_pos[3], double tool_rot[9],
                   double wrist_center[3]) {
  if (!m || !q) return HDRAC_E_ARG;
  return with(m, [&](const auto& model) {
    constexpr int N = std::decay_t<decltype(model)>::dof;
    KinematicsN<N> k;
    forward_kinematics(model, vn<N>(q), k);
    if (tool_pos) put(k.tool.p, tool_pos);
    if (tool_rot) put(k.tool.R, tool_rot);
    if (wrist_center) put(k.wrist_center, wrist_center);
    return HDRAC_OK;
  });
}

int hdrac_model_frame(const hdrac_model_t* m, const double* q, int i, double pos[3], double rot[9]) {
  if (!m || !q) return HDRAC_E_ARG;
  return with(m, [&](const auto& model) { return frame_pose(model, q, i, false, pos, rot); });
}

int hdrac_model_link_frame(const hdrac_model_t* m, const double* q, int i, double pos[3], double rot[9]) {
  if (!m || !q) return HDRAC_E_ARG;
  return with(m, [&](const auto& model) { return frame_pose(model, q, i, true, pos, rot); });
}

int hdrac_model_jacobian(const hdrac_model_t* m, const double* q, double* J) {
  if (!m || !q || !J) return HDRAC_E_ARG;
  return with(m, [&](const auto& model) {
    constexpr int N = std::decay_t<decltype(model)>::dof;
    KinematicsN<N> k;
    forward_kinematics(model, vn<N>(q), k);
    JacobianOf<N> Jt;
    tool_jacobian(model, k, Jt);
    put(Jt, J);
    return HDRAC_OK;
  });
}

int hdrac_model_wrist_jacobian(const hdrac_model_t* m, const double* q, double* Jw) {
  if (!m || !q || !Jw) return HDRAC_E_ARG;
  return with(m, [&](const auto& model) {
    constexpr int N = std::decay_t<decltype(model)>::dof;
    KinematicsN<N> k;
    forward_kinematics(model, vn<N>(q), k);
    PointJacobianOf<N> J;
    wrist_jacobian(model, k, J);
    put(J, Jw);
    return HDRAC_OK;
  });
}

int hdrac_model_jacobian_s(const hdrac_model_t* m, const double* q, double Js[36]) {
  if (!m || !q || !Js) return HDRAC_E_ARG;
  const Model* six = std::get_if<Model>(&m->model);
  if (!six) return HDRAC_E_MODEL;
  Kinematics k;
  forward_kinematics(*six, vn<6>(q), k);
  Mat6 J, S;
  tool_jacobian(*six, k, J);
  jacobian_s(k, J, S);
  put(S, Js);
  return HDRAC_OK;
}

int hdrac_model_jacobian_s_closed_form(const hdrac_model_t* m, const double* q, double Js[36]) {
  if (!m || !q || !Js) return HDRAC_E_ARG;
  const Model* six = std::get_if<Model>(&m->model);
  if (!six || !six->puma.valid) return HDRAC_E_MODEL;
  Mat6 S;
  jacobian_s_closed_form(six->puma, vn<6>(q), S);
  put(S, Js);
  return HDRAC_OK;
}

int hdrac_model_jdot_qdot(const hdrac_model_t* m, const double* q, const double* qd, double tool[6],
                          double wrist[3]) {
  if (!m || !q || !qd) return HDRAC_E_ARG;
  return with(m, [&](const auto& model) {
    constexpr int N = std::decay_t<decltype(model)>::dof;
    KinematicsN<N> k;
    forward_kinematics(model, vn<N>(q), k);
    if (tool) {
      Vec6 t;
      tool_jdot_qdot(model, k, vn<N>(qd), t);
      put(t, tool);
    }
    if (wrist) {
      Vec3 w;
      wrist_jdot_qdot(model, k, vn<N>(qd), w);
      put(w, wrist);
    }
    return HDRAC_OK;
  });
}

int hdrac_model_singularity(const hdrac_model_t* m, const double* q, double* M, double* N, double* S5) {
  if (!m || !q) return HDRAC_E_ARG;
  const Model* six = std::get_if<Model>(&m->model);
  if (!six || !six->puma.valid) return HDRAC_E_MODEL;
  const Singularity s = singularity(six->puma, vn<6>(q));
  if (M) *M = s.M;
  if (N) *N = s.N;
  if (S5) *S5 = s.S5;
  return HDRAC_OK;
}

int hdrac_model_inverse_dynamics(const hdrac_model_t* m, const double* q, const double* qd, const double* qdd,
                                 const double gravity[3], double* tau) {
  if (!m || !q || !qd || !qdd || !gravity || !tau) return HDRAC_E_ARG;
  return with(m, [&](const auto& model) {
    constexpr int N = std::decay_t<decltype(model)>::dof;
    put(inverse_dynamics(model, vn<N>(q), vn<N>(qd), vn<N>(qdd), v3(gravity)), tau);
    return HDRAC_OK;
  });
}

int hdrac_model_mass_matrix(const hdrac_model_t* m, const double* q, double* M) {
  if (!m || !q || !M) return HDRAC_E_ARG;
  return with(m, [&](const auto& model) {
    constexpr int N = std::decay_t<decltype(model)>::dof;
    put(mass_matrix(model, vn<N>(q)), M);
    return HDRAC_OK;
  });
}

int hdrac_model_forward_dynamics(const hdrac_model_t* m, const double* q, const double* qd, const double* tau,
                                 const double gravity[3], double* qdd) {
  if (!m || !q || !qd || !tau || !gravity || !qdd) return HDRAC_E_ARG;
  return with(m, [&](const auto& model) {
    constexpr int N = std::decay_t<decltype(model)>::dof;
    put(forward_dynamics(model, vn<N>(q), vn<N>(qd), vn<N>(tau), v3(gravity)), qdd);
    return HDRAC_OK;
  });
}

int hdrac_model_energy(const hdrac_model_t* m, const double* q, const double* qd, const double gravity[3],
                       double* kinetic, double* potential) {
  if (!m || !q || !qd || !gravity) return HDRAC_E_ARG;
  return with(m, [&](const auto& model) {
    constexpr int N = std::decay_t<decltype(model)>::dof;
    if (kinetic) *kinetic = kinetic_energy(model, vn<N>(q), vn<N>(qd));
    if (potential) *potential = potential_energy(model, vn<N>(q), v3(gravity));
    return HDRAC_OK;
  });
}

int hdrac_model_wrist_ik(const hdrac_model_t* m, const double wc[3], int arm, int elbow, double q123[3]) {
  if (!m || !wc || !q123) return HDRAC_E_ARG;
  const Model* six = std::get_if<Model>(&m->model);
  if (!six || !six->puma.valid) return HDRAC_E_MODEL;
  return wrist_ik(six->puma, v3(wc), arm, elbow, q123[0], q123[1], q123[2]) ? HDRAC_OK : HDRAC_E_RANGE;
}

}  // extern "C"
