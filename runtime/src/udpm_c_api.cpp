#include "hdrac/runtime/udpm_c.h"

#include <cstdint>
#include <cstring>
#include <new>
#include <stdexcept>
#include <string>

#include "hdrac/runtime/udpm_receiver.hpp"
#include "hdrac/runtime/udpm_sender.hpp"
#include "hdrac/runtime/udpm_wire.hpp"

using hdrac::common::LcmMessage;
using hdrac::common::UdpmEndpoint;
using hdrac::common::UdpmReceiver;
using hdrac::common::UdpmSender;

struct hdrac_udpm_sender {
  explicit hdrac_udpm_sender(const UdpmEndpoint& ep) : tx(ep) {}
  UdpmSender tx;
};

struct hdrac_udpm {
  explicit hdrac_udpm(int max_message) : rx(UdpmEndpoint(), max_message, 1, 0, false) {}
  UdpmReceiver rx;
  const uint8_t* datagram = nullptr;
  int datagram_len = 0;
  hdrac_udpm_message_t* out = nullptr;
};

namespace {
void keep(void* user, const LcmMessage& m) {
  auto* r = static_cast<hdrac_udpm*>(user);
  if (!r->out) return;
  const auto at = [r](const void* p) {
    const uintptr_t q = reinterpret_cast<uintptr_t>(p), d = reinterpret_cast<uintptr_t>(r->datagram);
    return q >= d && q - d < uintptr_t(r->datagram_len) ? int32_t(q - d) : int32_t(-1);
  };
  const int32_t channel_at = at(m.channel);
  *r->out = hdrac_udpm_message_t{m.channel, m.data, m.channel_len, m.size, channel_at,
                                 channel_at < 0 ? -1 : int32_t(m.data - r->datagram)};
}
}  // namespace

extern "C" {

void hdrac_udpm_wire(hdrac_udpm_wire_t* out) {
  using namespace hdrac::common;
  if (!out) return;
  *out = hdrac_udpm_wire_t{int32_t(sizeof(hdrac_udpm_wire_t)), int32_t(sizeof(hdrac_udpm_counters_t)),
                           int32_t(sizeof(hdrac_udpm_message_t)), kUdpmMagicShort, kUdpmMagicFragment, kUdpmMagicAt,
                           kUdpmSeqAt, kUdpmShortHeader, kUdpmSizeAt, kUdpmOffsetAt, kUdpmNumberAt, kUdpmCountAt,
                           kUdpmFragmentHeader, kUdpmMaxChannel, kUdpmMaxDatagram, kUdpmSlots, kUdpmSlotsPerSender};
}

hdrac_udpm_t* hdrac_udpm_new(int32_t max_message_bytes) {
  if (max_message_bytes < 1) return nullptr;
  try {
    return new hdrac_udpm(max_message_bytes);
  } catch (const std::bad_alloc&) {
    return nullptr;
  }
}

void hdrac_udpm_free(hdrac_udpm_t* r) { delete r; }

int32_t hdrac_udpm_feed(hdrac_udpm_t* r, const uint8_t* d, int32_t n, int64_t sender, hdrac_udpm_message_t* out) {
  if (!r) return 0;
  static const uint8_t kNone = 0;
  r->datagram = d ? d : &kNone;
  r->datagram_len = d && n > 0 ? n : 0;
  r->out = out;
  return r->rx.feed(r->datagram, r->datagram_len, uint32_t(uint64_t(sender) >> 16), uint16_t(sender & 0xffff), 0,
                    keep, r);
}

void hdrac_udpm_counters(const hdrac_udpm_t* r, hdrac_udpm_counters_t* out) {
  if (!r || !out) return;
  const UdpmReceiver::Counters& c = r->rx.counters();
  *out = hdrac_udpm_counters_t{c.datagrams,      c.messages,          c.malformed,  c.oversize,
                               c.fragments_lost, c.fragments_dropped, c.duplicates, c.evicted};
}

hdrac_udpm_sender_t* hdrac_udpm_sender_new(const char* url, char* err, int32_t err_len) {
  std::string why;
  UdpmEndpoint ep;
  try {
    if (url && hdrac::common::parse_udpm_url(url, ep, why)) return new hdrac_udpm_sender(ep);
    if (!url) why = "no URL";
  } catch (const std::exception& e) {
    why = e.what();
  }
  if (err && err_len > 0) {
    std::strncpy(err, why.c_str(), size_t(err_len) - 1);
    err[err_len - 1] = 0;
  }
  return nullptr;
}

void hdrac_udpm_sender_free(hdrac_udpm_sender_t* s) { delete s; }

int32_t hdrac_udpm_sender_port(const hdrac_udpm_sender_t* s) { return s ? s->tx.port() : 0; }

int32_t hdrac_udpm_publish(hdrac_udpm_sender_t* s, const char* channel, const uint8_t* data, int32_t n) {
  if (!s || !channel || (n > 0 && !data)) return 0;
  return s->tx.publish(channel, data, n) ? 1 : 0;
}

uint32_t hdrac_udpm_take_seq(hdrac_udpm_sender_t* s) { return s ? s->tx.take_seq() : 0; }

int32_t hdrac_udpm_send_datagram(hdrac_udpm_sender_t* s, uint32_t seq, const char* channel, const uint8_t* data,
                                 int32_t n, int32_t number) {
  if (!s || !channel || (n > 0 && !data)) return 0;
  return s->tx.send_datagram(seq, channel, data, n, number) ? 1 : 0;
}

int32_t hdrac_udpm_datagram_count(int32_t channel_len, int32_t size) {
  return hdrac::common::udpm_datagram_count(channel_len, size);
}

}  // extern "C"
