// One Check suite of the given tests (one test case of the suite's name, 120 s each), recorded for
// hdrac_check_main, for the suites that ctest runs one at a time (CK_RUN_SUITE).
#pragma once

#include <initializer_list>

#include <check.h>

#include "check_main.h"

inline Suite* make_suite(const char* name, std::initializer_list<const TTest*> tests) {
  Suite* s = hdrac_suite_create(name);
  TCase* tc = tcase_create(name);
  tcase_set_timeout(tc, 120);
  for (const TTest* t : tests) _tcase_add_test(tc, t, 0, 0, 0, 1);
  suite_add_tcase(s, tc);
  return s;
}
