// LCM's UDP multicast transport (udpm), receiving side, on the caller's own thread.
//
// LCM's C library reads its udpm socket in a receive thread of its own and hands each message to the
// thread that calls lcm_handle() through a queue and a pipe: two thread wake-ups per message, and on a
// 2-core machine a context switch each. UdpmReceiver reads the same socket format itself, in the thread
// that polls fd(): one wake-up per message, or one per batch where the caller naps between reads. Sending
// stays with LCM (lcm_publish sends from the caller's thread already).
//
// The wire format and the reassembly rule: udpm_wire.hpp. Fragments are reassembled per sender (address and
// port) and message sequence number, as LCM's own receiver does since 2020, so two fragmented messages one
// sender interleaves both complete (LCM's sender never interleaves them: it sends each message's fragments
// in one call). Every partial message given up for another (the slot pool full, or its sender holding its
// share of the pool) is counted.
//
// Everything is allocated at construction: the batch of datagram buffers and the reassembly slots.
// receive() allocates nothing; a datagram that is not LCM's format is counted, never fatal.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "hdrac/runtime/udpm_wire.hpp"

namespace hdrac::common {

// udpm://GROUP:PORT?ttl=N&recv_buf_size=BYTES (LCM's URL; other options are accepted and ignored).
struct UdpmEndpoint {
  uint32_t group = 0;  // host order
  uint16_t port = 7667;
  int ttl = 0;
  int recv_buf_bytes = 0;  // 0: not given
};
// False with a one-line reason when `url` is not a udpm URL this can open.
bool parse_udpm_url(const std::string& url, UdpmEndpoint& out, std::string& err);

// Sizes fd's receive buffer to `bytes` (SO_RCVBUFFORCE where permitted, else SO_RCVBUF, which the kernel
// caps at net.core.rmem_max) and returns what the kernel granted.
int set_receive_buffer(int fd, int bytes);
// The datagrams the kernel dropped on fd for a full receive buffer (SO_MEMINFO); 0 if it cannot tell.
int64_t socket_drops(int fd);

// One complete message. The pointers stay valid until the sink returns.
struct LcmMessage {
  const char* channel = nullptr;  // NUL-terminated
  int channel_len = 0;
  const uint8_t* data = nullptr;
  int size = 0;
  int64_t recv_utime = 0;  // the kernel's receive time of its last datagram (SO_TIMESTAMP), wall clock, us
};
using LcmSink = void (*)(void* user, const LcmMessage& m);

class UdpmReceiver {
 public:
  struct Counters {
    int64_t datagrams = 0;       // read from the socket
    int64_t messages = 0;        // complete messages handed to the sink
    int64_t malformed = 0;       // datagrams that are not LCM's format (bad magic, no channel, inconsistent)
    int64_t oversize = 0;        // messages larger than max_message_bytes (not delivered), counted when a
                                 // second fragment shows the message exists (a lone one is malformed)
    int64_t fragments_lost = 0;  // partly received messages abandoned (their slot taken for another message,
                                 // or fragment 0 malformed)
    int64_t fragments_dropped = 0;  // the fragments those messages held
    int64_t duplicates = 0;         // fragments of an open message received again (ignored)
    int64_t evicted = 0;  // slots taken from an open message for another: the pool full (its least recently
                          // used), or the sender holding kUdpmSlotsPerSender (that sender's least recently used)
  };

  // Joins the group and binds its port (SO_REUSEADDR: LCM's own processes share it). The receive buffer:
  // the URL's recv_buf_size, else `default_recv_buf_bytes` (forced past net.core.rmem_max where permitted).
  // Throws std::runtime_error with a one-line reason. With open_socket false no socket is opened: feed()
  // only (tests).
  UdpmReceiver(const UdpmEndpoint& ep, int max_message_bytes, int batch, int default_recv_buf_bytes,
               bool open_socket = true);
  ~UdpmReceiver();
  UdpmReceiver(const UdpmReceiver&) = delete;
  UdpmReceiver& operator=(const UdpmReceiver&) = delete;

  int fd() const { return fd_; }
  uint16_t port() const { return port_; }
  int recv_buf_bytes() const { return recv_buf_bytes_; }  // what the kernel granted (SO_RCVBUF)

  // Reads the datagrams waiting, at most `max_datagrams` (in batches of the constructor's `batch`), without
  // blocking, and hands every message they complete to `sink`. Returns the datagrams read (0: none waiting).
  int receive(int max_datagrams, LcmSink sink, void* user);
  // One datagram from sender (address, port), host order; returns the messages it completed (0 or 1).
  int feed(const uint8_t* d, int n, uint32_t sender_addr, uint16_t sender_port, int64_t recv_utime, LcmSink sink,
           void* user);

  const Counters& counters() const { return c_; }
  // Datagrams the kernel dropped on this socket so far, its buffer full (one getsockopt, SO_MEMINFO; the
  // SO_RXQ_OVFL count would come only with the next datagram queued after a drop). Any thread may call it.
  int64_t kernel_drops() const;

 private:
  struct Slot {
    uint64_t sender = 0;
    uint32_t seq = 0;
    bool busy = false;
    uint32_t size = 0, received_bytes = 0;
    uint16_t fragments = 0, got = 0;
    int64_t last_use = 0;
    char channel[64] = {};
    int channel_len = -1;  // -1: fragment 0 not seen yet
    bool too_large = false;        // larger than max_message: tracked, never reassembled
    bool oversize_counted = false;
    uint16_t first_fragment = 0;   // of a too-large message: the number it was first seen with
    std::vector<uint8_t> data;
    std::vector<uint8_t> seen;  // a bit per fragment number
  };
  int fd_ = -1;
  uint16_t port_ = 0;
  int recv_buf_bytes_ = 0;
  int max_message_ = 0, batch_ = 0;
  std::vector<uint8_t> buffers_;  // batch_ datagrams of kMaxDatagram
  std::vector<uint8_t> control_;  // batch_ control buffers
  std::vector<char> headers_;     // mmsghdr[batch_], iovec[batch_], sockaddr_in[batch_] (opaque here)
  std::vector<Slot> slots_;  // kUdpmSlots
  Slot& take_slot(uint64_t sender);
  int64_t use_ = 0;
  Counters c_;
};

}  // namespace hdrac::common
