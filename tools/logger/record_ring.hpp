// A bounded ring of variable-size records (one LCM message each: receive time, channel, payload), allocated
// once, between one producer thread (hdrac-logger's LCM handler) and one consumer thread (its writer).
//
// push() copies the record in and never blocks, allocates or locks; when the record does not fit it
// returns false and the caller counts the drop. front()/pop() hand the consumer the oldest record in place.
// Records are 8-byte aligned; one that does not fit before the end of the buffer starts again at its
// beginning (the rest of the buffer is skipped, and counts as used until the consumer passes it).
#pragma once

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <vector>

namespace hdrac::logger {

class RecordRing {
 public:
  struct Record {
    int64_t utime = 0;            // LCM's receive time, us since the epoch
    const char* channel = nullptr;  // not NUL-terminated
    uint32_t channel_len = 0;
    const uint8_t* data = nullptr;
    uint32_t data_len = 0;
  };

  // `bytes` is rounded down to a multiple of 8 (at least 64). The buffer is written once here, so its
  // pages are resident before the handler first touches them.
  explicit RecordRing(size_t bytes);
  RecordRing(const RecordRing&) = delete;
  RecordRing& operator=(const RecordRing&) = delete;

  // Producer. False when the record does not fit now (ring full), or never could (oversize()).
  bool push(int64_t utime, const char* channel, uint32_t channel_len, const void* data, uint32_t data_len);
  // True when a record of this size can never be stored (larger than half the ring).
  bool oversize(uint32_t channel_len, uint32_t data_len) const { return need(channel_len, data_len) > cap_ / 2; }

  // Consumer. The oldest record (valid until pop()); false when the ring is empty.
  bool front(Record& out);
  void pop();

  size_t capacity() const { return cap_; }
  size_t used() const { return size_t(head_.load(std::memory_order_acquire) - tail_.load(std::memory_order_acquire)); }
  size_t high_water() const { return size_t(high_water_.load(std::memory_order_relaxed)); }
  bool empty() const { return head_.load(std::memory_order_acquire) == tail_.load(std::memory_order_acquire); }

 private:
  struct Header {
    uint32_t size;  // of the whole record, header and padding included; kWrap: skip to the buffer's start
    uint32_t channel_len;
    uint32_t data_len;
    uint32_t reserved;
    int64_t utime;
  };
  static constexpr uint32_t kWrap = 0xFFFFFFFFu;
  static size_t need(uint32_t channel_len, uint32_t data_len) {
    return (sizeof(Header) + size_t(channel_len) + size_t(data_len) + 7) & ~size_t(7);
  }

  size_t cap_;
  std::vector<uint64_t> buf_;  // cap_ bytes, 8-byte aligned
  uint8_t* bytes_;
  alignas(64) std::atomic<uint64_t> head_{0};  // bytes ever written (producer)
  alignas(64) std::atomic<uint64_t> tail_{0};  // bytes ever consumed (consumer)
  std::atomic<uint64_t> high_water_{0};
  uint32_t front_size_ = 0;  // consumer: size of the record front() returned
};

}  // namespace hdrac::logger
