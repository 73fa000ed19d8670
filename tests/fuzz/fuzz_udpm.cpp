// UdpmReceiver: LCM's udpm datagrams (LC02 whole messages, LC03 fragments) from several senders, through
// the same feed() that receive() calls for every datagram read from the socket.
//
// Input: one byte choosing the receiver's largest message, then records (fuzz_input.hpp), one datagram
// each; the tag picks the sender: one of 4 addresses (bits 4-5) and 4 ports (bits 0-1), 16 senders for the
// receiver's 4 reassembly slots (udpm_wire.hpp: keyed by sender and sequence number, 2 per sender).
// Properties: every message handed to the sink has a NUL-terminated channel of 1 to 63 printable ASCII
// characters without spaces and a size within the limit, and each of its bytes can be read; the counters
// add up (one datagram each, at most one of message, malformed, oversize or duplicate per datagram, a message
// per sink call; a message given up held at least one fragment, and only an eviction or a malformed
// fragment 0 gives one up).
#include <cstring>

#include "fuzz_input.hpp"
#include "hdrac/runtime/udpm_receiver.hpp"

namespace {

struct Tally {
  int max_message = 0;
  int64_t messages = 0;
  uint64_t sum = 0;
};

void sink(void* user, const hdrac::common::LcmMessage& m) {
  auto* t = static_cast<Tally*>(user);
  FUZZ_CHECK(m.channel != nullptr);
  FUZZ_CHECK(m.channel_len >= 1 && m.channel_len <= 63);
  FUZZ_CHECK(std::strlen(m.channel) == size_t(m.channel_len));
  for (int i = 0; i < m.channel_len; ++i) FUZZ_CHECK(m.channel[i] >= 0x21 && m.channel[i] <= 0x7e);
  FUZZ_CHECK(m.size >= 0 && m.size <= t->max_message);
  FUZZ_CHECK(m.size == 0 || m.data != nullptr);
  for (int i = 0; i < m.size; ++i) t->sum += m.data[i];  // AddressSanitizer checks every byte handed out
  ++t->messages;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const int kMaxMessage[4] = {65536, 1024, 96, 262144};  // 65536: the daemons' Bus
  hdrac::fuzz::Records in(data, size);
  uint8_t cfg = 0;
  in.byte(cfg);
  Tally t;
  t.max_message = kMaxMessage[cfg & 3];
  hdrac::common::UdpmReceiver rx(hdrac::common::UdpmEndpoint{}, t.max_message, 1, 0, false);
  uint8_t tag;
  const uint8_t* d;
  int n;
  int64_t fed = 0, completed = 0;
  while (in.next(tag, d, n)) {
    const uint32_t addr = 0x7f000001u + ((tag >> 4) & 3);
    const uint16_t port = uint16_t(40000 + (tag & 3));
    const int r = rx.feed(d, n, addr, port, 1000 + fed, sink, &t);
    FUZZ_CHECK(r == 0 || r == 1);
    completed += r;
    ++fed;
  }
  const auto& c = rx.counters();
  FUZZ_CHECK(c.datagrams == fed);
  FUZZ_CHECK(c.messages == t.messages && completed == t.messages);
  FUZZ_CHECK(c.messages + c.malformed + c.oversize + c.duplicates <= c.datagrams);
  FUZZ_CHECK(c.fragments_lost >= 0 && c.fragments_lost <= c.datagrams);
  FUZZ_CHECK(c.fragments_dropped >= c.fragments_lost && c.fragments_dropped <= c.datagrams);
  FUZZ_CHECK(c.evicted >= 0 && c.evicted <= c.datagrams && c.fragments_lost <= c.evicted + c.malformed);
  return 0;
}
