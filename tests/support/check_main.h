/* The one way a Check test program runs its suites. Suites are made with hdrac_suite_create (which records
 * them) instead of suite_create; main ends with `return hdrac_check_main();`. It runs every recorded suite
 * through one SRunner, with Check's own selection by CK_RUN_SUITE / CK_RUN_CASE / CK_INCLUDE_TAGS, and
 * exits 0 only when at least one test ran and none failed: a CK_RUN_SUITE or CK_RUN_CASE that names nothing,
 * or any selection that runs no test, is a failure that says so. */
#ifndef HDRAC_TESTS_CHECK_MAIN_H
#define HDRAC_TESTS_CHECK_MAIN_H

#include <check.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* suite_create(name), recorded for hdrac_check_main; `name` must outlive the run (a literal). */
Suite* hdrac_suite_create(const char* name);

/* Runs the recorded suites; returns main's exit status (EXIT_SUCCESS or EXIT_FAILURE). When tests failed, it
 * prints the rt-checks summary: how many failed, and how many of those were timing bounds. */
int hdrac_check_main(void);

/* A timing check inside a test: when `cond` is false, prints the rt-bound line (the bound and the value in
 * ms, the CLOCK_MONOTONIC window in ns; tests/support/rt_bound.h) and fails the test with the message, marked
 * as a bound. tests/rt-evidence holds it to the bound plus the machine's stalls in the window; any other fails. */
#define hdrac_ck_assert_bound(cond, bound_ms, value_ms, t0_ns, t1_ns, ...) \
  ((cond) ? (void)0 : hdrac_bound_failed(__FILE__, __LINE__, (bound_ms), (value_ms), (t0_ns), (t1_ns), __VA_ARGS__))
void hdrac_bound_failed(const char* file, int line, double bound_ms, double value_ms, int64_t t0_ns, int64_t t1_ns,
                        const char* fmt, ...) CK_ATTRIBUTE_NORETURN CK_ATTRIBUTE_FORMAT(printf, 7, 8);

#ifdef __cplusplus
}
#endif

#endif
