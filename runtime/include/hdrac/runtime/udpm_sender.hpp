// LCM's UDP multicast transport (udpm), sending side: datagram for datagram what LCM 1.5's lcm_publish sends
// (udpm_wire.hpp: the header layout, when a message is fragmented and how, the sequence numbers), from a
// socket of its own whose source port is known from construction on, so that a receiver can tell this
// sender's packets from everyone else's (Bus::filter_received).
//
// The socket: IPv4 UDP, bound to an ephemeral port on INADDR_ANY, multicast TTL from the URL, multicast
// loopback on (LCM's processes on this host hear it), blocking sends, as LCM's. Unlike LCM's it does not join
// the group: nothing is received on it.
//
// publish() sends from the caller's thread with one sendmsg per datagram (header, channel and payload as
// three iovecs: no copy), allocates nothing, and is not thread-safe: one thread publishes on one sender.
#pragma once

#include <sys/uio.h>

#include <cstdint>
#include <string>

#include "hdrac/runtime/udpm_receiver.hpp"
#include "hdrac/runtime/udpm_wire.hpp"

namespace hdrac::common {

// How a message is cut (LCM 1.5's rule, udpm_wire.hpp): 1 for a whole message ("LC02"), else the number of
// fragments ("LC03"); 0 when it cannot be sent (no channel, a channel longer than kUdpmMaxChannel, a
// negative size, more than kUdpmMaxFragments fragments).
int udpm_datagram_count(int channel_len, int size);

// Datagram `number` (0-based, below udpm_datagram_count) of message `seq`: writes its header into `header`
// (kUdpmFragmentHeader bytes at most) and points parts[0..n) at header, channel and payload; returns n, the
// number of parts (0 when the message cannot be sent or `number` is out of range).
int udpm_datagram(uint32_t seq, const char* channel, int channel_len, const uint8_t* data, int size, int number,
                  uint8_t* header, iovec parts[3]);

class UdpmSender {
 public:
  // Throws std::runtime_error with a one-line reason (no multicast route: ip route add 224.0.0.0/4 dev lo,
  // or tests/netns-run).
  explicit UdpmSender(const UdpmEndpoint& ep);
  ~UdpmSender();
  UdpmSender(const UdpmSender&) = delete;
  UdpmSender& operator=(const UdpmSender&) = delete;

  int fd() const { return fd_; }
  uint16_t port() const { return port_; }  // the source port of every datagram, host order

  // One message on `channel`, whole or in fragments, under the next sequence number. False when it cannot
  // be framed (udpm_datagram_count: then no sequence number is taken, as in LCM; an empty channel, which LCM
  // would send and every receiver drop, is refused here) or a send fails (the number is taken, as in LCM).
  bool publish(const std::string& channel, const void* data, int size);

  // The next sequence number, taken (for a caller that sends a message's datagrams itself).
  uint32_t take_seq() { return seq_++; }
  // Datagram `number` of message `seq`; false when it cannot be framed or the send fails.
  bool send_datagram(uint32_t seq, const std::string& channel, const void* data, int size, int number);

  int64_t messages() const { return messages_; }    // published whole
  int64_t datagrams() const { return datagrams_; }  // sent
  int64_t errors() const { return errors_; }        // messages not framed or not sent whole

 private:
  bool send(const iovec* parts, int n);
  int fd_ = -1;
  uint16_t port_ = 0;
  uint32_t group_ = 0;
  uint16_t group_port_ = 0;
  uint32_t seq_ = 0;
  int64_t messages_ = 0, datagrams_ = 0, errors_ = 0;
};

}  // namespace hdrac::common
