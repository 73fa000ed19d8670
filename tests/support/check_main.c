#include "check_main.h"

#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "rt_bound.h"

enum { kMaxSuites = 64 };
static const char kBoundMark[] = "[timing bound] ";
static struct {
  const char* name;
  Suite* suite;
} g_suites[kMaxSuites];
static int g_count;

Suite* hdrac_suite_create(const char* name) {
  if (g_count == kMaxSuites) {
    fprintf(stderr, "hdrac_suite_create: more than %d suites\n", kMaxSuites);
    exit(EXIT_FAILURE);
  }
  Suite* s = suite_create(name);
  g_suites[g_count].name = name;
  g_suites[g_count].suite = s;
  ++g_count;
  return s;
}

void hdrac_bound_failed(const char* file, int line, double bound_ms, double value_ms, int64_t t0_ns, int64_t t1_ns,
                        const char* fmt, ...) {
  char what[512];
  va_list ap;
  va_start(ap, fmt);
  vsnprintf(what, sizeof what, fmt, ap);
  va_end(ap);
  hdrac_print_rt_bound(stdout, what, bound_ms, value_ms, t0_ns, t1_ns);
  _ck_assert_failed(file, line, "Failed", "%s%s", kBoundMark, what);
}

/* How many of the runner's failures are timing bounds (their message carries the mark). */
static int bound_failures(SRunner* sr, int failed) {
  TestResult** tr = srunner_failures(sr);
  int n = 0;
  for (int i = 0; i < failed; ++i)
    if (tr_rtype(tr[i]) == CK_FAILURE && strncmp(tr_msg(tr[i]), kBoundMark, sizeof kBoundMark - 1) == 0) ++n;
  free(tr);
  return n;
}

static void list_suites(FILE* f) {
  for (int i = 0; i < g_count; ++i) fprintf(f, "%s%s", i ? ", " : "", g_suites[i].name);
}

static const char* env_or(const char* name, const char* fallback) {
  const char* v = getenv(name);
  return v ? v : fallback;
}

int hdrac_check_main(void) {
  if (g_count == 0) {
    fprintf(stderr, "FAIL: no suite was made with hdrac_suite_create: nothing to run\n");
    return EXIT_FAILURE;
  }
  SRunner* sr = srunner_create(g_suites[0].suite);
  for (int i = 1; i < g_count; ++i) srunner_add_suite(sr, g_suites[i].suite);
  const char* want_suite = getenv("CK_RUN_SUITE");
  const char* want_case = getenv("CK_RUN_CASE");
  int suite_found = want_suite == NULL, case_found = want_case == NULL;
  for (int i = 0; i < g_count; ++i) {
    if (want_suite && strcmp(g_suites[i].name, want_suite) != 0) continue;
    suite_found = 1;
    if (want_case && suite_tcase(g_suites[i].suite, want_case)) case_found = 1;
  }
  if (!suite_found || !case_found) {
    if (!suite_found)
      fprintf(stderr, "FAIL: CK_RUN_SUITE=%s names no suite of this program (suites: ", want_suite);
    else
      fprintf(stderr, "FAIL: CK_RUN_CASE=%s names no test case of %s%s (suites: ", want_case,
              want_suite ? "suite " : "any suite", want_suite ? want_suite : "");
    list_suites(stderr);
    fprintf(stderr, ")\n");
    srunner_free(sr);
    return EXIT_FAILURE;
  }
  srunner_run_all(sr, CK_NORMAL);
  const int ran = srunner_ntests_run(sr), failed = srunner_ntests_failed(sr);
  if (failed) hdrac_print_rt_checks(stdout, failed, bound_failures(sr, failed));
  srunner_free(sr);
  if (ran == 0) {
    fprintf(stderr, "FAIL: no test ran (CK_RUN_SUITE=%s CK_RUN_CASE=%s CK_INCLUDE_TAGS=%s CK_EXCLUDE_TAGS=%s)\n",
            env_or("CK_RUN_SUITE", "(unset)"), env_or("CK_RUN_CASE", "(unset)"), env_or("CK_INCLUDE_TAGS", "(unset)"),
            env_or("CK_EXCLUDE_TAGS", "(unset)"));
    return EXIT_FAILURE;
  }
  return failed == 0 ? EXIT_SUCCESS : EXIT_FAILURE;
}
