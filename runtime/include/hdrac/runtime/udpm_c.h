/* C API over UdpmReceiver's parser and reassembler (udpm_receiver.hpp, feed() only: no socket), for other
 * languages: tools/hdrac_tools/busrecv.py loads it (libhdrac_udpm_c.so) with ctypes, so the tools that
 * listen on the bus reassemble LCM's fragments by the daemons' and hdrac-logger's rule, and take the wire
 * format's constants from here. And over UdpmSender (udpm_sender.hpp), the daemons' sender, which
 * tests/tools/test_udpm_sender.py holds to LCM's Python module and lcm-logger. */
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

/* The daemons' sender on a udpm URL (its own socket); NULL with a one-line reason in err (err_len bytes,
 * NUL-terminated) when the URL is not one or the socket cannot be opened. */
typedef struct hdrac_udpm_sender hdrac_udpm_sender_t;
HDRAC_UDPM_API hdrac_udpm_sender_t* hdrac_udpm_sender_new(const char* url, char* err, int32_t err_len);
HDRAC_UDPM_API void hdrac_udpm_sender_free(hdrac_udpm_sender_t* s);
/* The source port of its datagrams. */
HDRAC_UDPM_API int32_t hdrac_udpm_sender_port(const hdrac_udpm_sender_t* s);
/* One message (UdpmSender::publish): 1 when sent, 0 when it cannot be framed or a send failed. */
HDRAC_UDPM_API int32_t hdrac_udpm_publish(hdrac_udpm_sender_t* s, const char* channel, const uint8_t* data, int32_t n);
/* The next sequence number, taken, and datagram `number` of message `seq` (UdpmSender::send_datagram: a
 * caller that orders the datagrams itself); 1 when sent. */
HDRAC_UDPM_API uint32_t hdrac_udpm_take_seq(hdrac_udpm_sender_t* s);
HDRAC_UDPM_API int32_t hdrac_udpm_send_datagram(hdrac_udpm_sender_t* s, uint32_t seq, const char* channel,
                                                const uint8_t* data, int32_t n, int32_t number);
/* The datagrams a message takes (udpm_datagram_count): 1 whole, more in fragments, 0 when it cannot be sent. */
HDRAC_UDPM_API int32_t hdrac_udpm_datagram_count(int32_t channel_len, int32_t size);

#ifdef __cplusplus
}
#endif

#endif
