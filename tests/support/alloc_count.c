/* The counting allocator: see alloc_count.h. Memory is glibc's, so glibc's free releases it. */
#include <stddef.h>

#include "alloc_count.h"

extern void* __libc_malloc(size_t);
extern void* __libc_calloc(size_t, size_t);
extern void* __libc_realloc(void*, size_t);
extern void* __libc_memalign(size_t, size_t);

static __thread int counting __attribute__((tls_model("initial-exec")));
static volatile long count_total;

void hdrac_alloc_counting(int on) { counting = on; }
long hdrac_alloc_count(void) { return __atomic_load_n(&count_total, __ATOMIC_RELAXED); }

static void count(void) {
  if (counting) __atomic_add_fetch(&count_total, 1, __ATOMIC_RELAXED);
}
void* malloc(size_t n) {
  count();
  return __libc_malloc(n);
}
void* calloc(size_t n, size_t s) {
  count();
  return __libc_calloc(n, s);
}
void* realloc(void* p, size_t n) {
  count();
  return __libc_realloc(p, n);
}
void* aligned_alloc(size_t a, size_t n) {
  count();
  return __libc_memalign(a, n);
}
void* memalign(size_t a, size_t n) {
  count();
  return __libc_memalign(a, n);
}
int posix_memalign(void** p, size_t a, size_t n) {
  count();
  *p = __libc_memalign(a, n);
  return *p ? 0 : 12; /* ENOMEM */
}
