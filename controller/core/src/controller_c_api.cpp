#include <hdrac/control/controller.hpp>
#include <hdrac/control/controller_c.h>
#include <hdrac/control/law.hpp>
#include <hdrac/control/damping.hpp>

#include <cstring>
#include <exception>

struct hdrac_controller {
  hdrac::control::Controller core;
};

namespace {

void write_err(char* err, int len, const char* msg) {
  if (!err || len <= 0) return;
  std::strncpy(err, msg, static_cast<size_t>(len) - 1);
  err[len - 1] = '\0';
}

template <typename V>
void put(const V& v, double* out, int n) {
  for (int i = 0; i < n; ++i) out[i] = v[i];
}

}  // namespace

extern "C" {

void hdrac_controller_config_default(hdrac_controller_config_t* cfg) {
  if (!cfg) return;
  const hdrac::ControllerConfig c;
  const hdrac::DampingShape* s[4] = {&c.damping_params.rho1, &c.damping_params.rho2, &c.damping_params.rho3,
                                     &c.damping_params.rho4};
  cfg->scheme = static_cast<int>(c.scheme);
  cfg->variant = static_cast<int>(c.variant);
  cfg->task = static_cast<int>(c.task);
  cfg->damping = static_cast<int>(c.damping);
  cfg->orientation_error = static_cast<int>(c.orientation_error);
  for (int i = 0; i < 4; ++i) {
    cfg->rho_max[i] = s[i]->rho_max;
    cfg->epsilon[i] = s[i]->epsilon;
  }
  cfg->s5_scale = c.damping_params.s5_scale;
  cfg->period = c.period;
  cfg->kp = c.kp;
  cfg->kd = c.kd;
  cfg->delta = c.delta;
  cfg->gravity[0] = 0;
  cfg->gravity[1] = 0;
  cfg->gravity[2] = -9.81;
}

hdrac_controller_t* hdrac_controller_create(const char* urdf_path, const hdrac_controller_config_t* cfg, char* err,
                                            int err_len) {
  if (!urdf_path || !cfg) {
    write_err(err, err_len, "null argument");
    return nullptr;
  }
  auto in_range = [](int v, int n) { return v >= 0 && v < n; };
  if (!in_range(cfg->scheme, 4) || !in_range(cfg->variant, 3) || !in_range(cfg->task, 2) ||
      !in_range(cfg->damping, 4) || !in_range(cfg->orientation_error, 4)) {
    write_err(err, err_len, "unknown scheme, variant, task, damping or orientation_error value");
    return nullptr;
  }
  hdrac::ControllerConfig c;
  c.scheme = static_cast<hdrac::Scheme>(cfg->scheme);
  c.variant = static_cast<hdrac::Variant>(cfg->variant);
  c.task = static_cast<hdrac::Task>(cfg->task);
  c.damping = static_cast<hdrac::Damping>(cfg->damping);
  c.orientation_error = static_cast<hdrac::OrientationError>(cfg->orientation_error);
  hdrac::DampingShape* s[4] = {&c.damping_params.rho1, &c.damping_params.rho2, &c.damping_params.rho3,
                               &c.damping_params.rho4};
  for (int i = 0; i < 4; ++i) *s[i] = {cfg->rho_max[i], cfg->epsilon[i]};
  c.damping_params.s5_scale = cfg->s5_scale;
  c.period = cfg->period;
  c.kp = cfg->kp;
  c.kd = cfg->kd;
  c.delta = cfg->delta;
  try {
    return new hdrac_controller{hdrac::control::Controller(
        hdrac::robot::Model::load(urdf_path), c,
        hdrac::control::Vec3(cfg->gravity[0], cfg->gravity[1], cfg->gravity[2]))};
  } catch (const std::exception& e) {
    write_err(err, err_len, e.what());
  } catch (...) {
    write_err(err, err_len, "unknown error");
  }
  return nullptr;
}

void hdrac_controller_free(hdrac_controller_t* c) { delete c; }

int hdrac_controller_step(const hdrac_controller_t* c, const hdrac_controller_input_t* in,
                          hdrac_controller_output_t* out) {
  if (!c || !in || !out) return HDRAC_CTRL_E_ARG;
  hdrac::control::Input x;
  for (int i = 0; i < 6; ++i) {
    x.q[i] = in->q[i];
    x.qd[i] = in->qd[i];
    x.desired_velocity[i] = in->desired_velocity[i];
    x.desired_acceleration[i] = in->desired_acceleration[i];
  }
  for (int i = 0; i < 3; ++i) {
    x.target_position[i] = in->target_position[i];
    x.hold_q456[i] = in->hold_q456[i];
  }
  for (int i = 0; i < 4; ++i) x.target_orientation[i] = in->target_orientation[i];
  x.use_orientation = in->use_orientation != 0;
  hdrac::control::Output y;
  const hdrac::control::Status st = c->core.step(x, y);
  hdrac::control::complete_deferred(c->core, x.q, st, y.diag);
  const hdrac::control::Diagnostics& d = y.diag;
  put(y.qdd, out->qdd, 6);
  put(y.tau, out->tau, 6);
  put(d.ee_position, out->ee_position, 3);
  put(d.ee_orientation, out->ee_orientation, 4);
  put(d.wrist_center, out->wrist_center, 3);
  put(d.controlled_point, out->controlled_point, 3);
  put(d.target_position, out->target_position, 3);
  put(d.target_orientation, out->target_orientation, 4);
  out->position_error = d.position_error;
  out->orientation_error = d.orientation_error;
  put(d.singular_values, out->singular_values, 6);
  out->M = d.M;
  out->N = d.N;
  out->S5 = d.S5;
  out->sigma_min = d.sigma_min;
  out->rho = d.rho;
  out->rho_M = d.rho_M;
  out->rho_N = d.rho_N;
  out->rho_S5 = d.rho_S5;
  out->rho_r = d.rho_r;
  out->lyapunov = d.lyapunov;
  return static_cast<int>(st);
}

double hdrac_damping_factor(int damping, double rho_max, double epsilon, double s) {
  if (damping < 0 || damping > 3) return 0.0;
  return hdrac::control::damping_factor(static_cast<hdrac::Damping>(damping), hdrac::DampingShape{rho_max, epsilon},
                                        s);
}

double hdrac_velocity_damping_rate(double sigma_min, double period, double delta) {
  return hdrac::control::velocity_damping_rate(sigma_min, period, delta);
}

}  // extern "C"
