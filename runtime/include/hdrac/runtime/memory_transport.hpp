// An in-process Transport (transport.hpp) for tests of whole nodes: every transport opened on one MemoryBus
// hears every message any of them publishes, in publish order, itself included (as multicast loopback
// hands a sender its own packets), until its filter_received drops its own and other channels' messages.
// Nothing crosses the process and nothing depends on timing: what a node receives is exactly what was
// published before its receive().
//
// Each transport's inbox (`depth` messages of at most max_message_bytes) is allocated by its first listen();
// publish() and receive() allocate nothing. A message that finds an inbox full is counted there
// (kernel_drops(), as a full socket buffer), a larger one as oversize. fd() is an eventfd, readable while the
// inbox holds a message, so Bus::handle_until waits on it as on a socket. Publishers may be on other threads.
#pragma once

#include <cstdint>
#include <memory>
#include <mutex>
#include <vector>

#include "hdrac/runtime/transport.hpp"

namespace hdrac::common {

class MemoryTransport;

class MemoryBus {
 public:
  MemoryBus() = default;
  MemoryBus(const MemoryBus&) = delete;
  MemoryBus& operator=(const MemoryBus&) = delete;

 private:
  friend class MemoryTransport;
  std::mutex mu_;                          // guards members_
  std::vector<MemoryTransport*> members_;  // every open transport, in opening order
};

// A transport on `bus` (which must outlive it).
std::unique_ptr<Transport> open_memory_transport(MemoryBus& bus, int max_message_bytes = 65536, int depth = 64);

}  // namespace hdrac::common
