#include "hdrac/runtime/bus.hpp"

#include <poll.h>

#include <cerrno>
#include <cstring>

#include "hdrac/runtime/clock.hpp"
#include "hdrac/runtime/shutdown.hpp"
#include "hdrac/runtime/udpm_receiver.hpp"

namespace hdrac::common {

// ---- MessageQueue ----------------------------------------------------------------------------------------------
MessageQueue::MessageQueue(int depth, int max_bytes)
    : depth_(depth > 0 ? depth : 1),
      max_bytes_(max_bytes > 0 ? max_bytes : 1),
      storage_(size_t(depth_) * size_t(max_bytes_)),
      sizes_(depth_),
      mono_(depth_),
      utime_(depth_) {}

void MessageQueue::push(const void* data, int size, int64_t recv_utime) {
  if (size < 0 || size > max_bytes_) {
    ++dropped_oversize_;
    return;
  }
  if (count_ == depth_) {
    ++dropped_full_;
    return;
  }
  const int i = (head_ + count_) % depth_;
  if (size > 0) std::memcpy(&storage_[size_t(i) * size_t(max_bytes_)], data, size_t(size));
  sizes_[i] = size;
  mono_[i] = mono_ns();
  utime_[i] = recv_utime;
  ++count_;
  ++received_;
}

bool MessageQueue::pop(Received& out) {
  if (count_ == 0) return false;
  out.data = &storage_[size_t(head_) * size_t(max_bytes_)];
  out.size = sizes_[head_];
  out.recv_mono_ns = mono_[head_];
  out.recv_utime = utime_[head_];
  head_ = (head_ + 1) % depth_;
  --count_;
  return true;
}

// ---- Bus -------------------------------------------------------------------------------------------------------
namespace {
// The socket's receive buffer unless the URL names one (what waits between two reads, or through a stall).
constexpr int kRecvBufBytes = 8 << 20;
constexpr int kRecvBatch = 4;  // a daemon finds one or two datagrams per wake-up
}  // namespace

Bus::Bus(const std::string& url, const std::string& channel_prefix, TransportKind transport, int max_message_bytes)
    : url_(url.empty() ? kDefaultLcmUrl : url), prefix_(channel_prefix), tx_(size_t(max_message_bytes)) {
  try {
    transport_ = open_transport(transport, url_, max_message_bytes, kRecvBatch, kRecvBufBytes);
  } catch (const std::runtime_error& e) {
    throw BusError("cannot open LCM (" + std::string(to_string(transport)) + ") on " + url_ + ": " + e.what());
  }
}

Bus::Bus(std::unique_ptr<Transport> transport, const std::string& channel_prefix, int max_message_bytes)
    : url_("memory"), prefix_(channel_prefix), transport_(std::move(transport)), tx_(size_t(max_message_bytes)) {
  if (!transport_) throw BusError("no transport");
}

Bus::~Bus() = default;

void Bus::subscribe(const std::string& name, MessageQueue& q) {
  try {
    transport_->listen(channel(name));
  } catch (const std::runtime_error& e) {
    throw BusError(std::string("cannot open LCM on ") + url_ + ": " + e.what());
  }
  subs_.push_back({channel(name), &q});
}

void Bus::deliver(void* user, const LcmMessage& m) {
  auto* bus = static_cast<Bus*>(user);
  for (const Subscription& s : bus->subs_)
    if (int(s.channel.size()) == m.channel_len && std::memcmp(s.channel.data(), m.channel, size_t(m.channel_len)) == 0) {
      s.queue->push(m.data, m.size, m.recv_utime);
      ++bus->delivered_;
      return;
    }
}

int Bus::handle_until(int64_t deadline_mono_ns, int max_batch) {
  if (max_batch < 1) max_batch = 1;
  const int rx_fd = transport_->fd();
  int handled = 0;
  for (;;) {
    pollfd fds[2];
    int nfds = 0;
    if (rx_fd >= 0) fds[nfds++] = {rx_fd, POLLIN, 0};
    const int stop_at = nfds;
    if (stop_fd() >= 0) fds[nfds++] = {stop_fd(), POLLIN, 0};
    const int64_t now = mono_ns();
    int64_t left = handled > 0 ? 0 : deadline_mono_ns - now;
    if (left < 0) left = 0;
    const timespec ts = to_timespec(left);
    const int rc = ppoll(fds, nfds, &ts, nullptr);
    if (rc < 0) {
      if (errno == EINTR && !stop_requested()) continue;
      return handled;
    }
    if (rc == 0) return handled;                                        // deadline (or batch drained)
    if (nfds > stop_at && (fds[stop_at].revents & POLLIN)) return handled;  // stop requested
    if (rx_fd >= 0 && (fds[0].revents & POLLIN)) {
      const int64_t before = delivered_;
      const int read = transport_->receive(max_batch - handled, &Bus::deliver, this);
      handled += int(delivered_ - before);
      if (handled >= max_batch) return handled;
      if (read == 0 && handled > 0) return handled;
    } else if (rx_fd >= 0 && fds[0].revents) {
      return handled;  // error on the socket: let the caller decide
    }
  }
}

bool Bus::filter_received() {
  if (subs_.empty()) return false;
  std::vector<std::string> names;
  for (const Subscription& sub : subs_) names.push_back(sub.channel);
  return transport_->filter_received(names);
}

bool Bus::publish_raw(const std::string& full_channel, const void* data, int size) {
  return transport_->publish(full_channel, data, size);
}

}  // namespace hdrac::common
