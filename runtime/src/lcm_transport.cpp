// The lcm transport (transport.hpp): stock LCM, sending and receiving.
#include <arpa/inet.h>
#include <dirent.h>
#include <lcm/lcm.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>

#include <algorithm>
#include <cstdlib>
#include <cstring>
#include <stdexcept>
#include <vector>

#include "transports.hpp"

namespace hdrac::common {
namespace {

// The process's UDP sockets bound to `port`. LCM's receive socket is the one its lcm_create or first
// subscription adds (LCM's API does not hand it out).
std::vector<int> udp_sockets_on(uint16_t port) {
  std::vector<int> fds;
  DIR* d = opendir("/proc/self/fd");
  if (!d) return fds;
  while (const dirent* e = readdir(d)) {
    if (e->d_name[0] == '.') continue;
    const int fd = std::atoi(e->d_name);
    int type = 0;
    socklen_t len = sizeof type;
    if (getsockopt(fd, SOL_SOCKET, SO_TYPE, &type, &len) != 0 || type != SOCK_DGRAM) continue;
    sockaddr_in a{};
    len = sizeof a;
    if (getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len) == 0 && a.sin_family == AF_INET &&
        ntohs(a.sin_port) == port)
      fds.push_back(fd);
  }
  closedir(d);
  return fds;
}

int added(const std::vector<int>& before, const std::vector<int>& after) {
  for (int fd : after)
    if (std::find(before.begin(), before.end(), fd) == before.end()) return fd;
  return -1;
}

class LcmTransport final : public Transport {
 public:
  // A udpm URL's receive socket gets the udpm transport's buffer: the URL's recv_buf_size, else
  // default_recv_buf_bytes, at least min_recv_buf_bytes (LCM alone leaves the kernel's default, 208 KiB,
  // which a reader kept off the CPU for some tens of ms overflows).
  LcmTransport(const std::string& url, int default_recv_buf_bytes, int min_recv_buf_bytes)
      : udpm_(parse_udpm_url(url, ep_, err_)), before_(udpm_ ? udp_sockets_on(ep_.port) : std::vector<int>()),
        lcm_(lcm_create(url.c_str())) {
    if (!lcm_) throw std::runtime_error("lcm_create failed (a bad URL, or no multicast route: ip route add 224.0.0.0/4 dev lo, or tests/netns-run)");
    if (udpm_) {
      want_buf_ = std::max(ep_.recv_buf_bytes > 0 ? ep_.recv_buf_bytes : default_recv_buf_bytes, min_recv_buf_bytes);
      found_socket();
    }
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
    const bool first = fd_ < 0;
    if (first && udpm_ && sock_ < 0) before_ = udp_sockets_on(ep_.port);
    lcm_subscription_t* sub = lcm_subscribe(lcm_, channel.empty() ? ".*" : re.c_str(), &LcmTransport::got, this);
    if (!sub) throw std::runtime_error("lcm_subscribe(" + channel + ") failed");
    // LCM's receive thread drops a message, uncounted, once 30 wait for lcm_handle on the subscription: no
    // limit here, so what the socket delivered reaches receive() and the caller's counted queues.
    lcm_subscription_set_queue_capacity(sub, 0);
    fd_ = lcm_get_fileno(lcm_);
    if (first && udpm_ && sock_ < 0) found_socket();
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
  int64_t kernel_drops() const override { return socket_drops(sock_); }
  int recv_buf_bytes() const override { return recv_buf_; }
  bool filter_received(const std::vector<std::string>&) override { return false; }

 private:
  void found_socket() {
    sock_ = added(before_, udp_sockets_on(ep_.port));
    if (sock_ >= 0 && want_buf_ > 0) recv_buf_ = set_receive_buffer(sock_, want_buf_);
  }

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

  UdpmEndpoint ep_;
  std::string err_;
  bool udpm_;
  std::vector<int> before_;  // our UDP sockets on the port before lcm_create, then before the first subscription
  lcm_t* lcm_;
  std::vector<std::string> listened_;
  int fd_ = -1;    // LCM's notification pipe
  int sock_ = -1;  // LCM's receive socket (read by LCM's thread), -1 if not found
  int want_buf_ = 0, recv_buf_ = 0;
  LcmSink sink_ = nullptr;
  void* user_ = nullptr;
  UdpmReceiver::Counters c_;
};

}  // namespace

std::unique_ptr<Transport> open_lcm_transport(const std::string& url, int default_recv_buf_bytes, int min_recv_buf_bytes) {
  return std::make_unique<LcmTransport>(url, default_recv_buf_bytes, min_recv_buf_bytes);
}

}  // namespace hdrac::common
