#include "lcm_util.hpp"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <signal.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <sstream>
#include <stdexcept>

#include <hdrac/channels.hpp>
#include <hdrac/runtime/clock.hpp>
#include <hdrac/controller_timing_t.hpp>

namespace hdrac::bench {

using common::mono_ns;

int64_t get_i64_be(const uint8_t* p) {
  uint64_t v = 0;
  for (int i = 0; i < 8; ++i) v = (v << 8) | p[i];
  return int64_t(v);
}

RoundTripper::RoundTripper(const std::string& url, const std::string& answer_channel) {
  lcm_ = lcm_create(url.c_str());
  if (!lcm_) throw std::runtime_error("cannot open LCM on " + url);
  sub_ = lcm_subscribe(lcm_, answer_channel.c_str(), &RoundTripper::on_answer, this);
  lcm_subscription_set_queue_capacity(sub_, 1000);
}

RoundTripper::~RoundTripper() {
  if (lcm_) lcm_destroy(lcm_);
}

void RoundTripper::on_answer(const lcm_recv_buf_t* rbuf, const char*, void* user) {
  const int64_t now = mono_ns();
  auto* self = static_cast<RoundTripper*>(user);
  if (rbuf->data_size >= uint32_t(kSeqOffset + 8) &&
      get_i64_be(static_cast<const uint8_t*>(rbuf->data) + kSeqOffset) == self->want_)
    self->got_at_ = now;
}

void RoundTripper::subscribe_timing() {
  lcm_subscription_t* s = lcm_subscribe(lcm_, channels::kTiming, &RoundTripper::on_timing, this);
  lcm_subscription_set_queue_capacity(s, 1000);
}

void RoundTripper::on_timing(const lcm_recv_buf_t* rbuf, const char*, void* user) {
  auto* self = static_cast<RoundTripper*>(user);
  if (!self->collect_) return;
  controller_timing_t t;
  if (t.decode(rbuf->data, 0, int(rbuf->data_size)) != int(rbuf->data_size)) return;
  self->compute_.push_back(t.compute_ns);
  self->latency_.push_back(t.latency_ns);
}

int64_t RoundTripper::once(const std::string& channel, const std::vector<uint8_t>& payload, int64_t seq,
                           double timeout_s) {
  want_ = seq;
  got_at_ = -1;
  const int fd = lcm_get_fileno(lcm_);
  const int64_t t0 = mono_ns();
  if (lcm_publish(lcm_, channel.c_str(), payload.data(), unsigned(payload.size())) != 0) return -1;
  const int64_t end = t0 + int64_t(timeout_s * 1e9);
  while (got_at_ < 0) {
    const int64_t left = end - mono_ns();
    if (left <= 0) return -1;
    pollfd p{fd, POLLIN, 0};
    const int rc = poll(&p, 1, int(left / 1000000) + 1);
    if (rc > 0) lcm_handle(lcm_);
  }
  return got_at_ - t0;
}

namespace {
struct Pong {
  lcm_t* lcm;
  std::string out;
  std::vector<uint8_t> buf;
};
void on_ping(const lcm_recv_buf_t* rbuf, const char*, void* user) {
  auto* p = static_cast<Pong*>(user);
  if (rbuf->data_size >= uint32_t(kSeqOffset + 8) && p->buf.size() >= size_t(kSeqOffset + 8))
    std::memcpy(p->buf.data() + kSeqOffset, static_cast<const uint8_t*>(rbuf->data) + kSeqOffset, 8);
  lcm_publish(p->lcm, p->out.c_str(), p->buf.data(), unsigned(p->buf.size()));
}
}  // namespace

int pong_main(const std::string& url, const std::string& in, const std::string& out, int bytes) {
  Pong p;
  p.lcm = lcm_create(url.c_str());
  if (!p.lcm) {
    std::fprintf(stderr, "hdrac-bench --pong: cannot open LCM on %s\n", url.c_str());
    return 1;
  }
  p.out = out;
  p.buf.assign(size_t(bytes > 0 ? bytes : 1), 0);
  lcm_subscribe(p.lcm, in.c_str(), on_ping, &p);
  std::printf("pong listening on %s\n", in.c_str());
  std::fflush(stdout);
  for (;;)
    if (lcm_handle(p.lcm) != 0) return 1;
}

int udp_pong_main(const std::string& port_file, int bytes) {
  const int fd = socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  socklen_t len = sizeof a;
  if (fd < 0 || bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0 ||
      getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len) != 0) {
    std::perror("hdrac-bench --udp-pong: socket");
    return 1;
  }
  {
    const std::string tmp = port_file + ".tmp";
    FILE* f = std::fopen(tmp.c_str(), "w");
    if (!f || std::fprintf(f, "%d\n", int(ntohs(a.sin_port))) < 0 || std::fclose(f) != 0 ||
        std::rename(tmp.c_str(), port_file.c_str()) != 0) {
      std::perror("hdrac-bench --udp-pong: the port file");
      return 1;
    }
  }
  std::vector<uint8_t> in(65536), out(size_t(std::max(bytes, kSeqOffset + 8)), 0);
  for (;;) {
    sockaddr_in from{};
    socklen_t fl = sizeof from;
    const ssize_t n = recvfrom(fd, in.data(), in.size(), 0, reinterpret_cast<sockaddr*>(&from), &fl);
    if (n < 0) {
      if (errno == EINTR) continue;
      return 1;
    }
    if (n >= kSeqOffset + 8) std::memcpy(out.data() + kSeqOffset, in.data() + kSeqOffset, 8);
    sendto(fd, out.data(), out.size(), 0, reinterpret_cast<sockaddr*>(&from), fl);
  }
}

UdpRoundTripper::UdpRoundTripper(int port) : in_(65536) {
  fd_ = socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  a.sin_port = htons(uint16_t(port));
  if (fd_ < 0 || connect(fd_, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) {
    if (fd_ >= 0) close(fd_);
    throw std::runtime_error(std::string("bare UDP socket to 127.0.0.1: ") + std::strerror(errno));
  }
}

UdpRoundTripper::~UdpRoundTripper() {
  if (fd_ >= 0) close(fd_);
}

int64_t UdpRoundTripper::once(const std::vector<uint8_t>& payload, size_t pad, int64_t seq, double timeout_s) {
  out_.assign(payload.begin(), payload.end());
  out_.resize(payload.size() + pad, 0);
  const int64_t t0 = mono_ns();
  if (send(fd_, out_.data(), out_.size(), 0) < 0) return -1;
  const int64_t end = t0 + int64_t(timeout_s * 1e9);
  for (;;) {
    const int64_t left = end - mono_ns();
    if (left <= 0) return -1;
    pollfd p{fd_, POLLIN, 0};
    if (poll(&p, 1, int(left / 1000000) + 1) <= 0) continue;
    const ssize_t n = recv(fd_, in_.data(), in_.size(), MSG_DONTWAIT);
    const int64_t now = mono_ns();
    if (n >= kSeqOffset + 8 && get_i64_be(in_.data() + kSeqOffset) == seq) return now - t0;
  }
}

bool alloc_snapshots(const std::string& path, size_t lines, double timeout_s, std::vector<AllocSnapshot>& out) {
  const int64_t end = mono_ns() + int64_t(timeout_s * 1e9);
  for (;;) {
    out.clear();
    std::stringstream s(read_file(path));
    std::string line;
    while (std::getline(s, line)) {
      AllocSnapshot a;
      if (std::sscanf(line.c_str(), "main=%ld other=%ld", &a.main, &a.other) == 2) out.push_back(a);
    }
    if (out.size() >= lines) return true;
    if (mono_ns() > end) return false;
    sleep_s(0.005);
  }
}

}  // namespace hdrac::bench
