// The LCM edge of a daemon: one Transport (transport.hpp: udpm, hdrac's own sockets, by default; lcm, stock
// LCM), channel names with the --channel-prefix applied, receive queues that the handlers only copy into,
// and publishing from a preallocated encode buffer.
//
// Threading: everything runs on the daemon's one loop thread. Messages are taken from the transport only
// inside handle_until()/handle_pending(), on that thread, so the queues need no lock. Sending happens in
// publish(), on that thread too.
//
// Receiving:
//   MessageQueue cmd_q(32, 1024);              // 32 messages of at most 1024 bytes, allocated here once
//   bus.subscribe(channels::kCommand, cmd_q);   // listens on prefix + "HDRAC_COMMAND" (<hdrac/channels.hpp>)
//   ...
//   if (bus.handle_until(deadline_ns) > 0) {    // handlers copied raw bytes into cmd_q
//     Received rx;
//     while (cmd_q.pop(rx)) { decode (joint_codec.hpp) and validate rx; }
//   }
// A handler never decodes, allocates or prints: it copies the packet into the next free entry of the
// queue, or counts it as dropped (queue full, or larger than an entry). Decoding and validation happen in
// the loop, where bad packets are counted, never fatal.
//
// Publishing: bus.publish(channel, msg) encodes into a buffer allocated at construction (no allocation for
// fixed-size messages; strings are encoded from the caller's std::string) and sends it.
#pragma once

#include <cstdint>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "hdrac/runtime/transport.hpp"
#include "hdrac/runtime/udpm_receiver.hpp"

namespace hdrac::common {

// LCM's default multicast URL with ttl=0: traffic never leaves the host.
constexpr const char* kDefaultLcmUrl = "udpm://239.255.76.67:7667?ttl=0";

struct BusError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// One received packet, as the queue holds it. `data` stays valid until the next handle_until() /
// handle_pending() call on the bus (the entry may then be reused).
struct Received {
  const uint8_t* data = nullptr;
  int size = 0;
  int64_t recv_mono_ns = 0;  // CLOCK_MONOTONIC when the handler ran
  int64_t recv_utime = 0;    // LCM's receive timestamp (wall clock, us)
};

// A bounded FIFO of raw packets, allocated once. Counters are totals since construction.
class MessageQueue {
 public:
  MessageQueue(int depth = 32, int max_bytes = 2048);

  // Oldest unread packet; false when empty.
  bool pop(Received& out);
  int pending() const { return count_; }
  void clear() { head_ = count_ = 0; }

  int64_t received() const { return received_; }          // packets stored by the handler
  int64_t dropped_full() const { return dropped_full_; }  // arrived while the queue was full
  int64_t dropped_oversize() const { return dropped_oversize_; }  // larger than max_bytes
  int depth() const { return depth_; }
  int max_bytes() const { return max_bytes_; }

  // Called by the LCM handler (public for tests that feed a queue without a bus).
  void push(const void* data, int size, int64_t recv_utime);

 private:
  int depth_, max_bytes_;
  std::vector<uint8_t> storage_;  // depth_ * max_bytes_
  std::vector<int> sizes_;
  std::vector<int64_t> mono_, utime_;
  int head_ = 0, count_ = 0;
  int64_t received_ = 0, dropped_full_ = 0, dropped_oversize_ = 0;
};

class Bus {
 public:
  // Opens the transport on `url` (empty: kDefaultLcmUrl). Throws BusError with a one-line reason on failure
  // (a bad URL, or no multicast route: `ip route add 224.0.0.0/4 dev lo`, or run under tests/netns-run).
  Bus(const std::string& url, const std::string& channel_prefix, TransportKind transport = kDefaultTransport,
      int max_message_bytes = 65536);
  // A bus over a transport opened by the caller (memory_transport.hpp, for tests); url() is "memory".
  Bus(std::unique_ptr<Transport> transport, const std::string& channel_prefix, int max_message_bytes = 65536);
  ~Bus();
  Bus(const Bus&) = delete;
  Bus& operator=(const Bus&) = delete;

  const std::string& url() const { return url_; }
  TransportKind transport() const { return transport_->kind(); }
  const std::string& prefix() const { return prefix_; }
  // The full channel name for `name` (prefix + name). Call at setup; keep the string.
  std::string channel(const std::string& name) const { return prefix_ + name; }

  // Copies every packet on prefix + name into `q` (which must outlive the bus). The name is matched
  // literally. The first subscription opens the receive socket (joins the group, binds the port); its
  // kernel buffer (the URL's recv_buf_size, else 8 MiB) holds what arrives between handle_until() calls, and
  // what overflows it is counted (socket_drops()). To keep every loss visible in q's counters too, serve with
  // handle_until(deadline, q.depth() - q.pending()) and drain q after each call.
  void subscribe(const std::string& name, MessageQueue& q);

  // Serves packets until at least one was dispatched, the monotonic deadline passed, or a stop was
  // requested (shutdown.hpp); dispatches at most `max_batch` already-waiting packets. Returns the number
  // dispatched (0: deadline or stop). Never blocks past the deadline; a deadline in the past polls once.
  int handle_until(int64_t deadline_mono_ns, int max_batch = 256);
  // Dispatches waiting packets without blocking.
  int handle_pending(int max_batch = 256) { return handle_until(0, max_batch); }

  // Encodes `msg` (an lcm-gen C++ type) into the bus's buffer and publishes it on the full channel name.
  // Returns false (and counts it) on an encode or send failure; never throws.
  template <class T>
  bool publish(const std::string& full_channel, const T& msg) {
    const int n = msg.getEncodedSize();
    if (n <= 0 || n > int(tx_.size()) || msg.encode(tx_.data(), 0, n) != n) {
      ++publish_errors_;
      return false;
    }
    return publish_raw(full_channel, tx_.data(), n);
  }
  bool publish_raw(const std::string& full_channel, const void* data, int size);

  // reported in HDRAC_STATUS and HDRAC_PLANT_STATUS
  int64_t publish_errors() const { return publish_errors_ + transport_->publish_errors(); }
  // Receiving: datagrams the kernel dropped (socket buffer full), and datagrams that were not LCM's format
  // (udpm only: stock LCM reports neither).
  int64_t socket_drops() const { return transport_->kernel_drops(); }  // a system call
  int64_t malformed() const { return transport_->receive_counters().malformed; }

  // Multicast loopback hands every packet to every member of the group on this host, the sender included,
  // and the receive socket wakes its reader for each packet on the group, whatever its channel: the
  // controller read and discarded its own command, status and timing every tick, and the plant the
  // controller's status and timing. This attaches a socket filter to this bus's receive socket that drops in the kernel (1) the
  // packets whose source is this bus's own send socket (its UDP port, bound when the bus was opened, and one
  // of this host's addresses) and (2) the unfragmented LCM messages on channels that no subscription of this
  // bus names (fragmented ones, larger than about 64 kB, all pass, as does anything that is not LCM's short
  // format): receive_filter.hpp. Call after the last subscribe. False, with nothing changed, with the lcm
  // transport (LCM's own sockets), when nothing is subscribed, or when the kernel refuses the filter. Setup
  // only: it allocates.
  bool filter_received();

 private:
  struct Subscription {
    std::string channel;
    MessageQueue* queue;
  };
  static void deliver(void* user, const LcmMessage& m);

  std::string url_, prefix_;
  std::unique_ptr<Transport> transport_;
  std::vector<Subscription> subs_;
  int64_t delivered_ = 0;
  std::vector<uint8_t> tx_;
  int64_t publish_errors_ = 0;
};

}  // namespace hdrac::common
