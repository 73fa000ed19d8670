#include "hdrac/runtime/bus.hpp"

#include <poll.h>

#include <cerrno>
#include <cstring>

#include "hdrac/runtime/clock.hpp"
#include "hdrac/runtime/shutdown.hpp"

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
void on_packet(const lcm_recv_buf_t* rbuf, const char*, void* user) {
  static_cast<MessageQueue*>(user)->push(rbuf->data, int(rbuf->data_size), rbuf->recv_utime);
}

std::string regex_escape(const std::string& s) {
  std::string out;
  for (char c : s) {
    if (std::strchr(".^$|()[]{}*+?\\", c)) out += '\\';
    out += c;
  }
  return out;
}
}  // namespace

Bus::Bus(const std::string& url, const std::string& channel_prefix, int max_message_bytes)
    : url_(url.empty() ? kDefaultLcmUrl : url), prefix_(channel_prefix), tx_(size_t(max_message_bytes)) {
  lcm_ = lcm_create(url_.c_str());
  if (!lcm_) {
    throw BusError("cannot open LCM on " + url_ +
                   " (a bad URL, or no multicast route: ip route add 224.0.0.0/4 dev lo, or tests/netns-run)");
  }
}

Bus::~Bus() {
  if (lcm_) lcm_destroy(lcm_);
}

void Bus::subscribe(const std::string& name, MessageQueue& q, int lcm_queue_capacity) {
  const std::string ch = regex_escape(channel(name));
  lcm_subscription_t* s = lcm_subscribe(lcm_, ch.c_str(), on_packet, &q);
  if (!s) throw BusError("cannot subscribe to " + channel(name));
  lcm_subscription_set_queue_capacity(s, lcm_queue_capacity > 0 ? lcm_queue_capacity : q.depth());
}

int Bus::handle_until(int64_t deadline_mono_ns, int max_batch) {
  if (max_batch < 1) max_batch = 1;
  const int lcm_fd = lcm_get_fileno(lcm_);
  int handled = 0;
  for (;;) {
    pollfd fds[2];
    fds[0] = {lcm_fd, POLLIN, 0};
    int nfds = 1;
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
    if (rc == 0) return handled;                       // deadline (or batch drained)
    if (nfds > 1 && (fds[1].revents & POLLIN)) return handled;  // stop requested
    if (fds[0].revents & POLLIN) {
      if (lcm_handle(lcm_) == 0) ++handled;
      if (handled >= max_batch) return handled;
    } else if (fds[0].revents) {
      return handled;  // error on the LCM descriptor: let the caller decide
    }
  }
}

bool Bus::publish_raw(const std::string& full_channel, const void* data, int size) {
  if (lcm_publish(lcm_, full_channel.c_str(), data, unsigned(size)) != 0) {
    ++publish_errors_;
    return false;
  }
  return true;
}

}  // namespace hdrac::common
