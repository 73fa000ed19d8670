/* The model library through its C API: URDF loading, kinematics against finite differences and Table I,
 * the singularity parameters, Newton-Euler against energy. Tolerances: analytic identities 1e-12 (a few
 * hundred flops in double precision); central finite differences with h = 1e-6 have O(h^2) truncation and
 * O(eps/h) rounding, so 1e-8 is their honest bound; the energy check integrates with RK4 at 0.1 ms. */
#include "check_main.h"
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "hdrac/robot/model_c.h"

static hdrac_model_t* model;
static const double G[3] = {0, 0, -9.81};

static const char* urdf_path(void) {
  const char* p = getenv("HDRAC_URDF");
  return p ? p : HDRAC_DEFAULT_URDF;
}

static void setup(void) {
  char err[512];
  model = hdrac_model_load(urdf_path(), err, sizeof err);
  ck_assert_msg(model != NULL, "load failed: %s", err);
}
static void teardown(void) { hdrac_model_free(model); }

static unsigned rng = 12345u;
static double urand(double lo, double hi) {
  rng = rng * 1103515245u + 12345u;
  return lo + (hi - lo) * ((rng >> 8) & 0xffffff) / (double)0xffffff;
}
static void random_q(double q[6]) {
  for (int i = 0; i < 6; ++i) q[i] = urand(-M_PI, M_PI);
}
static double det6(const double A[36]) {
  double a[36];
  memcpy(a, A, sizeof a);
  double det = 1;
  for (int c = 0; c < 6; ++c) {
    int p = c;
    for (int r = c + 1; r < 6; ++r)
      if (fabs(a[r * 6 + c]) > fabs(a[p * 6 + c])) p = r;
    if (a[p * 6 + c] == 0) return 0;
    if (p != c) {
      for (int k = 0; k < 6; ++k) {
        double t = a[c * 6 + k];
        a[c * 6 + k] = a[p * 6 + k];
        a[p * 6 + k] = t;
      }
      det = -det;
    }
    det *= a[c * 6 + c];
    for (int r = c + 1; r < 6; ++r) {
      double f = a[r * 6 + c] / a[c * 6 + c];
      for (int k = c; k < 6; ++k) a[r * 6 + k] -= f * a[c * 6 + k];
    }
  }
  return det;
}

/* ---------------------------------------------------------------- load */
static char* write_tmp(const char* text) {
  static char path[64];
  strcpy(path, "/tmp/hdrac-urdf-XXXXXX");
  int fd = mkstemp(path);
  ck_assert_int_ge(fd, 0);
  ck_assert_int_eq(write(fd, text, strlen(text)), (long)strlen(text));
  close(fd);
  return path;
}

START_TEST(figure3_lengths) {
  double g[6];
  ck_assert_int_eq(hdrac_model_puma_geometry(model, g), HDRAC_OK);
  const double fig3[6] = {0.2435, 0.4318, 0.0934, 0.0203, 0.4331, 0.14};
  for (int i = 0; i < 6; ++i) ck_assert_double_eq_tol(g[i], fig3[i], 1e-12);
  double lo[6], hi[6], eff[6];
  ck_assert_int_eq(hdrac_model_limits(model, lo, hi, eff), HDRAC_OK);
  for (int i = 0; i < 6; ++i) {
    ck_assert(lo[i] < hi[i]);
    ck_assert(eff[i] > 19.0 && eff[i] < 200.0);
  }
}
END_TEST

static void expect_error(const char* path, const char* needle) {
  char err[512] = "";
  hdrac_model_t* m = hdrac_model_load(path, err, sizeof err);
  ck_assert_msg(m == NULL, "%s should not load", path);
  ck_assert_msg(strstr(err, path) != NULL, "error does not name the file: %s", err);
  ck_assert_msg(strstr(err, needle) != NULL, "error '%s' lacks '%s'", err, needle);
  ck_assert_msg(strchr(err, '\n') == NULL, "error is not one line: %s", err);
}

START_TEST(bad_files) {
  expect_error("/nonexistent/puma.urdf", "cannot open");
  char* p = write_tmp("<robot name='x'><link name='a'></robot>");
  expect_error(p, "malformed XML");
  unlink(p);
  p = write_tmp("<robot name='x'><link name='base'/><link name='l1'><inertial><mass value='1'/>"
                "<inertia ixx='1' ixy='0' ixz='0' iyy='1' iyz='0' izz='1'/></inertial></link>"
                "<joint name='j1' type='revolute'><parent link='base'/><child link='l1'/>"
                "<limit lower='-1' upper='1' effort='1' velocity='1'/></joint></robot>");
  expect_error(p, "1 revolute joints");
  unlink(p);
  p = write_tmp("<robot name='x'><link name='base'/><link name='l1'/>"
                "<joint name='j1' type='prismatic'><parent link='base'/><child link='l1'/></joint></robot>");
  expect_error(p, "prismatic");
  unlink(p);
}
END_TEST

/* ---------------------------------------------------------------- kinematics */
START_TEST(jacobian_matches_finite_differences) {
  const double h = 1e-6;
  for (int trial = 0; trial < 50; ++trial) {
    double q[6], J[36];
    random_q(q);
    hdrac_model_jacobian(model, q, J);
    for (int j = 0; j < 6; ++j) {
      double qp[6], qm[6], pp[3], pm[3], Rp[9], Rm[9];
      memcpy(qp, q, sizeof qp);
      memcpy(qm, q, sizeof qm);
      qp[j] += h;
      qm[j] -= h;
      hdrac_model_fk(model, qp, pp, Rp, NULL);
      hdrac_model_fk(model, qm, pm, Rm, NULL);
      for (int r = 0; r < 3; ++r) ck_assert_double_eq_tol(J[r * 6 + j], (pp[r] - pm[r]) / (2 * h), 1e-8);
      /* omega^ = dR/dq R^T: the skew part of (Rp - Rm)/(2h) * R^T */
      double R[9], W[9] = {0};
      hdrac_model_fk(model, q, NULL, R, NULL);
      for (int a = 0; a < 3; ++a)
        for (int b = 0; b < 3; ++b)
          for (int c = 0; c < 3; ++c) W[a * 3 + b] += (Rp[a * 3 + c] - Rm[a * 3 + c]) / (2 * h) * R[b * 3 + c];
      ck_assert_double_eq_tol(J[3 * 6 + j], W[2 * 3 + 1], 1e-8);
      ck_assert_double_eq_tol(J[4 * 6 + j], W[0 * 3 + 2], 1e-8);
      ck_assert_double_eq_tol(J[5 * 6 + j], W[1 * 3 + 0], 1e-8);
    }
  }
}
END_TEST

START_TEST(wrist_jacobian_matches_finite_differences) {
  const double h = 1e-6;
  for (int trial = 0; trial < 50; ++trial) {
    double q[6], Jw[18];
    random_q(q);
    hdrac_model_wrist_jacobian(model, q, Jw);
    for (int j = 0; j < 6; ++j) {
      double qp[6], qm[6], wp[3], wm[3];
      memcpy(qp, q, sizeof qp);
      memcpy(qm, q, sizeof qm);
      qp[j] += h;
      qm[j] -= h;
      hdrac_model_fk(model, qp, NULL, NULL, wp);
      hdrac_model_fk(model, qm, NULL, NULL, wm);
      for (int r = 0; r < 3; ++r) ck_assert_double_eq_tol(Jw[r * 6 + j], (wp[r] - wm[r]) / (2 * h), 1e-8);
      if (j >= 3)
        for (int r = 0; r < 3; ++r) ck_assert(Jw[r * 6 + j] == 0.0);
    }
  }
}
END_TEST

START_TEST(table1_step1_matches_computed_js) {
  for (int trial = 0; trial < 200; ++trial) {
    double q[6], Js[36], Jc[36];
    random_q(q);
    ck_assert_int_eq(hdrac_model_jacobian_s(model, q, Js), HDRAC_OK);
    ck_assert_int_eq(hdrac_model_jacobian_s_closed_form(model, q, Jc), HDRAC_OK);
    for (int i = 0; i < 36; ++i) ck_assert_msg(fabs(Js[i] - Jc[i]) < 1e-12, "J^s[%d][%d]: %.15g vs Table I %.15g",
                                               i / 6, i % 6, Js[i], Jc[i]);
  }
}
END_TEST

START_TEST(jdot_qdot_matches_finite_differences) {
  const double h = 1e-6;
  for (int trial = 0; trial < 50; ++trial) {
    double q[6], qd[6], qp[6], qm[6], Jp[36], Jm[36], Wp[18], Wm[18], tool[6], wrist[3];
    random_q(q);
    for (int i = 0; i < 6; ++i) qd[i] = urand(-2, 2);
    for (int i = 0; i < 6; ++i) {
      qp[i] = q[i] + h * qd[i];
      qm[i] = q[i] - h * qd[i];
    }
    hdrac_model_jacobian(model, qp, Jp);
    hdrac_model_jacobian(model, qm, Jm);
    hdrac_model_wrist_jacobian(model, qp, Wp);
    hdrac_model_wrist_jacobian(model, qm, Wm);
    hdrac_model_jdot_qdot(model, q, qd, tool, wrist);
    for (int r = 0; r < 6; ++r) {
      double fd = 0;
      for (int c = 0; c < 6; ++c) fd += (Jp[r * 6 + c] - Jm[r * 6 + c]) / (2 * h) * qd[c];
      ck_assert_double_eq_tol(tool[r], fd, 1e-7);
    }
    for (int r = 0; r < 3; ++r) {
      double fd = 0;
      for (int c = 0; c < 6; ++c) fd += (Wp[r * 6 + c] - Wm[r * 6 + c]) / (2 * h) * qd[c];
      ck_assert_double_eq_tol(wrist[r], fd, 1e-7);
    }
  }
}
END_TEST

START_TEST(ik_round_trip) {
  for (int trial = 0; trial < 200; ++trial) {
    double q[6], wc[3], q123[3], wc2[3], M, N;
    random_q(q);
    hdrac_model_fk(model, q, NULL, NULL, wc);
    hdrac_model_singularity(model, q, &M, &N, NULL);
    const int arm = N < 0 ? -1 : 1, elbow = M > 0 ? 1 : -1;
    ck_assert_int_eq(hdrac_model_wrist_ik(model, wc, arm, elbow, q123), HDRAC_OK);
    for (int i = 0; i < 3; ++i) ck_assert_double_eq_tol(remainder(q123[i] - q[i], 2 * M_PI), 0, 1e-9);
    memcpy(q, q123, sizeof q123);
    hdrac_model_fk(model, q, NULL, NULL, wc2);
    for (int i = 0; i < 3; ++i) ck_assert_double_eq_tol(wc2[i], wc[i], 1e-12);
  }
  const double far[3] = {2.0, 0, 0}, inner[3] = {0.05, 0.05, 0.8};
  ck_assert_int_eq(hdrac_model_wrist_ik(model, far, -1, 1, (double[3]){0}), HDRAC_E_RANGE);
  ck_assert_int_eq(hdrac_model_wrist_ik(model, inner, -1, 1, (double[3]){0}), HDRAC_E_RANGE);
}
END_TEST

START_TEST(paper_start_point_branch) {
  /* (-0.1, 0.2, 0.8), the start of examples 1, 2 and 4, on the paper's branch: right arm, elbow up */
  const double wc[3] = {-0.1, 0.2, 0.8};
  double q[6] = {0}, M, N, w[3];
  ck_assert_int_eq(hdrac_model_wrist_ik(model, wc, -1, 1, q), HDRAC_OK);
  hdrac_model_singularity(model, q, &M, &N, NULL);
  ck_assert(N < 0 && M > 0);
  ck_assert_double_eq_tol(N, -sqrt(0.05 - 0.1501 * 0.1501), 1e-12);
  hdrac_model_fk(model, q, NULL, NULL, w);
  for (int i = 0; i < 3; ++i) ck_assert_double_eq_tol(w[i], wc[i], 1e-12);
}
END_TEST

/* ---------------------------------------------------------------- singularity */
START_TEST(det_j_is_m_n_s5) {
  double g[6];
  hdrac_model_puma_geometry(model, g);
  for (int trial = 0; trial < 500; ++trial) {
    double q[6], J[36], M, N, S5;
    random_q(q);
    hdrac_model_jacobian(model, q, J);
    hdrac_model_singularity(model, q, &M, &N, &S5);
    ck_assert_double_eq_tol(det6(J), M * N * S5, 1e-12);
    /* eq. (41) as printed (+C23 b4) does not vanish with det J */
    const double N41 = sin(q[1] + q[2]) * g[4] + cos(q[1] + q[2]) * g[3] + cos(q[1]) * g[1];
    if (trial == 0) ck_assert(fabs(det6(J) - M * N41 * S5) > 1e-6);
  }
  /* on each singular surface det J vanishes */
  double q[6] = {0.3, -0.7, 1.1, 0.4, 0.0, 0.2}, J[36];
  hdrac_model_jacobian(model, q, J);
  ck_assert_double_eq_tol(det6(J), 0, 1e-14);
  q[4] = 0.5;
  q[2] = atan2(-g[4], g[3]); /* C3 d4 + S3 b4 = 0 */
  hdrac_model_jacobian(model, q, J);
  ck_assert_double_eq_tol(det6(J), 0, 1e-14);
}
END_TEST

START_TEST(n_zero_circle) {
  /* |wrist centre in x-y|^2 = N^2 + (d2 - d3)^2: N = 0 is the circle of radius 0.1501 about z */
  for (int trial = 0; trial < 200; ++trial) {
    double q[6], wc[3], N;
    random_q(q);
    hdrac_model_fk(model, q, NULL, NULL, wc);
    hdrac_model_singularity(model, q, NULL, &N, NULL);
    ck_assert_double_eq_tol(wc[0] * wc[0] + wc[1] * wc[1], N * N + 0.1501 * 0.1501, 1e-12);
  }
  for (int k = 0; k < 12; ++k) {
    const double a = k * M_PI / 6;
    const double wc[3] = {0.1501 * cos(a), 0.1501 * sin(a), 0.8};
    double q[6] = {0}, N;
    ck_assert_int_eq(hdrac_model_wrist_ik(model, wc, -1, 1, q), HDRAC_OK);
    hdrac_model_singularity(model, q, NULL, &N, NULL);
    ck_assert_double_eq_tol(N, 0, 1e-12);
  }
}
END_TEST

START_TEST(example3_target_is_arm_straight_up) {
  const double q[6] = {0, -M_PI / 2, M_PI / 2, 0, 0, 0};
  double p[3], R[9], S5;
  hdrac_model_fk(model, q, p, R, NULL);
  ck_assert_double_eq_tol(p[0], -0.0203, 1e-12);
  ck_assert_double_eq_tol(p[1], 0.1501, 1e-12);
  ck_assert_double_eq_tol(p[2], 1.0049, 1e-12);
  for (int i = 0; i < 9; ++i) ck_assert_double_eq_tol(R[i], (i % 4 == 0) ? 1.0 : 0.0, 1e-12); /* tool along +z */
  hdrac_model_singularity(model, q, NULL, NULL, &S5);
  ck_assert_double_eq_tol(S5, 0, 1e-15);
}
END_TEST

/* ---------------------------------------------------------------- dynamics */
START_TEST(mass_matrix_spd_and_consistent) {
  for (int trial = 0; trial < 50; ++trial) {
    double q[6], qd[6], qdd[6], M[36], t1[6], t0[6];
    random_q(q);
    for (int i = 0; i < 6; ++i) {
      qd[i] = urand(-2, 2);
      qdd[i] = urand(-5, 5);
    }
    hdrac_model_mass_matrix(model, q, M);
    for (int r = 0; r < 6; ++r)
      for (int c = 0; c < 6; ++c) ck_assert(M[r * 6 + c] == M[c * 6 + r]);
    /* positive definite: Cholesky succeeds with positive pivots */
    double L[36] = {0};
    for (int j = 0; j < 6; ++j) {
      double s = M[j * 6 + j];
      for (int k = 0; k < j; ++k) s -= L[j * 6 + k] * L[j * 6 + k];
      ck_assert_msg(s > 1e-6, "pivot %d = %g", j, s);
      L[j * 6 + j] = sqrt(s);
      for (int i = j + 1; i < 6; ++i) {
        double t = M[i * 6 + j];
        for (int k = 0; k < j; ++k) t -= L[i * 6 + k] * L[j * 6 + k];
        L[i * 6 + j] = t / L[j * 6 + j];
      }
    }
    const double zero[6] = {0};
    hdrac_model_inverse_dynamics(model, q, qd, qdd, G, t1);
    hdrac_model_inverse_dynamics(model, q, qd, zero, G, t0);
    for (int r = 0; r < 6; ++r) {
      double Mq = 0;
      for (int c = 0; c < 6; ++c) Mq += M[r * 6 + c] * qdd[c];
      ck_assert_double_eq_tol(t1[r] - t0[r], Mq, 1e-10);
    }
    double back[6];
    hdrac_model_forward_dynamics(model, q, qd, t1, G, back);
    for (int i = 0; i < 6; ++i) ck_assert_double_eq_tol(back[i], qdd[i], 1e-9);
  }
}
END_TEST

START_TEST(gravity_is_gradient_of_potential) {
  const double h = 1e-6, zero[6] = {0};
  for (int trial = 0; trial < 50; ++trial) {
    double q[6], g[6];
    random_q(q);
    hdrac_model_inverse_dynamics(model, q, zero, zero, G, g);
    for (int j = 0; j < 6; ++j) {
      double qp[6], qm[6], Vp, Vm;
      memcpy(qp, q, sizeof qp);
      memcpy(qm, q, sizeof qm);
      qp[j] += h;
      qm[j] -= h;
      hdrac_model_energy(model, qp, zero, G, NULL, &Vp);
      hdrac_model_energy(model, qm, zero, G, NULL, &Vm);
      ck_assert_double_eq_tol(g[j], (Vp - Vm) / (2 * h), 1e-7);
    }
  }
}
END_TEST

/* torque amplitudes scaled to each joint's inertia, so speeds stay in the arm's range */
static const double AMP[6] = {5.0, 5.0, 3.0, 0.05, 0.05, 0.01};
static double test_torque(double t, int i) { return AMP[i] * sin(3.0 * t + i); }

static void deriv(const double x[12], double t, double dx[12]) {
  double tau[6];
  for (int i = 0; i < 6; ++i) tau[i] = test_torque(t, i);
  hdrac_model_forward_dynamics(model, x, x + 6, tau, G, dx + 6);
  memcpy(dx, x + 6, 6 * sizeof(double));
}

START_TEST(power_balance) {
  /* E(T) - E(0) = integral of qd^T tau over a 0.3 s RK4 integration under a varying torque; the trapezoid
 * rule for the work has an O(dt^2) = 1e-8 relative error, RK4 O(dt^4) */
  double x[12] = {0.3, -0.8, 1.2, 0.4, 0.9, -0.3, 0.5, -0.4, 0.6, 1.0, -0.8, 0.7};
  const double dt = 1e-4;
  double T0, V0, T1, V1, work = 0;
  hdrac_model_energy(model, x, x + 6, G, &T0, &V0);
  for (int n = 0; n < 3000; ++n) {
    const double t = n * dt;
    double k1[12], k2[12], k3[12], k4[12], y[12];
    deriv(x, t, k1);
    for (int i = 0; i < 12; ++i) y[i] = x[i] + 0.5 * dt * k1[i];
    deriv(y, t + 0.5 * dt, k2);
    for (int i = 0; i < 12; ++i) y[i] = x[i] + 0.5 * dt * k2[i];
    deriv(y, t + 0.5 * dt, k3);
    for (int i = 0; i < 12; ++i) y[i] = x[i] + dt * k3[i];
    deriv(y, t + dt, k4);
    double p0 = 0, p1 = 0;
    for (int i = 0; i < 6; ++i) p0 += x[i + 6] * test_torque(t, i);
    for (int i = 0; i < 12; ++i) x[i] += dt / 6 * (k1[i] + 2 * k2[i] + 2 * k3[i] + k4[i]);
    for (int i = 0; i < 6; ++i) p1 += x[i + 6] * test_torque(t + dt, i);
    work += 0.5 * dt * (p0 + p1); /* trapezoid: O(dt^2) */
  }
  hdrac_model_energy(model, x, x + 6, G, &T1, &V1);
  const double dE = (T1 + V1) - (T0 + V0);
  ck_assert_msg(fabs(work) > 0.1, "the torque did no work (%g J): the test would prove nothing", work);
  ck_assert_msg(fabs(dE - work) < 1e-6 * (1 + fabs(work)), "dE %.9g J vs work %.9g J", dE, work);
}
END_TEST

int main(void) {
  Suite* s1 = hdrac_suite_create("load");
  TCase* t = tcase_create("load");
  tcase_add_checked_fixture(t, setup, teardown);
  tcase_add_test(t, figure3_lengths);
  tcase_add_test(t, bad_files);
  suite_add_tcase(s1, t);

  Suite* s2 = hdrac_suite_create("kinematics");
  t = tcase_create("kinematics");
  tcase_add_checked_fixture(t, setup, teardown);
  tcase_add_test(t, jacobian_matches_finite_differences);
  tcase_add_test(t, wrist_jacobian_matches_finite_differences);
  tcase_add_test(t, table1_step1_matches_computed_js);
  tcase_add_test(t, jdot_qdot_matches_finite_differences);
  tcase_add_test(t, ik_round_trip);
  tcase_add_test(t, paper_start_point_branch);
  suite_add_tcase(s2, t);

  Suite* s3 = hdrac_suite_create("singularity");
  t = tcase_create("singularity");
  tcase_add_checked_fixture(t, setup, teardown);
  tcase_add_test(t, det_j_is_m_n_s5);
  tcase_add_test(t, n_zero_circle);
  tcase_add_test(t, example3_target_is_arm_straight_up);
  suite_add_tcase(s3, t);

  Suite* s4 = hdrac_suite_create("dynamics");
  t = tcase_create("dynamics");
  tcase_set_timeout(t, 60);
  tcase_add_checked_fixture(t, setup, teardown);
  tcase_add_test(t, mass_matrix_spd_and_consistent);
  tcase_add_test(t, gravity_is_gradient_of_potential);
  tcase_add_test(t, power_balance);
  suite_add_tcase(s4, t);

  return hdrac_check_main();
}
