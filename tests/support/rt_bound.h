/* The machine-readable lines of a failed timing bound, for tests/rt-evidence (tests/support/rtevidence.py):
 *   rt-bound {"check": WHAT, "bound_ms": B, "value_ms": V, "window": [T0, T1]}   (T0, T1: CLOCK_MONOTONIC s)
 *   rt-checks {"failed": N, "bounds": K}                                          (the run's summary) */
#ifndef HDRAC_TESTS_RT_BOUND_H
#define HDRAC_TESTS_RT_BOUND_H

#include <stdint.h>
#include <stdio.h>

#ifdef __cplusplus
extern "C" {
#endif

void hdrac_print_rt_bound(FILE* f, const char* what, double bound_ms, double value_ms, int64_t t0_ns, int64_t t1_ns);
void hdrac_print_rt_checks(FILE* f, int failed, int bounds);

#ifdef __cplusplus
}
#endif

#endif
