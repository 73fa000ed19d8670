// Check suites of hdrac-logger's core: the record ring (order, wrap-around, full and oversize refusals, one
// producer and one consumer thread) and the per-channel seq accounting (gaps, repeats, out of order,
// restarts, undecodable payloads, resends).
#include <check.h>

#include "check_main.h"

#include <atomic>
#include <cstdint>
#include <cstring>
#include <string>
#include <thread>
#include <vector>

#include <hdrac/joint_state_t.hpp>
#include <hdrac/joint_torque_t.hpp>

#include "channel_stats.hpp"
#include "record_ring.hpp"

using hdrac::logger::ChannelStats;
using hdrac::logger::RecordRing;

namespace {
std::vector<uint8_t> bytes(int n, uint8_t fill) { return std::vector<uint8_t>(size_t(n), fill); }

template <class T>
std::vector<uint8_t> encode(const T& m) {
  std::vector<uint8_t> b(size_t(m.getEncodedSize()));
  m.encode(b.data(), 0, int(b.size()));
  return b;
}

hdrac::joint_state_t state(int64_t seq, int32_t flags = 0) {
  hdrac::joint_state_t s;
  s.utime = seq * 1000;
  s.seq = seq;
  s.num_joints = 6;
  s.position.assign(6, 0.1);
  s.velocity.assign(6, 0.2);
  s.torque_applied.assign(6, 0.3);
  s.flags = flags;
  return s;
}
}  // namespace

START_TEST(ring_keeps_order_and_wraps) {
  RecordRing r(1024);
  ck_assert_int_eq(r.capacity(), 1024);
  RecordRing::Record rec;
  ck_assert(!r.front(rec) && r.empty());
  // 24-byte header + channel + payload, padded to 8: "CH" + 100 B = 128 B a record; 8 fit, the 9th does not.
  int pushed = 0;
  while (r.push(pushed, "CH", 2, bytes(100, uint8_t(pushed)).data(), 100)) ++pushed;
  ck_assert_int_eq(pushed, 8);
  ck_assert_int_eq(r.used(), 1024);
  ck_assert_int_eq(r.high_water(), 1024);
  // Consume three, push records of another size so that one has to start again at the buffer's beginning.
  for (int i = 0; i < 3; ++i) {
    ck_assert(r.front(rec));
    ck_assert_int_eq(rec.utime, i);
    ck_assert_int_eq(rec.data_len, 100);
    ck_assert(rec.data[0] == uint8_t(i) && rec.data[99] == uint8_t(i));
    ck_assert(std::memcmp(rec.channel, "CH", 2) == 0 && rec.channel_len == 2);
    r.pop();
  }
  ck_assert(r.push(100, "LONGER", 6, bytes(250, 0xAB).data(), 250));  // 280 B: wraps (skips nothing, 384 free at 0)
  int64_t want = 3;
  while (r.front(rec)) {
    if (want < 8) {
      ck_assert_int_eq(rec.utime, want);
      ck_assert_int_eq(rec.data_len, 100);
    } else {
      ck_assert_int_eq(rec.utime, 100);
      ck_assert_int_eq(rec.data_len, 250);
      ck_assert(std::memcmp(rec.channel, "LONGER", 6) == 0 && rec.data[249] == 0xAB);
    }
    r.pop();
    ++want;
  }
  ck_assert_int_eq(want, 9);
  ck_assert(r.empty());
}
END_TEST

START_TEST(ring_refuses_what_does_not_fit) {
  RecordRing r(4096);
  ck_assert(r.oversize(0, 2048));
  ck_assert(!r.push(0, "", 0, bytes(2048, 1).data(), 2048));  // larger than half the ring: never
  ck_assert(r.empty());
  ck_assert(!r.oversize(0, 2000));
  ck_assert(r.push(0, "", 0, bytes(2000, 1).data(), 2000));   // 2024 B
  ck_assert(r.push(0, "", 0, bytes(2000, 2).data(), 2000));   // 4048 B
  ck_assert(!r.push(0, "", 0, bytes(2000, 3).data(), 2000));  // full: refused
  ck_assert_int_eq(r.used(), 4048);
  // A record that does not fit before the end while the start is still in use is refused, not overwritten.
  RecordRing w(1024);
  RecordRing::Record rec;
  ck_assert(w.push(1, "A", 1, bytes(400, 1).data(), 400));  // 432 B
  ck_assert(w.push(2, "A", 1, bytes(400, 2).data(), 400));  // 864 B used
  ck_assert(w.front(rec) && rec.utime == 1);
  w.pop();  // 432 B free at the start, 160 B at the end
  ck_assert(!w.push(3, "A", 1, bytes(420, 3).data(), 420));  // 448 B: 160 skipped + 448 > 592 free
  ck_assert(w.push(4, "A", 1, bytes(380, 4).data(), 380));   // 408 B: 160 skipped + 408 <= 592
  ck_assert(w.front(rec) && rec.utime == 2 && rec.data[0] == 2);
  w.pop();
  ck_assert(w.front(rec) && rec.utime == 4 && rec.data_len == 380 && rec.data[379] == 4);
  w.pop();
  ck_assert(w.empty());
}
END_TEST

START_TEST(ring_between_two_threads) {
  RecordRing r(64 * 1024);
  constexpr int64_t kN = 200000;
  std::atomic<int64_t> refused{0};  // the consumer is slower now and then: the producer retries
  std::thread producer([&] {
    std::vector<uint8_t> buf(300);
    for (int64_t i = 0; i < kN;) {
      const uint32_t n = uint32_t(8 + i % 292);
      std::memcpy(buf.data(), &i, sizeof i);
      if (r.push(i, "HDRAC_STATE", 11, buf.data(), n)) ++i;
      else refused.fetch_add(1);
    }
  });
  int64_t next = 0;
  RecordRing::Record rec;
  while (next < kN) {
    if (!r.front(rec)) continue;
    int64_t v;
    std::memcpy(&v, rec.data, sizeof v);
    ck_assert_int_eq(rec.utime, next);
    ck_assert_int_eq(v, next);
    ck_assert_int_eq(rec.data_len, uint32_t(8 + next % 292));
    r.pop();
    ++next;
  }
  producer.join();
  ck_assert(r.empty());
  ck_assert_int_le(r.high_water(), r.capacity());
}
END_TEST

START_TEST(seq_accounting) {
  ChannelStats c;
  c.name = "P_HDRAC_STATE";
  c.kind = hdrac::logger::seq_channel_index(c.name.data(), c.name.size());
  ck_assert_int_eq(c.kind, 0);
  ck_assert_int_eq(hdrac::logger::seq_channel_index("HDRAC_CONFIG", 12), -1);
  ck_assert_int_eq(hdrac::logger::seq_channel_index("HDRAC_STATUS", 12), 3);
  int64_t prev = 0, seq = 0;
  using E = ChannelStats::Event;
  auto add = [&](const std::vector<uint8_t>& b) { return c.add(b.data(), uint32_t(b.size()), prev, seq); };
  for (int64_t k = 0; k < 10; ++k) ck_assert(add(encode(state(k))) == E::None);
  ck_assert(add(encode(state(13))) == E::Gap && prev == 9 && seq == 13);       // 10, 11, 12 missing
  ck_assert(add(encode(state(13))) == E::Repeat);
  ck_assert(add(encode(state(13, hdrac::joint_state_t::FLAG_RESEND))) == E::Repeat);
  ck_assert(add(encode(state(5))) == E::OutOfOrder);                           // a stray low one ...
  ck_assert(add(encode(state(14))) == E::None);                                // ... makes no false gap
  ck_assert(add(bytes(30, 0)) == E::Undecodable);                              // another fingerprint
  hdrac::joint_torque_t cmd;
  cmd.utime = 0;
  cmd.state_seq = 15;
  cmd.num_joints = 6;
  cmd.torque.assign(6, 0.0);
  cmd.flags = 0;
  ck_assert(add(encode(cmd)) == E::Undecodable);                               // a command on the state channel
  ck_assert(add(bytes(10, 0)) == E::Undecodable);                              // too short
  ck_assert(add(encode(state(0))) == E::Restart);
  ck_assert(add(encode(state(1))) == E::None);
  ck_assert_int_eq(c.messages, 20);
  ck_assert_int_eq(c.gaps, 1);
  ck_assert_int_eq(c.missing, 3);
  ck_assert_int_eq(c.repeats, 2);
  ck_assert_int_eq(c.resends, 1);
  ck_assert_int_eq(c.out_of_order, 1);
  ck_assert_int_eq(c.undecodable, 3);
  ck_assert_int_eq(c.restarts, 1);
  ck_assert_int_eq(c.first_seq, 0);
  ck_assert_int_eq(c.last_seq, 1);
  // A far-off counter does not overflow the count of missing values.
  ck_assert(add(encode(state(INT64_MAX))) == E::Gap);
  ck_assert_int_eq(c.missing, INT64_MAX);
}
END_TEST

int main() {
  Suite* s = hdrac_suite_create("logger_core");
  TCase* ring = tcase_create("ring");
  tcase_set_timeout(ring, 60);
  tcase_add_test(ring, ring_keeps_order_and_wraps);
  tcase_add_test(ring, ring_refuses_what_does_not_fit);
  tcase_add_test(ring, ring_between_two_threads);
  suite_add_tcase(s, ring);
  TCase* seq = tcase_create("seq");
  tcase_add_test(seq, seq_accounting);
  suite_add_tcase(s, seq);
  return hdrac_check_main();
}
