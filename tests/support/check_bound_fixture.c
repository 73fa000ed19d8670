/* A Check program for rt_evidence.rules (test_rtevidence.py): suite "bound" fails a timing bound
 * (hdrac_ck_assert_bound), suite "plain" fails an ordinary assertion, suite "pass" passes. */
#include <stdlib.h>
#include <time.h>

#include "check_main.h"

static int64_t mono_ns(void) {
  struct timespec t;
  clock_gettime(CLOCK_MONOTONIC, &t);
  return (int64_t)t.tv_sec * 1000000000 + t.tv_nsec;
}

START_TEST(late) {
  const int64_t t0 = mono_ns();
  hdrac_ck_assert_bound(0, 14.0, 25.5, t0 - 25500000, t0, "the \"fault\" came %.1f ms late", 25.5);
}
END_TEST

START_TEST(wrong) { ck_assert_int_eq(1, 2); }
END_TEST

START_TEST(fine) { ck_assert_int_eq(1, 1); }
END_TEST

static void suite(const char* name, const TTest* t) {
  Suite* s = hdrac_suite_create(name);
  TCase* tc = tcase_create(name);
  tcase_add_test(tc, t);
  suite_add_tcase(s, tc);
}

int main(void) {
  suite("bound", late);
  suite("plain", wrong);
  suite("pass", fine);
  return hdrac_check_main();
}
