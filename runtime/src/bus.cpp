#include "hdrac/runtime/bus.hpp"

#include <arpa/inet.h>
#include <ifaddrs.h>
#include <linux/filter.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>

#include "hdrac/runtime/clock.hpp"
#include "hdrac/runtime/shutdown.hpp"
#include "hdrac/runtime/udpm_receiver.hpp"
#include "hdrac/runtime/udpm_wire.hpp"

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

UdpmEndpoint endpoint_of(const std::string& url) {
  UdpmEndpoint ep;
  std::string err;
  if (!parse_udpm_url(url, ep, err)) throw BusError("cannot open LCM: " + err);
  return ep;
}

// The IPv4 datagram sockets open in this process, with their bound ports.
struct UdpSocket {
  int fd;
  uint16_t port;
};
std::vector<UdpSocket> udp_sockets() {
  std::vector<UdpSocket> out;
  for (int fd = 0; fd < 4096; ++fd) {
    int type = 0, domain = 0;
    socklen_t n = sizeof type;
    if (getsockopt(fd, SOL_SOCKET, SO_TYPE, &type, &n) != 0 || type != SOCK_DGRAM) continue;
    n = sizeof domain;
    if (getsockopt(fd, SOL_SOCKET, SO_DOMAIN, &domain, &n) != 0 || domain != AF_INET) continue;
    sockaddr_in a{};
    n = sizeof a;
    if (getsockname(fd, reinterpret_cast<sockaddr*>(&a), &n) != 0) continue;
    out.push_back({fd, ntohs(a.sin_port)});
  }
  return out;
}

}  // namespace

Bus::Bus(const std::string& url, const std::string& channel_prefix, int max_message_bytes)
    : url_(url.empty() ? kDefaultLcmUrl : url),
      prefix_(channel_prefix),
      endpoint_(endpoint_of(url_)),
      max_message_(max_message_bytes),
      tx_(size_t(max_message_bytes)) {
  for (const UdpSocket& u : udp_sockets()) sockets_before_.push_back(u.fd);
  lcm_ = lcm_create(url_.c_str());
  if (!lcm_) {
    throw BusError("cannot open LCM on " + url_ +
                   " (a bad URL, or no multicast route: ip route add 224.0.0.0/4 dev lo, or tests/netns-run)");
  }
}

Bus::~Bus() {
  if (lcm_) lcm_destroy(lcm_);
}

void Bus::subscribe(const std::string& name, MessageQueue& q) {
  if (!rx_) {
    try {
      rx_ = std::make_unique<UdpmReceiver>(endpoint_, max_message_, kRecvBatch, kRecvBufBytes);
    } catch (const std::runtime_error& e) {
      throw BusError(std::string("cannot open LCM on ") + url_ + ": " + e.what());
    }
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
  const int rx_fd = rx_ ? rx_->fd() : -1;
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
      const int read = rx_->receive(max_batch - handled, &Bus::deliver, this);
      handled += int(delivered_ - before);
      if (handled >= max_batch) return handled;
      if (read == 0 && handled > 0) return handled;
    } else if (rx_fd >= 0 && fds[0].revents) {
      return handled;  // error on the socket: let the caller decide
    }
  }
}

namespace {
// A classic BPF program with symbolic jump targets, resolved at the end.
struct Bpf {
  struct Ins {
    sock_filter f;
    int jt = -1, jf = -1;  // label numbers of a conditional jump, -1: the next instruction
  };
  std::vector<Ins> code;
  std::vector<int> at;  // label -> instruction index
  int label() {
    at.push_back(-1);
    return int(at.size()) - 1;
  }
  void place(int l) { at[size_t(l)] = int(code.size()); }
  void stmt(uint16_t op, uint32_t k) { code.push_back({BPF_STMT(op, k)}); }
  void jeq(uint32_t k, int jt, int jf) { code.push_back({BPF_JUMP(BPF_JMP | BPF_JEQ | BPF_K, k, 0, 0), jt, jf}); }
  // false when a jump is out of reach (255 instructions)
  bool resolve(std::vector<sock_filter>& out) {
    out.clear();
    for (size_t pc = 0; pc < code.size(); ++pc) {
      sock_filter f = code[pc].f;
      for (int which = 0; which < 2; ++which) {
        const int l = which ? code[pc].jf : code[pc].jt;
        if (l < 0) continue;
        const int off = at[size_t(l)] - int(pc) - 1;
        if (off < 0 || off > 255) return false;
        (which ? f.jf : f.jt) = uint8_t(off);
      }
      out.push_back(f);
    }
    return true;
  }
};
}  // namespace

bool Bus::filter_received() {
  if (!rx_ || rx_->fd() < 0) return false;
  const int recv_fd = rx_->fd();
  int send_port = -1, n_send = 0;
  for (const UdpSocket& u : udp_sockets()) {
    bool before = false;
    for (int fd : sockets_before_) before = before || fd == u.fd;
    if (before || u.fd == recv_fd) continue;
    if (u.port != 0) {
      send_port = u.port;
      ++n_send;
    }
  }
  if (n_send != 1) return false;
  std::vector<uint32_t> local;
  ifaddrs* ifs = nullptr;
  if (getifaddrs(&ifs) != 0) return false;
  for (ifaddrs* i = ifs; i; i = i->ifa_next)
    if (i->ifa_addr && i->ifa_addr->sa_family == AF_INET && local.size() < 32)
      local.push_back(ntohl(reinterpret_cast<const sockaddr_in*>(i->ifa_addr)->sin_addr.s_addr));
  freeifaddrs(ifs);
  // a datagram that loops back from an unbound send socket carries the source 0.0.0.0 (seen on lo): no
  // other host can send that either
  local.push_back(0);
  // The program sees the datagram from its UDP header (offset 0; the LCM packet at kUdp), the IP header at
  // SKF_NET_OFF. 1: drop when the source port is ours and the source address one of this host's. 2: an LCM
  // short message (udpm_wire.hpp) passes only when its channel is one of the subscriptions', byte for byte with
  // the NUL; everything else (fragments, anything the receiver would count as malformed) passes to the
  // receiver, which reassembles or counts it.
  constexpr uint32_t kUdp = 8, kChannelAt = kUdp + kUdpmShortHeader;
  Bpf b;
  const int ip = b.label(), chan = b.label(), accept = b.label(), drop = b.label();
  b.stmt(BPF_LD | BPF_H | BPF_ABS, 0);
  b.jeq(uint32_t(send_port), ip, chan);
  b.place(ip);
  b.stmt(BPF_LD | BPF_W | BPF_ABS, uint32_t(SKF_NET_OFF + 12));
  for (uint32_t a : local) b.jeq(a, drop, -1);
  b.place(chan);
  if (!subs_.empty()) {
    int next = b.label();
    b.stmt(BPF_LD | BPF_W | BPF_ABS, kUdp + kUdpmMagicAt);
    b.jeq(kUdpmMagicShort, next, accept);
    for (const Subscription& sub : subs_) {
      const std::string& name = sub.channel;
      b.place(next);
      next = b.label();
      const std::string bytes = name + '\0';
      size_t m = 0;
      for (; m + 4 <= bytes.size(); m += 4) {
        b.stmt(BPF_LD | BPF_W | BPF_ABS, uint32_t(kChannelAt + m));
        b.jeq(uint32_t(uint8_t(bytes[m])) << 24 | uint32_t(uint8_t(bytes[m + 1])) << 16 |
                  uint32_t(uint8_t(bytes[m + 2])) << 8 | uint32_t(uint8_t(bytes[m + 3])),
              -1, next);
      }
      if (m + 2 <= bytes.size()) {
        b.stmt(BPF_LD | BPF_H | BPF_ABS, uint32_t(kChannelAt + m));
        b.jeq(uint32_t(uint8_t(bytes[m])) << 8 | uint32_t(uint8_t(bytes[m + 1])), -1, next);
        m += 2;
      }
      if (m < bytes.size()) {
        b.stmt(BPF_LD | BPF_B | BPF_ABS, uint32_t(kChannelAt + m));
        b.jeq(uint32_t(uint8_t(bytes[m])), -1, next);
      }
      b.stmt(BPF_JMP | BPF_JA, 0);
      b.code.back().f.k = 0;
      b.code.back().jt = -2;  // patched below: an unconditional jump to accept
    }
    b.place(next);
    b.stmt(BPF_RET | BPF_K, 0);  // a short message on another channel
  }
  b.place(accept);
  b.stmt(BPF_RET | BPF_K, 0xFFFFFFFFu);
  b.place(drop);
  b.stmt(BPF_RET | BPF_K, 0);
  std::vector<sock_filter> f;
  // unconditional jumps carry their offset in k
  for (size_t pc = 0; pc < b.code.size(); ++pc)
    if (b.code[pc].jt == -2) {
      b.code[pc].jt = -1;
      b.code[pc].f.k = uint32_t(b.at[size_t(accept)] - int(pc) - 1);
    }
  if (!b.resolve(f)) return false;
  sock_fprog prog{uint16_t(f.size()), f.data()};
  return setsockopt(recv_fd, SOL_SOCKET, SO_ATTACH_FILTER, &prog, sizeof prog) == 0;
}

bool Bus::publish_raw(const std::string& full_channel, const void* data, int size) {
  if (lcm_publish(lcm_, full_channel.c_str(), data, unsigned(size)) != 0) {
    ++publish_errors_;
    return false;
  }
  return true;
}

}  // namespace hdrac::common
