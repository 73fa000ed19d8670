// The seam between a daemon and the wire: publish a message on a channel, receive messages, count what went
// wrong. Bus (bus.hpp) owns one; hdrac-logger uses one to receive.
//
//   udpm  hdrac's own: UdpmSender (its own send socket, LCM 1.5's datagrams) and UdpmReceiver, both on the
//         caller's thread, no LCM library call. Its packets are told apart by its send socket's source port
//         (filter_received), known from construction on.
//   lcm   stock LCM: lcm_publish, and lcm_subscribe / lcm_handle (LCM's receive thread hands each message over
//         through its pipe). The reference the udpm transport is held to; it counts neither kernel drops nor
//         malformed datagrams (LCM does not report them) and has no filter_received.
//
// Both speak the same wire format (udpm_wire.hpp) on the same URL, so any mix of the two interoperates.
//   memory  in-process, for tests (memory_transport.hpp): not on the command line, not on a URL.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "hdrac/runtime/udpm_receiver.hpp"

namespace hdrac::common {

enum class TransportKind { Udpm, Lcm, Memory };
inline constexpr TransportKind kDefaultTransport = TransportKind::Udpm;
const char* to_string(TransportKind);
// "udpm" or "lcm" (what a command line may name); false otherwise.
bool parse_transport(const std::string& name, TransportKind& out);

class Transport {
 public:
  virtual ~Transport() = default;
  virtual TransportKind kind() const = 0;

  // Sends one message from the caller's thread. False on failure (counted in publish_errors()).
  virtual bool publish(const std::string& channel, const void* data, int size) = 0;
  int64_t publish_errors() const { return publish_errors_; }

  // Receiving starts with the first listen(): messages on `channel` (matched literally; empty: every
  // channel) are handed to receive()'s sink. A transport may hand over messages on channels no listen()
  // named (the udpm receiver reads the whole group): the sink checks. Throws std::runtime_error.
  virtual void listen(const std::string& channel) = 0;
  // Readable when messages may be waiting; -1 before the first listen().
  virtual int fd() const = 0;
  // Hands what is waiting to `sink` without blocking, at most about max_datagrams datagrams (lcm: messages).
  // Returns how many were read (0: nothing waiting).
  virtual int receive(int max_datagrams, LcmSink sink, void* user) = 0;

  // Receive counters (udpm: UdpmReceiver's; lcm: only messages, the rest 0).
  virtual UdpmReceiver::Counters receive_counters() const = 0;
  virtual int64_t kernel_drops() const = 0;  // a system call
  virtual int recv_buf_bytes() const = 0;    // what the kernel granted the receive socket; 0: unknown

  // Drops in the kernel, on the receive socket, this transport's own packets and short messages on channels
  // not in `channels` (Bus::filter_received). False, with nothing changed, where it cannot.
  virtual bool filter_received(const std::vector<std::string>& channels) = 0;

 protected:
  int64_t publish_errors_ = 0;
};

// Opens `kind` on `url` (a udpm:// URL). The udpm receive side (opened by the first listen): messages of at
// most max_message_bytes, read `recv_batch` datagrams a system call, a socket buffer of the URL's
// recv_buf_size, else default_recv_buf_bytes, and at least min_recv_buf_bytes (lcm: LCM's own receive socket,
// found among the process's descriptors, gets the same buffer, and its drops are counted the same way).
// Throws std::runtime_error with a one-line reason (also for Memory, which opens on a MemoryBus).
std::unique_ptr<Transport> open_transport(TransportKind kind, const std::string& url, int max_message_bytes,
                                          int recv_batch, int default_recv_buf_bytes, int min_recv_buf_bytes = 0);

}  // namespace hdrac::common
