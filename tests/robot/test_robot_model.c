/* The model library through its C API: URDF loading, kinematics against finite differences and Table I,
 * the singularity parameters, Newton-Euler against energy. HDRAC_URDF names the robot (the PUMA 560 by
 * default; robot/ur5.urdf and robot/panda.urdf too): the checks that hold for any chain of n joints run on
 * each, the PUMA's closed forms on the PUMA, and each other robot has its own facts, derived by hand from its
 * URDF, in the load and singularity suites. Tolerances: analytic identities 1e-12 (a few
 * hundred flops in double precision); central finite differences with h = 1e-6 have O(h^2) truncation and
 * O(eps/h) rounding, so 1e-8 is their honest bound; the energy check integrates with RK4 at 0.1 ms. */
#include "check_main.h"
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "hdrac/robot/model_c.h"

#define NMAX 7
static hdrac_model_t* model;
static int n; /* joints of the model */
static const double G[3] = {0, 0, -9.81};

static const char* urdf_path(void) {
  const char* p = getenv("HDRAC_URDF");
  return p ? p : HDRAC_DEFAULT_URDF;
}

static void setup(void) {
  char err[512];
  model = hdrac_model_load(urdf_path(), err, sizeof err);
  ck_assert_msg(model != NULL, "load failed: %s", err);
  n = hdrac_model_dof(model);
}
static void teardown(void) { hdrac_model_free(model); }

static unsigned rng = 12345u;
static double urand(double lo, double hi) {
  rng = rng * 1103515245u + 12345u;
  return lo + (hi - lo) * ((rng >> 8) & 0xffffff) / (double)0xffffff;
}
static void random_q(double q[NMAX]) {
  for (int i = 0; i < n; ++i) q[i] = urand(-M_PI, M_PI);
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
  ck_assert_int_eq(hdrac_model_dof(model), 6);
  ck_assert_int_eq(hdrac_model_dof(NULL), HDRAC_E_ARG);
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

/* The PUMA's URDF with the first `from` replaced by `to`, written to a temporary file. */
static char* puma_with(const char* from, const char* to) {
  FILE* f = fopen(HDRAC_DEFAULT_URDF, "rb");
  ck_assert(f != NULL);
  static char text[1 << 16];
  const size_t n = fread(text, 1, sizeof text - 1, f);
  fclose(f);
  text[n] = 0;
  char* at = strstr(text, from);
  ck_assert_msg(at != NULL, "'%s' not in the PUMA's URDF", from);
  static char out[(1 << 16) + 256];
  ck_assert(n + strlen(to) < sizeof out);
  const size_t head = (size_t)(at - text);
  memcpy(out, text, head);
  strcpy(out + head, to);
  strcat(out, at + strlen(from));
  return write_tmp(out);
}

START_TEST(urdf_rules) {
  /* a mimic joint on the chain: refused, naming it and the joint it mimics */
  char* p = puma_with("<parent link=\"link1\"/>", "<parent link=\"link1\"/><mimic joint=\"joint1\"/>");
  expect_error(p, "joint joint2 mimics joint joint1");
  unlink(p);
  p = puma_with("<parent link=\"link1\"/>", "<parent link=\"link1\"/><mimic/>");
  expect_error(p, "<mimic> without a joint");
  unlink(p);
  /* a joint name, a link name used twice */
  p = puma_with("<joint name=\"joint2\"", "<joint name=\"joint1\"");
  expect_error(p, "joint joint1 is defined twice");
  unlink(p);
  p = puma_with("<link name=\"link2\">", "<link name=\"link1\">");
  expect_error(p, "link link1 is defined twice");
  unlink(p);
  /* a negative effort */
  p = puma_with("effort=\"186.4\"", "effort=\"-1\"");
  expect_error(p, "must not be negative");
  unlink(p);
  /* finite but huge lengths, masses, inertias: beyond 1e6 in magnitude (a centre of mass 1e201 m out made the
     mass matrix infinite) */
  p = puma_with("<origin xyz=\"0 0.2435 0\"", "<origin xyz=\"0 1e201 0\"");
  expect_error(p, "joint joint2 origin xyz is beyond 1000000 in magnitude");
  unlink(p);
  p = puma_with("<mass value=\"1.0\"/>", "<mass value=\"2e6\"/>");
  expect_error(p, "mass value is beyond 1000000");
  unlink(p);
  p = puma_with("izz=\"0.35\"", "izz=\"-1e300\"");
  expect_error(p, "izz is beyond 1000000");
  unlink(p);
  /* joint 1 continuous without its <limit>: no effort and no speed bound (+inf), an unbounded range */
  {
    FILE* f = fopen(HDRAC_DEFAULT_URDF, "rb");
    ck_assert(f != NULL);
    static char text[1 << 16], out[1 << 16];
    const size_t n = fread(text, 1, sizeof text - 1, f);
    fclose(f);
    text[n] = 0;
    const char* from = "<joint name=\"joint1\" type=\"revolute\">";
    char* at = strstr(text, from);
    char* lim = at ? strstr(at, "<limit") : NULL;
    char* lim_end = lim ? strstr(lim, "/>") : NULL;
    ck_assert(at && lim && lim_end);
    snprintf(out, sizeof out, "%.*s<joint name=\"joint1\" type=\"continuous\">%.*s%s", (int)(at - text), text,
             (int)(lim - (at + strlen(from))), at + strlen(from), lim_end + 2);
    p = write_tmp(out);
  }
  char err[512] = "";
  hdrac_model_t* m = hdrac_model_load(p, err, sizeof err);
  ck_assert_msg(m != NULL, "%s", err);
  double lo[NMAX], hi[NMAX], eff[NMAX];
  ck_assert_int_eq(hdrac_model_limits(m, lo, hi, eff), 0);
  ck_assert(isinf(lo[0]) && lo[0] < 0 && isinf(hi[0]) && isinf(eff[0]) && eff[0] > 0);
  ck_assert(eff[1] == 186.4);
  hdrac_model_free(m);
  unlink(p);
}
END_TEST

/* ---------------------------------------------------------------- kinematics */
START_TEST(jacobian_matches_finite_differences) {
  const double h = 1e-6;
  for (int trial = 0; trial < 50; ++trial) {
    double q[NMAX], J[6 * NMAX];
    random_q(q);
    hdrac_model_jacobian(model, q, J);
    for (int j = 0; j < n; ++j) {
      double qp[NMAX], qm[NMAX], pp[3], pm[3], Rp[9], Rm[9];
      memcpy(qp, q, sizeof qp);
      memcpy(qm, q, sizeof qm);
      qp[j] += h;
      qm[j] -= h;
      hdrac_model_fk(model, qp, pp, Rp, NULL);
      hdrac_model_fk(model, qm, pm, Rm, NULL);
      for (int r = 0; r < 3; ++r) ck_assert_double_eq_tol(J[r * n + j], (pp[r] - pm[r]) / (2 * h), 1e-8);
      /* omega^ = dR/dq R^T: the skew part of (Rp - Rm)/(2h) * R^T */
      double R[9], W[9] = {0};
      hdrac_model_fk(model, q, NULL, R, NULL);
      for (int a = 0; a < 3; ++a)
        for (int b = 0; b < 3; ++b)
          for (int c = 0; c < 3; ++c) W[a * 3 + b] += (Rp[a * 3 + c] - Rm[a * 3 + c]) / (2 * h) * R[b * 3 + c];
      ck_assert_double_eq_tol(J[3 * n + j], W[2 * 3 + 1], 1e-8);
      ck_assert_double_eq_tol(J[4 * n + j], W[0 * 3 + 2], 1e-8);
      ck_assert_double_eq_tol(J[5 * n + j], W[1 * 3 + 0], 1e-8);
    }
  }
}
END_TEST

START_TEST(wrist_jacobian_matches_finite_differences) {
  const double h = 1e-6;
  for (int trial = 0; trial < 50; ++trial) {
    double q[NMAX], Jw[3 * NMAX];
    const int w = hdrac_model_wrist_frame(model);
    random_q(q);
    hdrac_model_wrist_jacobian(model, q, Jw);
    for (int j = 0; j < n; ++j) {
      double qp[NMAX], qm[NMAX], wp[3], wm[3];
      memcpy(qp, q, sizeof qp);
      memcpy(qm, q, sizeof qm);
      qp[j] += h;
      qm[j] -= h;
      hdrac_model_fk(model, qp, NULL, NULL, wp);
      hdrac_model_fk(model, qm, NULL, NULL, wm);
      for (int r = 0; r < 3; ++r) ck_assert_double_eq_tol(Jw[r * n + j], (wp[r] - wm[r]) / (2 * h), 1e-8);
      if (j >= w)
        for (int r = 0; r < 3; ++r) ck_assert(Jw[r * n + j] == 0.0);
    }
  }
}
END_TEST

START_TEST(table1_step1_matches_computed_js) {
  for (int trial = 0; trial < 200; ++trial) {
    double q[NMAX], Js[36], Jc[36];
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
    double q[NMAX], qd[NMAX], qp[NMAX], qm[NMAX], Jp[6 * NMAX], Jm[6 * NMAX], Wp[3 * NMAX], Wm[3 * NMAX], tool[6],
        wrist[3];
    random_q(q);
    for (int i = 0; i < n; ++i) qd[i] = urand(-2, 2);
    for (int i = 0; i < n; ++i) {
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
      for (int c = 0; c < n; ++c) fd += (Jp[r * n + c] - Jm[r * n + c]) / (2 * h) * qd[c];
      ck_assert_double_eq_tol(tool[r], fd, 1e-7);
    }
    for (int r = 0; r < 3; ++r) {
      double fd = 0;
      for (int c = 0; c < n; ++c) fd += (Wp[r * n + c] - Wm[r * n + c]) / (2 * h) * qd[c];
      ck_assert_double_eq_tol(wrist[r], fd, 1e-7);
    }
  }
}
END_TEST

START_TEST(ik_round_trip) {
  for (int trial = 0; trial < 200; ++trial) {
    double q[NMAX], wc[3], q123[3], wc2[3], M, N;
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
    double q[NMAX], J[36], M, N, S5;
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
    double q[NMAX], wc[3], N;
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

/* ---------------------------------------------------------------- other robots' facts */
static hdrac_model_t* load_tool(const char* tool) {
  char err[512];
  hdrac_model_t* m = hdrac_model_load_tool(urdf_path(), tool, err, sizeof err);
  ck_assert_msg(m != NULL, "load with tool link %s failed: %s", tool, err);
  return m;
}

static void expect_not_a_puma(void) {
  double g[6], q[NMAX] = {0}, Js[36], M, q123[3];
  const double wc[3] = {0.3, 0.1, 0.5};
  ck_assert_int_eq(hdrac_model_puma_geometry(model, g), HDRAC_E_MODEL);
  ck_assert_int_eq(hdrac_model_singularity(model, q, &M, NULL, NULL), HDRAC_E_MODEL);
  ck_assert_int_eq(hdrac_model_jacobian_s_closed_form(model, q, Js), HDRAC_E_MODEL);
  ck_assert_int_eq(hdrac_model_wrist_ik(model, wc, -1, 1, q123), HDRAC_E_MODEL);
}

static void expect_limits(const double* lo, const double* hi, const double* effort) {
  double l[NMAX], u[NMAX], e[NMAX];
  ck_assert_int_eq(hdrac_model_limits(model, l, u, e), HDRAC_OK);
  for (int i = 0; i < n; ++i) {
    ck_assert_double_eq_tol(l[i], lo[i], 1e-12);
    ck_assert_double_eq_tol(u[i], hi[i], 1e-12);
    ck_assert_double_eq_tol(e[i], effort[i], 1e-12);
  }
}

/* UR5 (robot/ur5.urdf), numbers from its joint origins: at q = 0 the arm lies along +x, tool0 at
 * x = 0.425 + 0.39225, y = 0.13585 - 0.1197 + 0.093 + 0.0823, z = 0.089159 - 0.09465, pointing along +y. */
START_TEST(ur5_facts) {
  ck_assert_int_eq(n, 6);
  ck_assert_int_eq(hdrac_model_wrist_frame(model), 5); /* no spherical wrist: the last joint's origin */
  expect_not_a_puma();
  const double tau = 6.28318530718, pi = 3.14159265359;
  const double lo[6] = {-tau, -tau, -pi, -tau, -tau, -tau}, hi[6] = {tau, tau, pi, tau, tau, tau};
  const double eff[6] = {150, 150, 150, 28, 28, 28};
  expect_limits(lo, hi, eff);
  double q[NMAX] = {0}, p[3], R[9], w[3];
  hdrac_model_fk(model, q, p, R, w);
  const double p0[3] = {0.81725, 0.19145, -0.005491}, R0[9] = {-1, 0, 0, 0, 0, 1, 0, 1, 0};
  /* the URDF's pi/2 has 12 digits: 5e-12 rad off */
  for (int i = 0; i < 3; ++i) ck_assert_double_eq_tol(p[i], p0[i], 1e-11);
  for (int i = 0; i < 9; ++i) ck_assert_double_eq_tol(R[i], R0[i], 1e-10);
  ck_assert_double_eq_tol(w[1], 0.10915, 1e-12);
  /* "tool" is tool0; ee_link's x axis is tool0's z axis (the ROS convention) */
  hdrac_model_t* t0 = load_tool("tool0");
  hdrac_model_t* ee = load_tool("ee_link");
  for (int trial = 0; trial < 50; ++trial) {
    double pt[3], Rt[9], pe[3], Re[9];
    random_q(q);
    hdrac_model_fk(model, q, p, R, NULL);
    hdrac_model_fk(t0, q, pt, Rt, NULL);
    hdrac_model_fk(ee, q, pe, Re, NULL);
    for (int i = 0; i < 3; ++i) {
      ck_assert_double_eq_tol(p[i], pt[i], 1e-15);
      ck_assert_double_eq_tol(p[i], pe[i], 1e-15);
      ck_assert_double_eq_tol(Re[i * 3 + 0], Rt[i * 3 + 2], 1e-10);
    }
    /* the axes of joints 2, 3, 4 and 6 are the URDF links' y: the joint frame's z */
    for (int j = 1; j <= 6; ++j) {
      double Rj[9], Rl[9];
      hdrac_model_frame(model, q, j, NULL, Rj);
      hdrac_model_link_frame(model, q, j, NULL, Rl);
      const int col = (j == 1 || j == 5) ? 2 : 1;
      for (int r = 0; r < 3; ++r) ck_assert_double_eq_tol(Rj[r * 3 + 2], Rl[r * 3 + col], 1e-15);
    }
  }
  hdrac_model_free(t0);
  hdrac_model_free(ee);
}
END_TEST

/* The UR5's singularities are not the PUMA's: with its DH lengths a2 = -0.425, a3 = -0.39225, d5 = 0.09465,
 * det J = s3 s5 a2 a3 (c2 a2 + c23 a3 + s234 d5) (elbow stretched at q3 = 0, wrist at q5 = 0, shoulder when
 * the wrist lies over the base axis), independent of q1 and q6. */
START_TEST(ur5_det_j) {
  const double a2 = -0.425, a3 = -0.39225, d5 = 0.09465;
  int regular = 0;
  for (int trial = 0; trial < 500; ++trial) {
    double q[NMAX], J[36];
    random_q(q);
    if (trial % 5 == 1) q[2] = 0;
    if (trial % 5 == 2) q[4] = 0;
    hdrac_model_jacobian(model, q, J);
    const double d = sin(q[2]) * sin(q[4]) * a2 * a3 *
                     (cos(q[1]) * a2 + cos(q[1] + q[2]) * a3 + sin(q[1] + q[2] + q[3]) * d5);
    ck_assert_msg(fabs(det6(J) - d) < 1e-9, "det J %.12g vs closed form %.12g", det6(J), d);
    regular += fabs(d) > 1e-4;
  }
  ck_assert_int_gt(regular, 200); /* the formula was tested away from its zeros too */
  /* where the PUMA is singular (C3 d4 + S3 b4 = 0 with its lengths) the UR5 is not */
  double q[NMAX] = {0.3, -0.7, atan2(-0.4331, 0.0203), 0.4, 0.5, 0.2}, J[36];
  hdrac_model_jacobian(model, q, J);
  ck_assert(fabs(det6(J)) > 1e-3);
}
END_TEST

/* Generalized cross product of the six rows of a 6 x 7 J: cof[k] = (-1)^k det(J without column k), so
 * J cof = 0 (each row of J against the cofactors is a determinant with a repeated row). */
static void null_vector(const double J[42], double cof[7]) {
  for (int k = 0; k < 7; ++k) {
    double A[36];
    for (int r = 0; r < 6; ++r)
      for (int c = 0, cc = 0; c < 7; ++c)
        if (c != k) A[r * 6 + cc++] = J[r * 7 + c];
    cof[k] = ((k % 2) ? -1 : 1) * det6(A);
  }
}

/* Panda (robot/panda.urdf): at q = 0 the flange (panda_link8) is at x = 0.0825 - 0.0825 + 0.088,
 * z = 0.333 + 0.316 + 0.384 - 0.107, pointing down; the tool (panda_hand_tcp) 0.1034 m further. */
START_TEST(panda_facts) {
  ck_assert_int_eq(n, 7);
  ck_assert_int_eq(hdrac_model_wrist_frame(model), 6);
  expect_not_a_puma();
  double q[NMAX] = {0}, Js[36];
  ck_assert_int_eq(hdrac_model_jacobian_s(model, q, Js), HDRAC_E_MODEL);
  const double lo[7] = {-2.8973, -1.7628, -2.8973, -3.0718, -2.8973, -0.0175, -2.8973};
  const double hi[7] = {2.8973, 1.7628, 2.8973, -0.0698, 2.8973, 3.7525, 2.8973};
  const double eff[7] = {87, 87, 87, 87, 12, 12, 12};
  expect_limits(lo, hi, eff);
  hdrac_model_t* flange = load_tool("panda_link8");
  hdrac_model_t* hand = load_tool("panda_hand");
  ck_assert_int_eq(hdrac_model_dof(flange), 7);
  double p[3], R[9], pf[3], Rf[9], ph[3], Rh[9];
  hdrac_model_fk(flange, q, pf, Rf, NULL);
  hdrac_model_fk(model, q, p, R, NULL);
  const double f0[3] = {0.088, 0, 0.926}, t0[3] = {0.088, 0, 0.926 - 0.1034};
  for (int i = 0; i < 3; ++i) {
    ck_assert_double_eq_tol(pf[i], f0[i], 1e-12);
    ck_assert_double_eq_tol(p[i], t0[i], 1e-12);
    ck_assert_double_eq_tol(Rf[i * 3 + 2], i == 2 ? -1 : 0, 1e-12);
  }
  /* the hand turns -45 degrees about the flange axis; the TCP is on that axis */
  for (int trial = 0; trial < 50; ++trial) {
    random_q(q);
    hdrac_model_fk(model, q, p, R, NULL);
    hdrac_model_fk(flange, q, pf, Rf, NULL);
    hdrac_model_fk(hand, q, ph, Rh, NULL);
    const double c = cos(-M_PI / 4), s = sin(-M_PI / 4);
    for (int r = 0; r < 3; ++r) {
      ck_assert_double_eq_tol(p[r] - ph[r], 0.1034 * Rh[r * 3 + 2], 1e-12);
      ck_assert_double_eq_tol(ph[r], pf[r], 1e-12);
      ck_assert_double_eq_tol(Rh[r * 3 + 0], c * Rf[r * 3 + 0] + s * Rf[r * 3 + 1], 1e-12);
      ck_assert_double_eq_tol(R[r * 3 + 2], Rf[r * 3 + 2], 1e-12);
    }
  }
  hdrac_model_free(flange);
  hdrac_model_free(hand);
  /* a finger is beyond the chain of revolute joints */
  char err[512] = "";
  ck_assert(hdrac_model_load_tool(urdf_path(), "panda_leftfinger", err, sizeof err) == NULL);
  ck_assert_msg(strstr(err, "panda_finger_joint1") && strstr(err, "prismatic"), "%s", err);
}
END_TEST

/* Seven joints, six task coordinates: a self-motion. Moving h along J's null vector leaves the tool pose
 * unchanged to O(h^2); at q = 0 joints 1, 3 and 5 are coaxial and J loses rank. */
START_TEST(panda_self_motion) {
  for (int trial = 0; trial < 100; ++trial) {
    double q[NMAX], J[42], v[7], p[3], R[9];
    random_q(q);
    hdrac_model_jacobian(model, q, J);
    null_vector(J, v);
    double norm = 0;
    for (int k = 0; k < 7; ++k) norm += v[k] * v[k];
    norm = sqrt(norm);
    if (norm < 1e-6) continue; /* near a singular configuration */
    for (int r = 0; r < 6; ++r) {
      double Jv = 0;
      for (int c = 0; c < 7; ++c) Jv += J[r * 7 + c] * v[c] / norm;
      ck_assert_double_eq_tol(Jv, 0, 1e-12);
    }
    const double h = 1e-4;
    double qh[NMAX], ph[3], Rh[9];
    for (int k = 0; k < 7; ++k) qh[k] = q[k] + h * v[k] / norm;
    hdrac_model_fk(model, q, p, R, NULL);
    hdrac_model_fk(model, qh, ph, Rh, NULL);
    for (int i = 0; i < 3; ++i) ck_assert_double_eq_tol(ph[i], p[i], 10 * h * h);
    for (int i = 0; i < 9; ++i) ck_assert_double_eq_tol(Rh[i], R[i], 20 * h * h);
    double moved = 0;
    for (int k = 0; k < 7; ++k) moved += fabs(qh[k] - q[k]);
    ck_assert(moved > h);
  }
  double q0[NMAX] = {0}, J[42], v[7];
  hdrac_model_jacobian(model, q0, J);
  double JJt[36];
  for (int a = 0; a < 6; ++a)
    for (int b = 0; b < 6; ++b) {
      JJt[a * 6 + b] = 0;
      for (int c = 0; c < 7; ++c) JJt[a * 6 + b] += J[a * 7 + c] * J[b * 7 + c];
    }
  ck_assert_double_eq_tol(det6(JJt), 0, 1e-15);
  null_vector(J, v);
  for (int k = 0; k < 7; ++k) ck_assert_double_eq_tol(v[k], 0, 1e-15);
}
END_TEST

/* ---------------------------------------------------------------- dynamics */
START_TEST(mass_matrix_spd_and_consistent) {
  for (int trial = 0; trial < 50; ++trial) {
    double q[NMAX], qd[NMAX], qdd[NMAX], M[NMAX * NMAX], t1[NMAX], t0[NMAX];
    random_q(q);
    for (int i = 0; i < n; ++i) {
      qd[i] = urand(-2, 2);
      qdd[i] = urand(-5, 5);
    }
    hdrac_model_mass_matrix(model, q, M);
    for (int r = 0; r < n; ++r)
      for (int c = 0; c < n; ++c) ck_assert(M[r * n + c] == M[c * n + r]);
    /* positive definite: Cholesky succeeds with positive pivots */
    double L[NMAX * NMAX] = {0};
    for (int j = 0; j < n; ++j) {
      double s = M[j * n + j];
      for (int k = 0; k < j; ++k) s -= L[j * n + k] * L[j * n + k];
      ck_assert_msg(s > 1e-6, "pivot %d = %g", j, s);
      L[j * n + j] = sqrt(s);
      for (int i = j + 1; i < n; ++i) {
        double t = M[i * n + j];
        for (int k = 0; k < j; ++k) t -= L[i * n + k] * L[j * n + k];
        L[i * n + j] = t / L[j * n + j];
      }
    }
    const double zero[NMAX] = {0};
    hdrac_model_inverse_dynamics(model, q, qd, qdd, G, t1);
    hdrac_model_inverse_dynamics(model, q, qd, zero, G, t0);
    for (int r = 0; r < n; ++r) {
      double Mq = 0;
      for (int c = 0; c < n; ++c) Mq += M[r * n + c] * qdd[c];
      ck_assert_double_eq_tol(t1[r] - t0[r], Mq, 1e-10);
    }
    double back[NMAX];
    hdrac_model_forward_dynamics(model, q, qd, t1, G, back);
    for (int i = 0; i < n; ++i) ck_assert_double_eq_tol(back[i], qdd[i], 1e-9);
  }
}
END_TEST

START_TEST(gravity_is_gradient_of_potential) {
  const double h = 1e-6, zero[NMAX] = {0};
  for (int trial = 0; trial < 50; ++trial) {
    double q[NMAX], g[NMAX];
    random_q(q);
    hdrac_model_inverse_dynamics(model, q, zero, zero, G, g);
    for (int j = 0; j < n; ++j) {
      double qp[NMAX], qm[NMAX], Vp, Vm;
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
static const double AMP[NMAX] = {5.0, 5.0, 3.0, 0.05, 0.05, 0.01, 0.01};
static double test_torque(double t, int i) { return AMP[i] * sin(3.0 * t + i); }

/* x = (q, qd), 2n entries */
static void deriv(const double* x, double t, double* dx) {
  double tau[NMAX];
  for (int i = 0; i < n; ++i) tau[i] = test_torque(t, i);
  hdrac_model_forward_dynamics(model, x, x + n, tau, G, dx + n);
  memcpy(dx, x + n, (size_t)n * sizeof(double));
}

START_TEST(power_balance) {
  /* E(T) - E(0) = integral of qd^T tau over a 0.3 s RK4 integration under a varying torque; the trapezoid
 * rule for the work has an O(dt^2) = 1e-8 relative error, RK4 O(dt^4) */
  const double q0[NMAX] = {0.3, -0.8, 1.2, 0.4, 0.9, -0.3, 0.2}, qd0[NMAX] = {0.5, -0.4, 0.6, 1.0, -0.8, 0.7, 0.5};
  const int m = 2 * n;
  double x[2 * NMAX];
  memcpy(x, q0, (size_t)n * sizeof(double));
  memcpy(x + n, qd0, (size_t)n * sizeof(double));
  const double dt = 1e-4;
  double T0, V0, T1, V1, work = 0;
  hdrac_model_energy(model, x, x + n, G, &T0, &V0);
  for (int s = 0; s < 3000; ++s) {
    const double t = s * dt;
    double k1[2 * NMAX], k2[2 * NMAX], k3[2 * NMAX], k4[2 * NMAX], y[2 * NMAX];
    deriv(x, t, k1);
    for (int i = 0; i < m; ++i) y[i] = x[i] + 0.5 * dt * k1[i];
    deriv(y, t + 0.5 * dt, k2);
    for (int i = 0; i < m; ++i) y[i] = x[i] + 0.5 * dt * k2[i];
    deriv(y, t + 0.5 * dt, k3);
    for (int i = 0; i < m; ++i) y[i] = x[i] + dt * k3[i];
    deriv(y, t + dt, k4);
    double p0 = 0, p1 = 0;
    for (int i = 0; i < n; ++i) p0 += x[i + n] * test_torque(t, i);
    for (int i = 0; i < m; ++i) x[i] += dt / 6 * (k1[i] + 2 * k2[i] + 2 * k3[i] + k4[i]);
    for (int i = 0; i < n; ++i) p1 += x[i + n] * test_torque(t + dt, i);
    work += 0.5 * dt * (p0 + p1); /* trapezoid: O(dt^2) */
  }
  hdrac_model_energy(model, x, x + n, G, &T1, &V1);
  const double dE = (T1 + V1) - (T0 + V0);
  ck_assert_msg(fabs(work) > 0.1, "the torque did no work (%g J): the test would prove nothing", work);
  ck_assert_msg(fabs(dE - work) < 1e-6 * (1 + fabs(work)), "dE %.9g J vs work %.9g J", dE, work);
}
END_TEST

/* The robot of HDRAC_URDF, by file name: puma560 (the default), ur5, panda. */
static const char* robot_name(void) {
  const char* p = strrchr(urdf_path(), '/');
  p = p ? p + 1 : urdf_path();
  return strncmp(p, "ur5", 3) == 0 ? "ur5" : strncmp(p, "panda", 5) == 0 ? "panda" : "puma560";
}

static TCase* fixture_case(const char* name, int timeout) {
  TCase* t = tcase_create(name);
  tcase_add_checked_fixture(t, setup, teardown);
  if (timeout) tcase_set_timeout(t, timeout);
  return t;
}

/* Suites load, kinematics, singularity, dynamics: each with the checks that hold for any chain, plus the
 * PUMA's closed forms or the other robot's facts. */
int main(void) {
  const char* robot = robot_name();
  const int puma = strcmp(robot, "puma560") == 0, ur5 = strcmp(robot, "ur5") == 0;
  Suite* s1 = hdrac_suite_create("load");
  TCase* t = fixture_case("load", 0);
  if (puma) {
    tcase_add_test(t, figure3_lengths);
    tcase_add_test(t, bad_files);
    tcase_add_test(t, urdf_rules);
  } else {
    tcase_add_test(t, ur5 ? ur5_facts : panda_facts);
  }
  suite_add_tcase(s1, t);

  Suite* s2 = hdrac_suite_create("kinematics");
  t = fixture_case("kinematics", 0);
  tcase_add_test(t, jacobian_matches_finite_differences);
  tcase_add_test(t, wrist_jacobian_matches_finite_differences);
  tcase_add_test(t, jdot_qdot_matches_finite_differences);
  if (puma) {
    tcase_add_test(t, table1_step1_matches_computed_js);
    tcase_add_test(t, ik_round_trip);
    tcase_add_test(t, paper_start_point_branch);
  }
  suite_add_tcase(s2, t);

  Suite* s3 = hdrac_suite_create("singularity");
  t = fixture_case("singularity", 0);
  if (puma) {
    tcase_add_test(t, det_j_is_m_n_s5);
    tcase_add_test(t, n_zero_circle);
    tcase_add_test(t, example3_target_is_arm_straight_up);
  } else {
    tcase_add_test(t, ur5 ? ur5_det_j : panda_self_motion);
  }
  suite_add_tcase(s3, t);

  Suite* s4 = hdrac_suite_create("dynamics");
  t = fixture_case("dynamics", 60);
  tcase_add_test(t, mass_matrix_spd_and_consistent);
  tcase_add_test(t, gravity_is_gradient_of_potential);
  tcase_add_test(t, power_balance);
  suite_add_tcase(s4, t);

  return hdrac_check_main();
}
