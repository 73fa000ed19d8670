/* A counting allocator for the no-allocation checks (the controller core's Check suite, hdrac-bench): linked
 * into a test program, it replaces malloc, calloc, realloc and the aligned allocators of the whole process
 * (libstdc++'s operator new, Eigen, KDL, LCM, glib pass through it). Each thread has its own switch; an
 * allocation made by a thread whose switch is on is counted. Never link it into a daemon. (The daemons are
 * measured from outside by bench/alloc_shim.c, an LD_PRELOAD shim.) Under AddressSanitizer it counts in ASan's
 * allocation hook instead of replacing malloc (alloc_count.c). */
#pragma once
#ifdef __cplusplus
extern "C" {
#endif

void hdrac_alloc_counting(int on); /* the calling thread's switch */
long hdrac_alloc_count(void);      /* allocations counted since start, all threads */

#ifdef __cplusplus
}
#endif
