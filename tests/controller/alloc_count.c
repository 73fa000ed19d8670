/* A counting allocator for the no-allocation test: malloc, calloc, realloc and the aligned allocators of the
 * whole process (libstdc++'s operator new, Eigen's aligned_malloc, the model library) come through here and
 * are counted while alloc_count_enabled is set. Memory is glibc's, so glibc's free releases it. */
#include <stddef.h>

extern void* __libc_malloc(size_t);
extern void* __libc_calloc(size_t, size_t);
extern void* __libc_realloc(void*, size_t);
extern void* __libc_memalign(size_t, size_t);

volatile int alloc_count_enabled = 0;
volatile long alloc_count = 0;

static void count(void) {
  if (alloc_count_enabled) ++alloc_count;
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
