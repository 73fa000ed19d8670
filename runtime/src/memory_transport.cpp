#include "hdrac/runtime/memory_transport.hpp"

#include <sys/eventfd.h>
#include <unistd.h>

#include <algorithm>
#include <cstring>
#include <stdexcept>
#include <string>

#include "hdrac/runtime/udpm_wire.hpp"

namespace hdrac::common {

class MemoryTransport final : public Transport {
 public:
  MemoryTransport(MemoryBus& bus, int max_message_bytes, int depth)
      : bus_(bus), max_message_(std::max(max_message_bytes, 1)), depth_(std::max(depth, 1)) {
    std::lock_guard<std::mutex> l(bus_.mu_);
    bus_.members_.push_back(this);
  }
  ~MemoryTransport() override {
    {
      std::lock_guard<std::mutex> l(bus_.mu_);
      bus_.members_.erase(std::find(bus_.members_.begin(), bus_.members_.end(), this));
    }
    if (fd_ >= 0) close(fd_);
  }

  TransportKind kind() const override { return TransportKind::Memory; }

  bool publish(const std::string& channel, const void* data, int size) override {
    const int cl = int(channel.size());
    if (cl < 1 || cl > kUdpmMaxChannel || size < 0 || (size > 0 && !data)) {
      ++publish_errors_;
      return false;
    }
    std::lock_guard<std::mutex> l(bus_.mu_);
    for (MemoryTransport* m : bus_.members_) m->deliver(this, channel, static_cast<const uint8_t*>(data), size);
    return true;
  }

  void listen(const std::string&) override {
    std::lock_guard<std::mutex> l(mu_);
    if (fd_ >= 0) return;
    fd_ = eventfd(0, EFD_CLOEXEC | EFD_NONBLOCK);
    if (fd_ < 0) throw std::runtime_error("eventfd failed");
    data_.resize(size_t(depth_) * size_t(max_message_));
    entries_.resize(size_t(depth_));
  }
  int fd() const override { return fd_; }

  int receive(int max_datagrams, LcmSink sink, void* user) override {
    int n = 0;
    while (n < max_datagrams) {
      Entry e;
      const uint8_t* d;
      {
        std::lock_guard<std::mutex> l(mu_);
        if (count_ == 0) {
          uint64_t v;  // empty: fd() no longer readable
          ssize_t r = fd_ >= 0 ? read(fd_, &v, sizeof v) : 0;
          (void)r;
          break;
        }
        e = entries_[size_t(head_)];
        d = &data_[size_t(head_) * size_t(max_message_)];
      }
      // the entry is not reused before it is released below: only this thread takes from the inbox
      LcmMessage m;
      m.channel = e.channel;
      m.channel_len = e.channel_len;
      m.data = d;
      m.size = e.size;
      m.recv_utime = 0;
      ++c_.datagrams;
      ++c_.messages;
      sink(user, m);
      ++n;
      std::lock_guard<std::mutex> l(mu_);
      head_ = (head_ + 1) % depth_;
      --count_;
    }
    return n;
  }

  UdpmReceiver::Counters receive_counters() const override {
    std::lock_guard<std::mutex> l(mu_);
    return c_;
  }
  int64_t kernel_drops() const override {
    std::lock_guard<std::mutex> l(mu_);
    return dropped_full_;
  }
  int recv_buf_bytes() const override { return int(data_.size()); }

  bool filter_received(const std::vector<std::string>& channels) override {
    std::lock_guard<std::mutex> l(mu_);
    if (fd_ < 0) return false;
    filtered_ = true;
    only_.clear();
    for (const std::string& c : channels) {
      Name n{};
      n.len = int(std::min<size_t>(c.size(), sizeof n.name));
      std::memcpy(n.name, c.data(), size_t(n.len));
      only_.push_back(n);
    }
    return true;
  }

 private:
  struct Entry {
    char channel[kUdpmMaxChannel + 1];
    int channel_len;
    int size;
  };
  struct Name {
    char name[kUdpmMaxChannel + 1];
    int len;
  };

  void deliver(const MemoryTransport* from, const std::string& channel, const uint8_t* data, int size) {
    std::lock_guard<std::mutex> l(mu_);
    if (fd_ < 0) return;
    if (filtered_) {
      if (from == this) return;
      bool named = only_.empty();
      for (const Name& n : only_)
        named = named || (n.len == int(channel.size()) && std::memcmp(n.name, channel.data(), size_t(n.len)) == 0);
      if (!named) return;
    }
    if (size > max_message_) {
      ++c_.oversize;
      return;
    }
    if (count_ == depth_) {
      ++dropped_full_;
      return;
    }
    const int i = (head_ + count_) % depth_;
    Entry& e = entries_[size_t(i)];
    std::memcpy(e.channel, channel.c_str(), channel.size() + 1);
    e.channel_len = int(channel.size());
    e.size = size;
    if (size > 0) std::memcpy(&data_[size_t(i) * size_t(max_message_)], data, size_t(size));
    ++count_;
    const uint64_t one = 1;
    ssize_t r = write(fd_, &one, sizeof one);
    (void)r;
  }

  MemoryBus& bus_;
  const int max_message_, depth_;
  mutable std::mutex mu_;  // guards everything below
  int fd_ = -1;
  std::vector<uint8_t> data_;
  std::vector<Entry> entries_;
  int head_ = 0, count_ = 0;
  int64_t dropped_full_ = 0;
  bool filtered_ = false;
  std::vector<Name> only_;
  UdpmReceiver::Counters c_;
};

std::unique_ptr<Transport> open_memory_transport(MemoryBus& bus, int max_message_bytes, int depth) {
  return std::make_unique<MemoryTransport>(bus, max_message_bytes, depth);
}

}  // namespace hdrac::common
