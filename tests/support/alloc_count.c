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
#if defined(__SANITIZE_ADDRESS__)
/* Under AddressSanitizer (HDRAC_SANITIZE) malloc is ASan's and cannot be replaced (a program defining it
 * dies in ASan's start-up): count in ASan's allocation hook instead, which sees every allocation of the
 * process as the wrappers do (malloc, calloc, realloc, the aligned ones, operator new). */
int __sanitizer_install_malloc_and_free_hooks(void (*)(const volatile void*, size_t), void (*)(const volatile void*));
static void on_malloc(const volatile void* p, size_t n) {
  (void)p;
  (void)n;
  count();
}
static void on_free(const volatile void* p) { (void)p; }
__attribute__((constructor)) static void install_hooks(void) {
  __sanitizer_install_malloc_and_free_hooks(on_malloc, on_free);
}
#else
#include "alloc_wrappers.h"
#endif
