/* stall_probe: records the machine's own stalls while a real-time test runs, for tests/rt-evidence.
 *
 *   stall_probe --out FILE [--priority P] [--period-us N] [--threshold-us N] [--max-seconds S]
 *
 * One thread per CPU this process may use, each pinned to its CPU at SCHED_FIFO P (80 by default: the
 * daemons' priority) with memory locked, wakes on an absolute 1 ms CLOCK_MONOTONIC grid
 * (clock_nanosleep TIMER_ABSTIME) and records every wake-up later than the threshold: the deadline it
 * missed and by how much. A thread at the daemons' priority that wakes late shows a time in which that
 * CPU could not run them either (hypervisor steal, the kernel, or other real-time work).
 *
 * Prints "ready ..." on stdout once every thread runs; on SIGTERM or SIGINT (or when its parent dies, or
 * after --max-seconds) it writes FILE and exits 0. FILE holds one "probe key=value..." line and one
 * "stall cpu=C start=S ms=L" line per late wake-up (S: CLOCK_MONOTONIC seconds of the missed deadline,
 * L: the lateness in ms). Without permission for SCHED_FIFO it runs at the default policy and says so
 * (policy=other). */
#define _GNU_SOURCE
#include <errno.h>
#include <pthread.h>
#include <sched.h>
#include <signal.h>
#include <stdatomic.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mman.h>
#include <sys/prctl.h>
#include <time.h>
#include <unistd.h>

enum { kMaxCpus = 256, kMaxStalls = 20000 };

typedef struct {
  int64_t start_ns, late_ns;
} Stall;

typedef struct {
  int cpu;
  int fifo;  // 1 when the thread runs at SCHED_FIFO
  pthread_t thread;
  int64_t wakeups, max_late_ns, overflow;
  int n;
  Stall* stalls;  // kMaxStalls, allocated before the loop
} Probe;

static atomic_int g_stop;
static int64_t g_period_ns = 1000000, g_threshold_ns = 1000000;
static int g_priority = 80;

static int64_t mono_ns(void) {
  struct timespec t;
  clock_gettime(CLOCK_MONOTONIC, &t);
  return (int64_t)t.tv_sec * 1000000000 + t.tv_nsec;
}

static void* run(void* arg) {
  Probe* p = arg;
  int64_t next = mono_ns() + g_period_ns;
  while (!atomic_load_explicit(&g_stop, memory_order_relaxed)) {
    struct timespec ts = {(time_t)(next / 1000000000), (long)(next % 1000000000)};
    while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, NULL) == EINTR) {
    }
    const int64_t now = mono_ns(), late = now - next;
    ++p->wakeups;
    if (late > p->max_late_ns) p->max_late_ns = late;
    if (late > g_threshold_ns) {
      if (p->n < kMaxStalls) {
        p->stalls[p->n].start_ns = next;
        p->stalls[p->n].late_ns = late;
        ++p->n;
      } else {
        ++p->overflow;
      }
    }
    next += g_period_ns;
    if (next <= now) next += ((now - next) / g_period_ns + 1) * g_period_ns;  // skip the missed slots
  }
  return NULL;
}

static int start(Probe* p) {
  pthread_attr_t a;
  pthread_attr_init(&a);
  cpu_set_t one;
  CPU_ZERO(&one);
  CPU_SET(p->cpu, &one);
  pthread_attr_setaffinity_np(&a, sizeof one, &one);
  pthread_attr_setinheritsched(&a, PTHREAD_EXPLICIT_SCHED);
  pthread_attr_setschedpolicy(&a, SCHED_FIFO);
  struct sched_param sp = {.sched_priority = g_priority};
  pthread_attr_setschedparam(&a, &sp);
  p->fifo = 1;
  int rc = pthread_create(&p->thread, &a, run, p);
  if (rc == EPERM) {  // no permission for SCHED_FIFO: the default policy, said so in the file
    pthread_attr_setinheritsched(&a, PTHREAD_INHERIT_SCHED);
    p->fifo = 0;
    rc = pthread_create(&p->thread, &a, run, p);
  }
  pthread_attr_destroy(&a);
  return rc;
}

static const char* arg(int argc, char** argv, const char* name, const char* fallback) {
  for (int i = 1; i + 1 < argc; ++i)
    if (strcmp(argv[i], name) == 0) return argv[i + 1];
  return fallback;
}

int main(int argc, char** argv) {
  const char* out = arg(argc, argv, "--out", NULL);
  if (!out) {
    fprintf(stderr, "usage: stall_probe --out FILE [--priority P] [--period-us N] [--threshold-us N] [--max-seconds S]\n");
    return 2;
  }
  g_priority = atoi(arg(argc, argv, "--priority", "80"));
  g_period_ns = atoll(arg(argc, argv, "--period-us", "1000")) * 1000;
  g_threshold_ns = atoll(arg(argc, argv, "--threshold-us", "1000")) * 1000;
  const int max_seconds = atoi(arg(argc, argv, "--max-seconds", "3600"));
  if (g_period_ns <= 0 || g_threshold_ns <= 0 || max_seconds <= 0) {
    fprintf(stderr, "stall_probe: --period-us, --threshold-us and --max-seconds must be positive\n");
    return 2;
  }

  // The probe must never outlive its test: SIGTERM when the parent dies, and a hard time limit.
  const pid_t parent = getppid();
  prctl(PR_SET_PDEATHSIG, SIGTERM);
  if (getppid() != parent) return 0;
  sigset_t sigs;
  sigemptyset(&sigs);
  sigaddset(&sigs, SIGTERM);
  sigaddset(&sigs, SIGINT);
  sigaddset(&sigs, SIGALRM);
  pthread_sigmask(SIG_BLOCK, &sigs, NULL);  // inherited by the threads; main waits for them below
  alarm((unsigned)max_seconds);
  const int locked = mlockall(MCL_CURRENT | MCL_FUTURE) == 0;

  cpu_set_t allowed;
  CPU_ZERO(&allowed);
  sched_getaffinity(0, sizeof allowed, &allowed);
  static Probe probes[kMaxCpus];
  int n = 0;
  for (int c = 0; c < kMaxCpus && c < CPU_SETSIZE; ++c) {
    if (!CPU_ISSET(c, &allowed)) continue;
    probes[n].cpu = c;
    probes[n].stalls = calloc(kMaxStalls, sizeof(Stall));
    if (!probes[n].stalls) {
      fprintf(stderr, "stall_probe: out of memory\n");
      return 1;
    }
    ++n;
  }
  const int64_t t_start = mono_ns();
  int fifo = 1;
  for (int i = 0; i < n; ++i) {
    const int rc = start(&probes[i]);
    if (rc != 0) {
      fprintf(stderr, "stall_probe: cannot start a thread on cpu %d: %s\n", probes[i].cpu, strerror(rc));
      return 1;
    }
    fifo &= probes[i].fifo;
  }
  printf("ready policy=%s priority=%d cpus=%d\n", fifo ? "fifo" : "other", fifo ? g_priority : 0, n);
  fflush(stdout);

  int sig = 0;
  sigwait(&sigs, &sig);
  atomic_store(&g_stop, 1);
  for (int i = 0; i < n; ++i) pthread_join(probes[i].thread, NULL);
  const int64_t t_end = mono_ns();

  char tmp[4096];
  snprintf(tmp, sizeof tmp, "%s.tmp", out);
  FILE* f = fopen(tmp, "w");
  if (!f) {
    fprintf(stderr, "stall_probe: cannot write %s: %s\n", tmp, strerror(errno));
    return 1;
  }
  int64_t wakeups = 0, max_late = 0, overflow = 0;
  for (int i = 0; i < n; ++i) {
    wakeups += probes[i].wakeups;
    overflow += probes[i].overflow;
    if (probes[i].max_late_ns > max_late) max_late = probes[i].max_late_ns;
  }
  fprintf(f,
          "probe policy=%s priority=%d period_us=%lld threshold_us=%lld cpus=%d mlock=%d start=%.6f end=%.6f "
          "wakeups=%lld max_late_ms=%.3f overflow=%lld ended_by=%s\n",
          fifo ? "fifo" : "other", fifo ? g_priority : 0, (long long)(g_period_ns / 1000),
          (long long)(g_threshold_ns / 1000), n, locked, t_start * 1e-9, t_end * 1e-9, (long long)wakeups,
          max_late * 1e-6, (long long)overflow, sig == SIGALRM ? "time_limit" : "signal");
  for (int i = 0; i < n; ++i)
    for (int k = 0; k < probes[i].n; ++k)
      fprintf(f, "stall cpu=%d start=%.6f ms=%.3f\n", probes[i].cpu, probes[i].stalls[k].start_ns * 1e-9,
              probes[i].stalls[k].late_ns * 1e-6);
  if (fclose(f) != 0 || rename(tmp, out) != 0) {
    fprintf(stderr, "stall_probe: cannot write %s: %s\n", out, strerror(errno));
    return 1;
  }
  return 0;
}
