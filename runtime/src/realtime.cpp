#include "hdrac/runtime/realtime.hpp"

#include <sched.h>
#include <sys/mman.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>

namespace hdrac::common {
namespace {
// Touches `bytes` of stack so the pages are resident (and, after mlockall, locked) before the loop.
__attribute__((noinline)) void prefault_stack(unsigned bytes) {
  volatile unsigned char buf[64 * 1024];
  const unsigned n = std::min<unsigned>(bytes, sizeof buf);
  for (unsigned i = 0; i < n; i += 4096) buf[i] = 0;
  if (bytes > sizeof buf) prefault_stack(bytes - unsigned(sizeof buf));
}
}  // namespace

RealtimeResult setup_realtime(const char* program, int priority, unsigned stack_bytes) {
  RealtimeResult r;
  sched_param sp = {};
  sp.sched_priority = std::clamp(priority, sched_get_priority_min(SCHED_FIFO), sched_get_priority_max(SCHED_FIFO));
  if (sched_setscheduler(0, SCHED_FIFO, &sp) == 0) {
    r.fifo = true;
  } else {
    std::fprintf(stderr, "%s: warning: SCHED_FIFO not permitted (%s); running with the default scheduler\n",
                 program, std::strerror(errno));
  }
  if (mlockall(MCL_CURRENT | MCL_FUTURE) == 0) {
    r.locked = true;
  } else {
    std::fprintf(stderr, "%s: warning: mlockall not permitted (%s); memory may page\n", program,
                 std::strerror(errno));
  }
  prefault_stack(stack_bytes);
  return r;
}

}  // namespace hdrac::common
