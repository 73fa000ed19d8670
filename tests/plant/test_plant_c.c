/* The plant through its C API (plant_c.h) with a payload: both engines carry the point mass, and agree with RK4
 * of the payload model's forward dynamics (hdrac_plant_model_forward_dynamics); without the payload that
 * reference is far off; a payload of 0 is the plant without one, to the bit; a payload outside the scenario
 * key's range is refused in one line. */
#include "check_main.h"
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "hdrac/plant/plant_c.h"

#define MAXJ 7
#define PERIODS 100 /* 0.3 s of 3 ms periods */

static const double kG[3] = {0, 0, -9.81};

static void src(char* out, size_t len, const char* rel) {
  const char* root = getenv("HDRAC_SOURCE_DIR");
  snprintf(out, len, "%s/%s", root ? root : ".", rel);
}

static void start(int n, double* q0, double* qd0) {
  for (int i = 0; i < n; ++i) {
    q0[i] = 0.4 * cos(0.5 + i);
    qd0[i] = 0;
  }
}

/* M (n x n, row-major) and a0 = -M^-1 g at (q, 0) of the plant's model, from its forward dynamics alone:
 * the columns of M^-1 are fd(q, 0, e_j) - a0, inverted by Gauss-Jordan with partial pivoting. */
static void mass_and_fall(const hdrac_plant_t* p, int n, const double* q, double* M, double* a0) {
  double zero[MAXJ] = {0}, e[MAXJ], col[MAXJ], A[MAXJ][2 * MAXJ];
  ck_assert_int_eq(hdrac_plant_model_forward_dynamics(p, q, zero, zero, a0), HDRAC_PLANT_OK);
  for (int j = 0; j < n; ++j) {
    for (int i = 0; i < n; ++i) e[i] = i == j;
    ck_assert_int_eq(hdrac_plant_model_forward_dynamics(p, q, zero, e, col), HDRAC_PLANT_OK);
    for (int i = 0; i < n; ++i) A[i][j] = col[i] - a0[i], A[i][n + j] = i == j;
  }
  for (int c = 0; c < n; ++c) {
    int best = c;
    for (int r = c + 1; r < n; ++r)
      if (fabs(A[r][c]) > fabs(A[best][c])) best = r;
    for (int k = 0; k < 2 * n; ++k) {
      const double t = A[c][k];
      A[c][k] = A[best][k], A[best][k] = t;
    }
    const double d = A[c][c];
    for (int k = 0; k < 2 * n; ++k) A[c][k] /= d;
    for (int r = 0; r < n; ++r)
      if (r != c) {
        const double f = A[r][c];
        for (int k = 0; k < 2 * n; ++k) A[r][k] -= f * A[c][k];
      }
  }
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) M[i * n + j] = A[i][n + j];
}

/* The torque of period k: what holds the payload model at the start pose (g = -M a0) plus M times 2 rad/s^2
 * sines, tau = M (a - a0). */
static void torque(int n, int k, const double* M, const double* a0, double* tau) {
  double a[MAXJ];
  for (int i = 0; i < n; ++i) a[i] = 2.0 * sin(2 * M_PI * (0.7 + 0.3 * i) * k * 0.003) - a0[i];
  for (int i = 0; i < n; ++i) {
    tau[i] = 0;
    for (int j = 0; j < n; ++j) tau[i] += M[i * n + j] * a[j];
  }
}

/* RK4 at h of the plant's model (with its payload), tau held; x = (q, qd). */
static void rk4(const hdrac_plant_t* p, int n, double* x, const double* tau, double h) {
  double k[4][2 * MAXJ], y[2 * MAXJ];
  const double c[4] = {0, 0.5, 0.5, 1};
  for (int s = 0; s < 4; ++s) {
    for (int i = 0; i < 2 * n; ++i) y[i] = x[i] + (s ? c[s] * h * k[s - 1][i] : 0);
    for (int i = 0; i < n; ++i) k[s][i] = y[n + i];
    ck_assert_int_eq(hdrac_plant_model_forward_dynamics(p, y, y + n, tau, k[s] + n), HDRAC_PLANT_OK);
  }
  for (int i = 0; i < 2 * n; ++i) x[i] += h / 6 * (k[0][i] + 2 * k[1][i] + 2 * k[2][i] + k[3][i]);
}

static hdrac_plant_t* open_plant(const char* urdf, const char* engine, double payload, const double* q0, const double* qd0) {
  char err[512] = "";
  hdrac_plant_t* p = hdrac_plant_open_payload(urdf, NULL, engine, kG, 0.003, 0.001, q0, qd0, payload, err, sizeof err);
  ck_assert_msg(p != NULL, "%s", err);
  return p;
}

static double max_abs_diff(int m, const double* a, const double* b) {
  double d = 0;
  for (int i = 0; i < m; ++i) d = fmax(d, fabs(a[i] - b[i]));
  return d;
}

/* 0.3 s of held torques with `kg` at the tool point on ODE and MuJoCo against RK4 (0.1 ms) of the payload
 * model and of the bare model (the references' plants serve only their models); the largest state
 * differences relative to the largest |state|. Measured: MuJoCo 2.8e-10 (PUMA) and 4.4e-10 (Panda), ODE 5.0e-4
 * and 5.1e-4 (its first-order step), the bare model 230 and 1.7. */
static void payload_open_loop(const char* rel, double kg) {
  char urdf[1024];
  src(urdf, sizeof urdf, rel);
  hdrac_plant_t* ref = open_plant(urdf, "mujoco", kg, (double[MAXJ]){0}, (double[MAXJ]){0});
  const int n = hdrac_plant_dof(ref);
  ck_assert(n == 6 || n == 7);
  double q0[MAXJ], qd0[MAXJ];
  start(n, q0, qd0);
  hdrac_plant_t* bare_ref = open_plant(urdf, "mujoco", 0, q0, qd0);
  hdrac_plant_t* ode = open_plant(urdf, "ode", kg, q0, qd0);
  hdrac_plant_t* mj = open_plant(urdf, "mujoco", kg, q0, qd0);
  double x[2 * MAXJ], xb[2 * MAXJ], xo[2 * MAXJ], xm[2 * MAXJ], tau[MAXJ];
  for (int i = 0; i < n; ++i) x[i] = xb[i] = q0[i], x[n + i] = xb[n + i] = qd0[i];
  double d_mr = 0, d_or = 0, d_br = 0, scale = 0, M[MAXJ * MAXJ], a0[MAXJ];
  mass_and_fall(ref, n, q0, M, a0);
  for (int k = 0; k < PERIODS; ++k) {
    torque(n, k, M, a0, tau);
    ck_assert_int_eq(hdrac_plant_step(ode, tau), HDRAC_PLANT_OK);
    ck_assert_int_eq(hdrac_plant_step(mj, tau), HDRAC_PLANT_OK);
    for (int r = 0; r < 30; ++r) {
      rk4(ref, n, x, tau, 1e-4);
      rk4(bare_ref, n, xb, tau, 1e-4);
    }
    hdrac_plant_state(ode, xo, xo + n);
    hdrac_plant_state(mj, xm, xm + n);
    for (int i = 0; i < 2 * n; ++i) scale = fmax(scale, fabs(x[i]));
    d_mr = fmax(d_mr, max_abs_diff(2 * n, xm, x));
    d_or = fmax(d_or, max_abs_diff(2 * n, xo, x));
    d_br = fmax(d_br, max_abs_diff(2 * n, xb, x));
  }
  fprintf(stderr, "%s, %g kg through the C API, 0.3 s open loop, relative to max |state| %.3g: MuJoCo-reference %.3g, "
          "ODE-reference %.3g, the reference without the payload %.3g\n", rel, kg, scale, d_mr / scale, d_or / scale,
          d_br / scale);
  ck_assert_msg(d_mr / scale <= 1e-6, "MuJoCo vs the payload model: %.3g", d_mr / scale);
  ck_assert_msg(d_or / scale <= 1e-3, "ODE vs the payload model: %.3g", d_or / scale);
  /* the payload is in both engines: leaving it out of the reference costs far more than either engine's error */
  ck_assert_msg(d_br > 10 * d_or && d_br > 1e4 * d_mr, "without the payload %.3g, ODE %.3g, MuJoCo %.3g", d_br, d_or,
                d_mr);
  hdrac_plant_free(ref);
  hdrac_plant_free(bare_ref);
  hdrac_plant_free(ode);
  hdrac_plant_free(mj);
}

START_TEST(t_payload_agrees) {
  payload_open_loop("robot/puma560.urdf", 1.0);
  payload_open_loop("robot/panda.urdf", 1.0);
}
END_TEST

/* A payload of 0 is hdrac_plant_open's plant, to the bit, on both engines. */
START_TEST(t_payload_zero) {
  char urdf[1024], err[512] = "";
  src(urdf, sizeof urdf, "robot/puma560.urdf");
  double q0[MAXJ], qd0[MAXJ], a[2 * MAXJ], b[2 * MAXJ], tau[MAXJ], M[MAXJ * MAXJ], a0[MAXJ];
  start(6, q0, qd0);
  const char* engines[2] = {"ode", "mujoco"};
  for (int e = 0; e < 2; ++e) {
    hdrac_plant_t* p = hdrac_plant_open(urdf, NULL, engines[e], kG, 0.003, 0.001, q0, qd0, err, sizeof err);
    hdrac_plant_t* z = open_plant(urdf, engines[e], 0, q0, qd0);
    ck_assert_msg(p != NULL, "%s", err);
    mass_and_fall(p, 6, q0, M, a0);
    for (int k = 0; k < 20; ++k) {
      torque(6, k, M, a0, tau);
      ck_assert_int_eq(hdrac_plant_step(p, tau), HDRAC_PLANT_OK);
      ck_assert_int_eq(hdrac_plant_step(z, tau), HDRAC_PLANT_OK);
    }
    hdrac_plant_state(p, a, a + 6);
    hdrac_plant_state(z, b, b + 6);
    ck_assert_msg(memcmp(a, b, sizeof(double) * 12) == 0, "%s: payload 0 differs from no payload", engines[e]);
    hdrac_plant_free(p);
    hdrac_plant_free(z);
  }
}
END_TEST

START_TEST(t_payload_refused) {
  char urdf[1024], err[512];
  src(urdf, sizeof urdf, "robot/puma560.urdf");
  double q0[MAXJ], qd0[MAXJ], qdd[MAXJ];
  start(6, q0, qd0);
  const double bad[3] = {-0.5, NAN, 100.5};
  for (int i = 0; i < 3; ++i)
    for (int e = 0; e < 2; ++e) {
      err[0] = '\0';
      ck_assert_ptr_null(hdrac_plant_open_payload(urdf, NULL, e ? "mujoco" : "ode", kG, 0.003, 0.001, q0, qd0, bad[i],
                                                  err, sizeof err));
      ck_assert_msg(strstr(err, "plant.mismatch.payload") != NULL, "%s", err);
      ck_assert(strchr(err, '\n') == NULL);
    }
  hdrac_plant_t* p = open_plant(urdf, "mujoco", 100, q0, qd0);  /* the range's end is accepted */
  ck_assert_int_eq(hdrac_plant_model_forward_dynamics(NULL, q0, qd0, q0, qdd), HDRAC_PLANT_E_ARG);
  ck_assert_int_eq(hdrac_plant_model_forward_dynamics(p, q0, qd0, NULL, qdd), HDRAC_PLANT_E_ARG);
  hdrac_plant_free(p);
}
END_TEST

int main(void) {
  Suite* s = hdrac_suite_create("plant_c_payload");
  TCase* tc = tcase_create("payload");
  tcase_set_timeout(tc, 120);
  tcase_add_test(tc, t_payload_agrees);
  tcase_add_test(tc, t_payload_zero);
  tcase_add_test(tc, t_payload_refused);
  suite_add_tcase(s, tc);
  return hdrac_check_main();
}
