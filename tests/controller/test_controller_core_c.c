/* The controller core through its C API: defaults, creation errors, one tick's outputs against the model's
 * C API, the safe outputs on bad input. Tolerances: 1e-12 for the same quantity computed twice. */
#include "check_main.h"
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "hdrac/control/controller_c.h"
#include "hdrac/robot/model_c.h"

static const char* urdf_path(void) {
  const char* p = getenv("HDRAC_URDF");
  return p ? p : HDRAC_DEFAULT_URDF;
}

START_TEST(t_defaults) {
  hdrac_controller_config_t c;
  hdrac_controller_config_default(&c);
  ck_assert_int_eq(c.scheme, HDRAC_SCHEME_HDRAC);
  ck_assert_int_eq(c.variant, HDRAC_VARIANT_DDDLSM);
  ck_assert_int_eq(c.task, HDRAC_TASK_POSITION);
  ck_assert_int_eq(c.damping, HDRAC_DAMPING_RHO2);
  ck_assert_int_eq(c.orientation_error, HDRAC_OERR_SIN);
  ck_assert(c.period == 0.003 && c.kp == 64 && c.kd == 16 && c.delta == 0.02 && c.s5_scale == 0.5);
  ck_assert(c.rho_max[1] == 0.02 && c.rho_max[2] == 0.02578 && c.rho_max[3] == 0.02041 && c.epsilon[2] == 0.1);
  ck_assert(fabs(hdrac_damping_factor(HDRAC_DAMPING_RHO2, 0.02, 0.1, 0.02) - 0.02) < 1e-15);
  ck_assert(fabs(hdrac_damping_factor(HDRAC_DAMPING_RHO3, 0.02578, 0.1, 0.05) - 0.01289) < 1e-15);
  ck_assert(fabs(hdrac_velocity_damping_rate(0.005, 0.003, 0.02) - 250.0) < 1e-9);
}
END_TEST

START_TEST(t_create_errors) {
  hdrac_controller_config_t c;
  char err[256];
  hdrac_controller_config_default(&c);
  err[0] = 0;
  ck_assert_ptr_null(hdrac_controller_create("/nonexistent.urdf", &c, err, sizeof err));
  ck_assert(strlen(err) > 0);
  c.period = -1;
  err[0] = 0;
  ck_assert_ptr_null(hdrac_controller_create(urdf_path(), &c, err, sizeof err));
  ck_assert_msg(strstr(err, "period") != NULL, "%s", err);
  hdrac_controller_config_default(&c);
  c.scheme = 7;
  ck_assert_ptr_null(hdrac_controller_create(urdf_path(), &c, err, sizeof err));
  ck_assert_int_eq(hdrac_controller_step(NULL, NULL, NULL), HDRAC_CTRL_E_ARG);
}
END_TEST

START_TEST(t_step) {
  /* Example 2's first tick (position task): the wrist centre, the error and |tau| against the model. */
  char err[256];
  hdrac_controller_config_t c;
  hdrac_controller_config_default(&c);
  hdrac_controller_t* ctl = hdrac_controller_create(urdf_path(), &c, err, sizeof err);
  ck_assert_msg(ctl != NULL, "%s", err);
  hdrac_model_t* m = hdrac_model_load(urdf_path(), err, sizeof err);
  ck_assert(m != NULL);
  hdrac_controller_input_t in;
  memset(&in, 0, sizeof in);
  const double wc[3] = {-0.1, 0.2, 0.8};
  double q123[3];
  ck_assert_int_eq(hdrac_model_wrist_ik(m, wc, -1, 1, q123), 0);
  for (int i = 0; i < 3; ++i) in.q[i] = q123[i];
  in.q[4] = 0.5;
  in.target_position[0] = -0.05;
  in.target_position[1] = 0.05;
  in.target_position[2] = 0.8;
  in.target_orientation[0] = 1;
  in.hold_q456[1] = 0.5;
  hdrac_controller_output_t out;
  ck_assert_int_eq(hdrac_controller_step(ctl, &in, &out), HDRAC_CTRL_OK);
  for (int i = 0; i < 3; ++i) ck_assert(fabs(out.wrist_center[i] - wc[i]) < 1e-12);
  const double e = sqrt(0.05 * 0.05 + 0.15 * 0.15);
  ck_assert(fabs(out.position_error - e) < 1e-12);
  double M, N, S5;
  hdrac_model_singularity(m, in.q, &M, &N, &S5);
  ck_assert(out.M == M && out.N == N && out.S5 == S5);
  ck_assert(out.N < 0 && out.M > 0 && out.rho_r == 0);
  /* At rest, tau = M qdd* + g-terms: compare with the model's Newton-Euler. */
  double tau[6];
  const double g[3] = {0, 0, -9.81};
  hdrac_model_inverse_dynamics(m, in.q, in.qd, out.qdd, g, tau);
  for (int i = 0; i < 6; ++i) ck_assert(fabs(out.tau[i] - tau[i]) < 1e-9 * (1 + fabs(tau[i])));
  /* Wrist held on its start: no wrist command at rest. */
  for (int i = 3; i < 6; ++i) ck_assert(fabs(out.qdd[i]) < 1e-12);
  /* A NaN joint rate: bad input, finite zero outputs. */
  in.qd[1] = NAN;
  ck_assert_int_eq(hdrac_controller_step(ctl, &in, &out), HDRAC_CTRL_S_BAD_INPUT);
  for (int i = 0; i < 6; ++i) ck_assert(out.qdd[i] == 0 && out.tau[i] == 0);
  hdrac_model_free(m);
  hdrac_controller_free(ctl);
}
END_TEST

int main(void) {
  Suite* s = hdrac_suite_create("c_api");
  TCase* tc = tcase_create("c_api");
  tcase_add_test(tc, t_defaults);
  tcase_add_test(tc, t_create_errors);
  tcase_add_test(tc, t_step);
  suite_add_tcase(s, tc);
  return hdrac_check_main();
}
