#include "rt_bound.h"

void hdrac_print_rt_bound(FILE* f, const char* what, double bound_ms, double value_ms, int64_t t0_ns, int64_t t1_ns) {
  fputs("rt-bound {\"check\": \"", f);
  for (const char* p = what; *p; ++p) {
    if (*p == '"' || *p == '\\') fputc('\\', f);
    if ((unsigned char)*p >= 0x20) fputc(*p, f);
  }
  fprintf(f, "\", \"bound_ms\": %.3f, \"value_ms\": %.3f, \"window\": [%.6f, %.6f]}\n", bound_ms, value_ms,
          (double)t0_ns * 1e-9, (double)t1_ns * 1e-9);
  fflush(f);
}

void hdrac_print_rt_checks(FILE* f, int failed, int bounds) {
  fprintf(f, "rt-checks {\"failed\": %d, \"bounds\": %d}\n", failed, bounds);
  fflush(f);
}
