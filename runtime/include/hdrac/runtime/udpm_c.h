/* C API over UdpmReceiver's parser and reassembler (udpm_receiver.hpp, feed() only: no socket), for other
 * languages: tools/hdrac_tools/busrecv.py loads it (libhdrac_udpm_c.so) with ctypes, so the tools that
 * listen on the bus reassemble LCM's fragments by the daemons' and hdrac-logger's rule, and take the wire
 * format's constants from here. */
#ifndef HDRAC_RUNTIME_UDPM_C_H
#define HDRAC_RUNTIME_UDPM_C_H

#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#define HDRAC_UDPM_API __attribute__((visibility("default")))

typedef struct hdrac_udpm hdrac_udpm_t;

/* The wire format and the reassembly rule (udpm_wire.hpp). The *_bytes fields are the sizes of the three
 * structs, for a caller to check its own declarations against. */
typedef struct {
  int32_t wire_bytes, counters_bytes, message_bytes;
  uint32_t magic_short, magic_fragment;
  int32_t magic_at, seq_at, short_header;
  int32_t size_at, offset_at, number_at, count_at, fragment_header;
  int32_t max_channel, max_datagram, slots, slots_per_sender;
} hdrac_udpm_wire_t;

/* UdpmReceiver::Counters, field for field. */
typedef struct {
  int64_t datagrams, messages, malformed, oversize, fragments_lost, fragments_dropped, duplicates, evicted;
} hdrac_udpm_counters_t;

HDRAC_UDPM_API void hdrac_udpm_wire(hdrac_udpm_wire_t* out);

/* A reassembler for messages of at most max_message_bytes (its slots allocated here); NULL when that
 * allocation fails or max_message_bytes < 1. */
HDRAC_UDPM_API hdrac_udpm_t* hdrac_udpm_new(int32_t max_message_bytes);
HDRAC_UDPM_API void hdrac_udpm_free(hdrac_udpm_t* r);

/* The message a datagram completed. channel (NUL-terminated, channel_len bytes) and data (size bytes) stay
 * valid until the next feed; for a whole message ("LC02") they point into the datagram itself, at the
 * offsets channel_at and data_at, which are -1 for a message reassembled from fragments. */
typedef struct {
  const char* channel;
  const uint8_t* data;
  int32_t channel_len, size, channel_at, data_at;
} hdrac_udpm_message_t;

/* One datagram of n bytes from sender (address << 16 | port, host order): 1 when it completed a message,
 * then written to *out (when not NULL), 0 otherwise (a fragment of an open message, or counted as
 * malformed, oversize or a duplicate). */
HDRAC_UDPM_API int32_t hdrac_udpm_feed(hdrac_udpm_t* r, const uint8_t* d, int32_t n, int64_t sender,
                                       hdrac_udpm_message_t* out);

HDRAC_UDPM_API void hdrac_udpm_counters(const hdrac_udpm_t* r, hdrac_udpm_counters_t* out);

#ifdef __cplusplus
}
#endif

#endif
