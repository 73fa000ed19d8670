// The lcm transport (transport.hpp): stock LCM, sending and receiving.
#include <lcm/lcm.h>
#include <poll.h>

#include <cstring>
#include <stdexcept>
#include <vector>

#include "transports.hpp"

namespace hdrac::common {
namespace {

class LcmTransport final : public Transport {
 public:
  explicit LcmTransport(const std::string& url) : lcm_(lcm_create(url.c_str())) {
    if (!lcm_) throw std::runtime_error("lcm_create failed (a bad URL, or no multicast route: ip route add 224.0.0.0/4 dev lo, or tests/netns-run)");
  }
  ~LcmTransport() override { lcm_destroy(lcm_); }

  TransportKind kind() const override { return TransportKind::Lcm; }

  bool publish(const std::string& channel, const void* data, int size) override {
    if (size >= 0 && lcm_publish(lcm_, channel.c_str(), data, unsigned(size)) == 0) return true;
    ++publish_errors_;
    return false;
  }

  // LCM matches channels as anchored regular expressions: the name is escaped to match literally.
  void listen(const std::string& channel) override {
    for (const std::string& l : listened_)
      if (l.empty() || l == channel) return;  // one handler a channel: a message is handed over once
    listened_.push_back(channel);
    std::string re;
    for (char c : channel) {
      if (std::strchr(".^$|()[]{}*+?\\", c)) re += '\\';
      re += c;
    }
    if (!lcm_subscribe(lcm_, channel.empty() ? ".*" : re.c_str(), &LcmTransport::got, this))
      throw std::runtime_error("lcm_subscribe(" + channel + ") failed");
    fd_ = lcm_get_fileno(lcm_);
  }
  int fd() const override { return fd_; }

  int receive(int max_datagrams, LcmSink sink, void* user) override {
    if (fd_ < 0) return 0;
    sink_ = sink;
    user_ = user;
    int n = 0;
    while (n < max_datagrams) {
      pollfd p{fd_, POLLIN, 0};
      if (poll(&p, 1, 0) <= 0 || !(p.revents & POLLIN)) break;
      if (lcm_handle(lcm_) != 0) break;
      ++n;
    }
    sink_ = nullptr;
    return n;
  }

  UdpmReceiver::Counters receive_counters() const override { return c_; }
  int64_t kernel_drops() const override { return 0; }
  int recv_buf_bytes() const override { return 0; }
  bool filter_received(const std::vector<std::string>&) override { return false; }

 private:
  static void got(const lcm_recv_buf_t* rbuf, const char* channel, void* self) {
    auto* t = static_cast<LcmTransport*>(self);
    if (!t->sink_) return;
    LcmMessage m;
    m.channel = channel;
    m.channel_len = int(std::strlen(channel));
    m.data = static_cast<const uint8_t*>(rbuf->data);
    m.size = int(rbuf->data_size);
    m.recv_utime = rbuf->recv_utime;
    ++t->c_.messages;
    t->sink_(t->user_, m);
  }

  lcm_t* lcm_;
  std::vector<std::string> listened_;
  int fd_ = -1;
  LcmSink sink_ = nullptr;
  void* user_ = nullptr;
  UdpmReceiver::Counters c_;
};

}  // namespace

std::unique_ptr<Transport> open_lcm_transport(const std::string& url) { return std::make_unique<LcmTransport>(url); }

}  // namespace hdrac::common
