#include "hdrac/runtime/udpm_c.h"

#include <new>

#include "hdrac/runtime/udpm_receiver.hpp"
#include "hdrac/runtime/udpm_wire.hpp"

using hdrac::common::LcmMessage;
using hdrac::common::UdpmEndpoint;
using hdrac::common::UdpmReceiver;

struct hdrac_udpm {
  explicit hdrac_udpm(int max_message) : rx(UdpmEndpoint(), max_message, 1, 0, false) {}
  UdpmReceiver rx;
  bool have = false;
  LcmMessage last;
};

namespace {
void keep(void* user, const LcmMessage& m) {
  auto* r = static_cast<hdrac_udpm*>(user);
  r->last = m;
  r->have = true;
}
}  // namespace

extern "C" {

void hdrac_udpm_wire(hdrac_udpm_wire_t* out) {
  using namespace hdrac::common;
  if (!out) return;
  *out = hdrac_udpm_wire_t{int32_t(sizeof(hdrac_udpm_wire_t)), int32_t(sizeof(hdrac_udpm_counters_t)),
                           kUdpmMagicShort, kUdpmMagicFragment, kUdpmMagicAt, kUdpmSeqAt, kUdpmShortHeader,
                           kUdpmSizeAt, kUdpmOffsetAt, kUdpmNumberAt, kUdpmCountAt, kUdpmFragmentHeader,
                           kUdpmMaxChannel, kUdpmMaxDatagram, kUdpmSlots, kUdpmSlotsPerSender};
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

int32_t hdrac_udpm_feed(hdrac_udpm_t* r, const uint8_t* d, int32_t n, uint32_t sender_addr, uint16_t sender_port) {
  if (!r) return 0;
  r->have = false;
  if (!d) n = 0;
  static const uint8_t kNone = 0;
  return r->rx.feed(d ? d : &kNone, n < 0 ? 0 : n, sender_addr, sender_port, 0, keep, r);
}

int32_t hdrac_udpm_message(const hdrac_udpm_t* r, const char** channel, const uint8_t** data, int32_t* size) {
  if (!r || !r->have) return -1;
  if (channel) *channel = r->last.channel;
  if (data) *data = r->last.data;
  if (size) *size = r->last.size;
  return r->last.channel_len;
}

void hdrac_udpm_counters(const hdrac_udpm_t* r, hdrac_udpm_counters_t* out) {
  if (!r || !out) return;
  const UdpmReceiver::Counters& c = r->rx.counters();
  *out = hdrac_udpm_counters_t{c.datagrams,      c.messages,          c.malformed,  c.oversize,
                               c.fragments_lost, c.fragments_dropped, c.duplicates, c.evicted};
}

}  // extern "C"
