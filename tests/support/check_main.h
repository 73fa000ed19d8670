/* The one way a Check test program runs its suites. Suites are made with hdrac_suite_create (which records
 * them) instead of suite_create; main ends with `return hdrac_check_main();`. It runs every recorded suite
 * through one SRunner, with Check's own selection by CK_RUN_SUITE / CK_RUN_CASE / CK_INCLUDE_TAGS, and
 * exits 0 only when at least one test ran and none failed: a CK_RUN_SUITE or CK_RUN_CASE that names nothing,
 * or any selection that runs no test, is a failure that says so. */
#ifndef HDRAC_TESTS_CHECK_MAIN_H
#define HDRAC_TESTS_CHECK_MAIN_H

#include <check.h>

#ifdef __cplusplus
extern "C" {
#endif

/* suite_create(name), recorded for hdrac_check_main; `name` must outlive the run (a literal). */
Suite* hdrac_suite_create(const char* name);

/* Runs the recorded suites; returns main's exit status (EXIT_SUCCESS or EXIT_FAILURE). */
int hdrac_check_main(void);

#ifdef __cplusplus
}
#endif

#endif
