/* The counting allocator: see alloc_count.h; the entry points are alloc_wrappers.h. */
#include <stddef.h>

#include "alloc_count.h"

static __thread int counting __attribute__((tls_model("initial-exec")));
static volatile long count_total;

void hdrac_alloc_counting(int on) { counting = on; }
long hdrac_alloc_count(void) { return __atomic_load_n(&count_total, __ATOMIC_RELAXED); }

static void count(void) {
  if (counting) __atomic_add_fetch(&count_total, 1, __ATOMIC_RELAXED);
}
#include "alloc_wrappers.h"
