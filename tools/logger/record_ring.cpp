#include "record_ring.hpp"

#include <algorithm>
#include <cstring>

namespace hdrac::logger {

RecordRing::RecordRing(size_t bytes)
    : cap_(std::max<size_t>(64, bytes & ~size_t(7))), buf_(cap_ / 8, 0), bytes_(reinterpret_cast<uint8_t*>(buf_.data())) {}

bool RecordRing::push(int64_t utime, const char* channel, uint32_t channel_len, const void* data, uint32_t data_len) {
  const size_t n = need(channel_len, data_len);
  if (n > cap_ / 2) return false;
  uint64_t h = head_.load(std::memory_order_relaxed);
  const uint64_t t = tail_.load(std::memory_order_acquire);
  size_t off = size_t(h % cap_);
  const size_t to_end = cap_ - off;
  const size_t skip = to_end < n ? to_end : 0;
  const uint64_t used = h - t;
  if (used + skip + n > cap_) return false;
  if (skip) {  // to_end is a multiple of 8, so the marker fits
    const uint32_t wrap = kWrap;
    std::memcpy(bytes_ + off, &wrap, sizeof wrap);
    h += skip;
    off = 0;
  }
  const Header hd{uint32_t(n), channel_len, data_len, 0, utime};
  std::memcpy(bytes_ + off, &hd, sizeof hd);
  std::memcpy(bytes_ + off + sizeof hd, channel, channel_len);
  if (data_len) std::memcpy(bytes_ + off + sizeof hd + channel_len, data, data_len);
  head_.store(h + n, std::memory_order_release);
  const uint64_t now_used = h + n - t;
  if (now_used > high_water_.load(std::memory_order_relaxed)) high_water_.store(now_used, std::memory_order_relaxed);
  return true;
}

bool RecordRing::front(Record& out) {
  uint64_t t = tail_.load(std::memory_order_relaxed);
  const uint64_t h = head_.load(std::memory_order_acquire);
  if (t == h) return false;
  size_t off = size_t(t % cap_);
  uint32_t size;
  std::memcpy(&size, bytes_ + off, sizeof size);
  if (size == kWrap) {  // a record always follows a wrap marker (the producer publishes both at once)
    t += cap_ - off;
    tail_.store(t, std::memory_order_release);
    off = 0;
  }
  Header hd;
  std::memcpy(&hd, bytes_ + off, sizeof hd);
  out.utime = hd.utime;
  out.channel = reinterpret_cast<const char*>(bytes_ + off + sizeof hd);
  out.channel_len = hd.channel_len;
  out.data = bytes_ + off + sizeof hd + hd.channel_len;
  out.data_len = hd.data_len;
  front_size_ = hd.size;
  return true;
}

void RecordRing::pop() {
  tail_.store(tail_.load(std::memory_order_relaxed) + front_size_, std::memory_order_release);
  front_size_ = 0;
}

}  // namespace hdrac::logger
