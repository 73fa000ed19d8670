// Real-time setup of a daemon process: SCHED_FIFO and locked memory when permitted.
#pragma once

namespace hdrac::common {

struct RealtimeResult {
  bool fifo = false;    // SCHED_FIFO granted
  bool locked = false;  // mlockall(MCL_CURRENT | MCL_FUTURE) succeeded
};

// Asks for SCHED_FIFO at `priority` (1..99) for the calling thread and locks all memory, then pre-faults
// `stack_bytes` of stack so the loop takes no page faults. Whatever is refused is reported on stderr in
// one line per refusal, prefixed with `program` ("hdrac-plant: warning: SCHED_FIFO not permitted
// (Operation not permitted); running with the default scheduler"), and the daemon runs on. Call once,
// after loading the configuration and before constructing the Bus, so the loop thread, which reads the
// socket itself (UdpmReceiver), does so at SCHED_FIFO from the first packet, and the Bus's buffers are locked
// with the rest. LCM starts no receive thread in a daemon: nothing subscribes through it (once, when LCM's
// receive thread read the socket, it ran at the default policy, starved, and packets arrived stale:
// docs/reliability.md).
RealtimeResult setup_realtime(const char* program, int priority = 80, unsigned stack_bytes = 256 * 1024);

}  // namespace hdrac::common
