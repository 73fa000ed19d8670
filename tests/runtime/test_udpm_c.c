/* The udpm receiver's C API (libhdrac_udpm_c, what busrecv.py loads), from C: the wire constants are
 * LCM's, a whole message points into its datagram and a reassembled one does not, one sender's two
 * interleaved messages both complete, bad arguments are refused, the counters add up. */
#include "check_main.h"
#include <stdint.h>
#include <string.h>

#include "hdrac/runtime/udpm_c.h"

static int put32(uint8_t* p, uint32_t v) {
  p[0] = (uint8_t)(v >> 24), p[1] = (uint8_t)(v >> 16), p[2] = (uint8_t)(v >> 8), p[3] = (uint8_t)v;
  return 4;
}
static int put16(uint8_t* p, uint16_t v) {
  p[0] = (uint8_t)(v >> 8), p[1] = (uint8_t)v;
  return 2;
}
/* fragment k of n of a message of `size` bytes, `part` bytes each, the channel in fragment 0 */
static int fragment(uint8_t* d, uint32_t seq, const char* ch, const uint8_t* body, uint32_t size, uint32_t part,
                    uint16_t k, uint16_t n) {
  int at = put32(d, 0x4c433033u);
  at += put32(d + at, seq);
  at += put32(d + at, size);
  at += put32(d + at, k * part);
  at += put16(d + at, k);
  at += put16(d + at, n);
  if (k == 0) {
    memcpy(d + at, ch, strlen(ch) + 1);
    at += (int)strlen(ch) + 1;
  }
  const uint32_t len = (k + 1) * part <= size ? part : size - k * part;
  memcpy(d + at, body + k * part, len);
  return at + (int)len;
}

START_TEST(t_wire) {
  hdrac_udpm_wire_t w;
  hdrac_udpm_wire(&w);
  ck_assert_int_eq(w.wire_bytes, (int)sizeof w);
  ck_assert_int_eq(w.counters_bytes, (int)sizeof(hdrac_udpm_counters_t));
  ck_assert_int_eq(w.message_bytes, (int)sizeof(hdrac_udpm_message_t));
  ck_assert_uint_eq(w.magic_short, 0x4c433032u); /* "LC02" */
  ck_assert_uint_eq(w.magic_fragment, 0x4c433033u);
  ck_assert(w.magic_at == 0 && w.seq_at == 4 && w.short_header == 8);
  ck_assert(w.size_at == 8 && w.offset_at == 12 && w.number_at == 16 && w.count_at == 18 && w.fragment_header == 20);
  ck_assert(w.max_channel == 63 && w.max_datagram == 65536 && w.slots == 4 && w.slots_per_sender == 2);
  hdrac_udpm_wire(NULL);
}
END_TEST

START_TEST(t_feed) {
  ck_assert_ptr_null(hdrac_udpm_new(0));
  hdrac_udpm_t* r = hdrac_udpm_new(100000);
  ck_assert_ptr_nonnull(r);
  static uint8_t d[2000], a[5000], b[3000];
  hdrac_udpm_message_t m;
  for (int i = 0; i < 5000; ++i) a[i] = (uint8_t)(i * 7);
  for (int i = 0; i < 3000; ++i) b[i] = (uint8_t)(i * 3 + 1);
  /* a whole message: channel and payload inside the datagram */
  int n = put32(d, 0x4c433032u);
  n += put32(d + n, 9);
  memcpy(d + n, "HDRAC_STATE", 12);
  n += 12;
  memcpy(d + n, "abc", 3);
  n += 3;
  const int64_t sender = (int64_t)0x0a000001 << 16 | 5000;
  ck_assert_int_eq(hdrac_udpm_feed(r, d, n, sender, &m), 1);
  ck_assert(m.channel_len == 11 && m.size == 3 && m.channel_at == 8 && m.data_at == 20);
  ck_assert(m.channel == (const char*)d + 8 && m.data == d + 20 && strcmp(m.channel, "HDRAC_STATE") == 0);
  ck_assert_int_eq(hdrac_udpm_feed(r, d, n, sender, NULL), 1); /* no out: counted all the same */
  /* one sender interleaving two fragmented messages: both complete, reassembled outside the datagram */
  int done = 0;
  for (uint16_t k = 0; k < 4; ++k) {
    n = fragment(d, 100, "A", a, 5000, 1400, k, 4);
    if (hdrac_udpm_feed(r, d, n, sender, &m) == 1) {
      ++done;
      ck_assert(strcmp(m.channel, "A") == 0 && m.size == 5000 && memcmp(m.data, a, 5000) == 0);
      ck_assert(m.channel_at == -1 && m.data_at == -1);
    }
    if (k < 3) {
      n = fragment(d, 101, "B", b, 3000, 1400, (uint16_t)(2 - k), 3);
      if (hdrac_udpm_feed(r, d, n, sender, &m) == 1) {
        ++done;
        ck_assert(strcmp(m.channel, "B") == 0 && m.size == 3000 && memcmp(m.data, b, 3000) == 0);
      }
    }
  }
  ck_assert_int_eq(done, 2);
  /* garbage and bad arguments */
  ck_assert_int_eq(hdrac_udpm_feed(r, d, 3, sender, &m), 0);
  ck_assert_int_eq(hdrac_udpm_feed(r, NULL, 100, sender, &m), 0);
  ck_assert_int_eq(hdrac_udpm_feed(r, d, -5, sender, &m), 0);
  ck_assert_int_eq(hdrac_udpm_feed(NULL, d, n, sender, &m), 0);
  hdrac_udpm_counters_t c;
  hdrac_udpm_counters(r, &c);
  ck_assert_int_eq(c.datagrams, 2 + 7 + 3);
  ck_assert_int_eq(c.messages, 4);
  ck_assert_int_eq(c.malformed, 3);
  ck_assert(c.oversize == 0 && c.fragments_lost == 0 && c.duplicates == 0 && c.evicted == 0);
  hdrac_udpm_free(r);
  hdrac_udpm_free(NULL);
}
END_TEST

int main(void) {
  Suite* s = hdrac_suite_create("udpm_c");
  TCase* tc = tcase_create("udpm_c");
  tcase_add_test(tc, t_wire);
  tcase_add_test(tc, t_feed);
  suite_add_tcase(s, tc);
  return hdrac_check_main();
}
