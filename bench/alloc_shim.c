/* libhdrac_alloc_shim.so: an LD_PRELOAD counting allocator for the daemons (hdrac-bench starts them with it).
 * Counts every malloc/calloc/realloc/aligned allocation (operator new included), split into the process's
 * main thread (the daemons' one loop thread) and all other threads. On SIGUSR1 it appends one line
 * "main=N other=M\n" to the file named by $HDRAC_ALLOC_SHIM_OUT, so the bench takes snapshots around a
 * steady-state window without touching the daemon's code. Memory is glibc's; glibc's free releases it. */
#define _GNU_SOURCE
#include <execinfo.h>
#include <fcntl.h>
#include <signal.h>
#include <stddef.h>
#include <stdlib.h>
#include <string.h>
#include <sys/syscall.h>
#include <unistd.h>

static volatile long count_main, count_other;
static pid_t main_tid;
/* 0 unknown, 1 main thread, 2 another thread (initial-exec TLS: no allocation on first access). */
static __thread int thread_kind __attribute__((tls_model("initial-exec")));
static int out_fd = -1;
/* $HDRAC_ALLOC_SHIM_TRACE=FILE: after the first snapshot, the main thread's allocations (the first 64) are
 * written to FILE as backtraces (backtrace_symbols_fd allocates nothing), to say where they come from. */
static int trace_fd = -1;
static volatile int snapshots_taken;
static volatile long traces_left = 64;
static __thread int in_trace __attribute__((tls_model("initial-exec")));

static void trace(void) {
  if (trace_fd < 0 || !snapshots_taken || in_trace || traces_left <= 0) return;
  in_trace = 1;
  --traces_left;
  void* frames[24];
  const int n = backtrace(frames, 24);
  ssize_t w = write(trace_fd, "--- allocation\n", 15);
  (void)w;
  backtrace_symbols_fd(frames, n, trace_fd);
  in_trace = 0;
}

static void count(void) {
  if (thread_kind == 0) thread_kind = (main_tid == 0 || (pid_t)syscall(SYS_gettid) == main_tid) ? 1 : 2;
  if (thread_kind == 1) {
    __atomic_add_fetch(&count_main, 1, __ATOMIC_RELAXED);
    trace();
  }
  else
    __atomic_add_fetch(&count_other, 1, __ATOMIC_RELAXED);
}

static char* put_long(char* p, long v) {
  char tmp[24];
  int n = 0;
  if (v < 0) {
    *p++ = '-';
    v = -v;
  }
  do {
    tmp[n++] = (char)('0' + v % 10);
    v /= 10;
  } while (v);
  while (n) *p++ = tmp[--n];
  return p;
}

static void on_usr1(int sig) {
  (void)sig;
  if (out_fd < 0) return;
  char buf[80];
  char* p = buf;
  memcpy(p, "main=", 5);
  p = put_long(p + 5, __atomic_load_n(&count_main, __ATOMIC_RELAXED));
  memcpy(p, " other=", 7);
  p = put_long(p + 7, __atomic_load_n(&count_other, __ATOMIC_RELAXED));
  *p++ = '\n';
  ssize_t w = write(out_fd, buf, (size_t)(p - buf));
  (void)w;
  snapshots_taken = 1;
}

__attribute__((constructor)) static void shim_init(void) {
  main_tid = getpid();
  const char* path = getenv("HDRAC_ALLOC_SHIM_OUT");
  if (path && *path) out_fd = open(path, O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
  const char* tpath = getenv("HDRAC_ALLOC_SHIM_TRACE");
  if (tpath && *tpath) {
    void* f[2];
    in_trace = 1;
    backtrace(f, 2); /* loads libgcc_s now, not inside a counted allocation */
    in_trace = 0;
    trace_fd = open(tpath, O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  }
  struct sigaction sa;
  memset(&sa, 0, sizeof sa);
  sa.sa_handler = on_usr1;
  sa.sa_flags = SA_RESTART;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGUSR1, &sa, NULL);
}

#include "alloc_wrappers.h"
