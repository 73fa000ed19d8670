#include <cstring>

#include "hdrac/robot/model.hpp"
#include "hdrac/robot/model_c.h"

using namespace hdrac::robot;

struct hdrac_model {
  Model model;
};

namespace {

Vec6 v6(const double* a) { return Eigen::Map<const Vec6>(a); }
Vec3 v3(const double* a) { return Eigen::Map<const Vec3>(a); }
template <typename M>
void put(const M& m, double* out) {  // row-major
  for (int r = 0; r < m.rows(); ++r)
    for (int c = 0; c < m.cols(); ++c) out[r * m.cols() + c] = m(r, c);
}

}  // namespace

extern "C" {

hdrac_model_t* hdrac_model_load(const char* path, char* err, int err_len) {
  try {
    if (!path) throw ModelError("(null): no URDF path given");
    return new hdrac_model{Model::load(path)};
  } catch (const std::exception& e) {
    if (err && err_len > 0) {
      std::strncpy(err, e.what(), static_cast<size_t>(err_len) - 1);
      err[err_len - 1] = '\0';
    }
    return nullptr;
  }
}

void hdrac_model_free(hdrac_model_t* m) { delete m; }

int hdrac_model_num_joints(const hdrac_model_t* m) { return m ? kDof : HDRAC_E_ARG; }

int hdrac_model_puma_geometry(const hdrac_model_t* m, double out[6]) {
  if (!m || !out) return HDRAC_E_ARG;
  const PumaGeometry& g = m->model.puma;
  if (!g.valid) return HDRAC_E_MODEL;
  const double v[6] = {g.d2, g.b3, g.d3, g.b4, g.d4, g.h7};
  std::memcpy(out, v, sizeof v);
  return HDRAC_OK;
}

int hdrac_model_limits(const hdrac_model_t* m, double lower[6], double upper[6], double effort[6]) {
  if (!m) return HDRAC_E_ARG;
  for (int i = 0; i < kDof; ++i) {
    if (lower) lower[i] = m->model.joints[i].lower;
    if (upper) upper[i] = m->model.joints[i].upper;
    if (effort) effort[i] = m->model.joints[i].effort;
  }
  return HDRAC_OK;
}

int hdrac_model_fk(const hdrac_model_t* m, const double q[6], double tool_pos[3], double tool_rot[9],
                   double wrist_center[3]) {
  if (!m || !q) return HDRAC_E_ARG;
  Kinematics k;
  forward_kinematics(m->model, v6(q), k);
  if (tool_pos) put(k.tool.p, tool_pos);
  if (tool_rot) put(k.tool.R, tool_rot);
  if (wrist_center) put(k.wrist_center, wrist_center);
  return HDRAC_OK;
}

int hdrac_model_frame(const hdrac_model_t* m, const double q[6], int i, double pos[3], double rot[9]) {
  if (!m || !q || i < 1 || i > kDof) return HDRAC_E_ARG;
  Kinematics k;
  forward_kinematics(m->model, v6(q), k);
  if (pos) put(k.frame[i - 1].p, pos);
  if (rot) put(k.frame[i - 1].R, rot);
  return HDRAC_OK;
}

int hdrac_model_jacobian(const hdrac_model_t* m, const double q[6], double J[36]) {
  if (!m || !q || !J) return HDRAC_E_ARG;
  Kinematics k;
  forward_kinematics(m->model, v6(q), k);
  Mat6 Jt;
  tool_jacobian(m->model, k, Jt);
  put(Jt, J);
  return HDRAC_OK;
}

int hdrac_model_wrist_jacobian(const hdrac_model_t* m, const double q[6], double Jw[18]) {
  if (!m || !q || !Jw) return HDRAC_E_ARG;
  Kinematics k;
  forward_kinematics(m->model, v6(q), k);
  Mat36 J;
  wrist_jacobian(m->model, k, J);
  put(J, Jw);
  return HDRAC_OK;
}

int hdrac_model_jacobian_s(const hdrac_model_t* m, const double q[6], double Js[36]) {
  if (!m || !q || !Js) return HDRAC_E_ARG;
  Kinematics k;
  forward_kinematics(m->model, v6(q), k);
  Mat6 J, S;
  tool_jacobian(m->model, k, J);
  jacobian_s(k, J, S);
  put(S, Js);
  return HDRAC_OK;
}

int hdrac_model_jacobian_s_closed_form(const hdrac_model_t* m, const double q[6], double Js[36]) {
  if (!m || !q || !Js) return HDRAC_E_ARG;
  if (!m->model.puma.valid) return HDRAC_E_MODEL;
  Mat6 S;
  jacobian_s_closed_form(m->model.puma, v6(q), S);
  put(S, Js);
  return HDRAC_OK;
}

int hdrac_model_jdot_qdot(const hdrac_model_t* m, const double q[6], const double qd[6], double tool[6],
                          double wrist[3]) {
  if (!m || !q || !qd) return HDRAC_E_ARG;
  Kinematics k;
  forward_kinematics(m->model, v6(q), k);
  if (tool) {
    Vec6 t;
    tool_jdot_qdot(m->model, k, v6(qd), t);
    put(t, tool);
  }
  if (wrist) {
    Vec3 w;
    wrist_jdot_qdot(m->model, k, v6(qd), w);
    put(w, wrist);
  }
  return HDRAC_OK;
}

int hdrac_model_singularity(const hdrac_model_t* m, const double q[6], double* M, double* N, double* S5) {
  if (!m || !q) return HDRAC_E_ARG;
  if (!m->model.puma.valid) return HDRAC_E_MODEL;
  const Singularity s = singularity(m->model.puma, v6(q));
  if (M) *M = s.M;
  if (N) *N = s.N;
  if (S5) *S5 = s.S5;
  return HDRAC_OK;
}

int hdrac_model_inverse_dynamics(const hdrac_model_t* m, const double q[6], const double qd[6],
                                 const double qdd[6], const double gravity[3], double tau[6]) {
  if (!m || !q || !qd || !qdd || !gravity || !tau) return HDRAC_E_ARG;
  put(inverse_dynamics(m->model, v6(q), v6(qd), v6(qdd), v3(gravity)), tau);
  return HDRAC_OK;
}

int hdrac_model_mass_matrix(const hdrac_model_t* m, const double q[6], double M[36]) {
  if (!m || !q || !M) return HDRAC_E_ARG;
  put(mass_matrix(m->model, v6(q)), M);
  return HDRAC_OK;
}

int hdrac_model_forward_dynamics(const hdrac_model_t* m, const double q[6], const double qd[6],
                                 const double tau[6], const double gravity[3], double qdd[6]) {
  if (!m || !q || !qd || !tau || !gravity || !qdd) return HDRAC_E_ARG;
  put(forward_dynamics(m->model, v6(q), v6(qd), v6(tau), v3(gravity)), qdd);
  return HDRAC_OK;
}

int hdrac_model_energy(const hdrac_model_t* m, const double q[6], const double qd[6], const double gravity[3],
                       double* kinetic, double* potential) {
  if (!m || !q || !qd || !gravity) return HDRAC_E_ARG;
  if (kinetic) *kinetic = kinetic_energy(m->model, v6(q), v6(qd));
  if (potential) *potential = potential_energy(m->model, v6(q), v3(gravity));
  return HDRAC_OK;
}

int hdrac_model_wrist_ik(const hdrac_model_t* m, const double wc[3], int arm, int elbow, double q123[3]) {
  if (!m || !wc || !q123) return HDRAC_E_ARG;
  if (!m->model.puma.valid) return HDRAC_E_MODEL;
  return wrist_ik(m->model.puma, v3(wc), arm, elbow, q123[0], q123[1], q123[2]) ? HDRAC_OK : HDRAC_E_RANGE;
}

}  // extern "C"
