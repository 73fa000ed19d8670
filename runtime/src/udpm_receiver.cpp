#include "hdrac/runtime/udpm_receiver.hpp"

#include <arpa/inet.h>
#include <linux/sock_diag.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <stdexcept>

namespace hdrac::common {
namespace {

constexpr int kMaxDatagram = kUdpmMaxDatagram;
constexpr int kControlBytes = 128;

uint32_t be32(const uint8_t* p) { return uint32_t(p[0]) << 24 | uint32_t(p[1]) << 16 | uint32_t(p[2]) << 8 | p[3]; }
uint16_t be16(const uint8_t* p) { return uint16_t(p[0] << 8 | p[1]); }

// The length of the NUL-terminated channel at p (at most n bytes to look at), or -1. A channel is printable
// ASCII without spaces (as every hdrac channel, and the rule of tools/hdrac_tools/busrecv.py): other bytes
// would make the log's channel names text that the log tools cannot read.
int channel_length(const uint8_t* p, int n) {
  const int lim = std::min(n, kUdpmMaxChannel + 1);
  for (int i = 0; i < lim; ++i) {
    if (p[i] == 0) return i > 0 ? i : -1;
    if (p[i] < 0x21 || p[i] > 0x7e) return -1;
  }
  return -1;
}

}  // namespace

bool parse_udpm_url(const std::string& url, UdpmEndpoint& out, std::string& err) {
  out = UdpmEndpoint();
  if (url.rfind("udpm://", 0) != 0) {
    err = "'" + url + "' is not a udpm:// URL (hdrac's daemons speak LCM's UDP multicast only)";
    return false;
  }
  const std::string rest = url.substr(7);
  const size_t q = rest.find('?');
  const std::string hostport = rest.substr(0, q);
  const size_t colon = hostport.find(':');
  const std::string host = hostport.substr(0, colon);
  in_addr a{};
  if (inet_pton(AF_INET, host.c_str(), &a) != 1) {
    err = "'" + url + "': '" + host + "' is not an IPv4 address";
    return false;
  }
  out.group = ntohl(a.s_addr);
  if ((out.group >> 28) != 0xE) {
    err = "'" + url + "': " + host + " is not a multicast group (224.0.0.0/4)";
    return false;
  }
  if (colon != std::string::npos) {
    char* end = nullptr;
    const long p = std::strtol(hostport.c_str() + colon + 1, &end, 10);
    if (*end || p <= 0 || p > 65535) {
      err = "'" + url + "': bad port";
      return false;
    }
    out.port = uint16_t(p);
  }
  if (q == std::string::npos) return true;
  size_t at = q + 1;
  while (at <= rest.size()) {
    size_t amp = rest.find('&', at);
    if (amp == std::string::npos) amp = rest.size();
    const std::string kv = rest.substr(at, amp - at);
    const size_t eq = kv.find('=');
    const std::string k = kv.substr(0, eq), v = eq == std::string::npos ? "" : kv.substr(eq + 1);
    char* end = nullptr;
    const long n = std::strtol(v.c_str(), &end, 10);
    if (k == "ttl" || k == "recv_buf_size") {
      if (v.empty() || *end || n < 0 || n > (k == "ttl" ? 255 : (1L << 30))) {
        err = "'" + url + "': bad " + k;
        return false;
      }
      (k == "ttl" ? out.ttl : out.recv_buf_bytes) = int(n);
    }
    at = amp + 1;
  }
  return true;
}

UdpmReceiver::UdpmReceiver(const UdpmEndpoint& ep, int max_message_bytes, int batch, int default_recv_buf_bytes,
                           bool open_socket)
    : max_message_(std::max(max_message_bytes, 1)), batch_(std::max(batch, 1)) {
  buffers_.resize(size_t(batch_) * kMaxDatagram);
  control_.resize(size_t(batch_) * kControlBytes);
  headers_.resize(size_t(batch_) * (sizeof(mmsghdr) + sizeof(iovec) + sizeof(sockaddr_in)));
  slots_.resize(kUdpmSlots);
  for (Slot& s : slots_) {
    s.data.resize(size_t(max_message_));
    s.seen.resize(65536 / 8);
  }
  if (!open_socket) return;
  const auto fail = [&](const char* what) {
    const std::string msg = std::string("LCM receive socket: ") + what + ": " + std::strerror(errno);
    if (fd_ >= 0) close(fd_);
    fd_ = -1;
    throw std::runtime_error(msg);
  };
  fd_ = socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC | SOCK_NONBLOCK, 0);
  if (fd_ < 0) fail("socket");
  const int one = 1;
  if (setsockopt(fd_, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one) != 0) fail("SO_REUSEADDR");
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_ANY);
  addr.sin_port = htons(ep.port);
  if (bind(fd_, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0) fail("bind");
  ip_mreq mr{};
  mr.imr_multiaddr.s_addr = htonl(ep.group);
  mr.imr_interface.s_addr = htonl(INADDR_ANY);
  if (setsockopt(fd_, IPPROTO_IP, IP_ADD_MEMBERSHIP, &mr, sizeof mr) != 0)
    fail("joining the group (no multicast route? ip route add 224.0.0.0/4 dev lo, or tests/netns-run)");
  recv_buf_bytes_ = set_receive_buffer(fd_, ep.recv_buf_bytes > 0 ? ep.recv_buf_bytes : default_recv_buf_bytes);
  setsockopt(fd_, SOL_SOCKET, SO_TIMESTAMP, &one, sizeof one);
  port_ = ep.port;
}

int set_receive_buffer(int fd, int bytes) {
  if (bytes > 0 && setsockopt(fd, SOL_SOCKET, SO_RCVBUFFORCE, &bytes, sizeof bytes) != 0)
    setsockopt(fd, SOL_SOCKET, SO_RCVBUF, &bytes, sizeof bytes);
  int granted = 0;
  socklen_t len = sizeof granted;
  getsockopt(fd, SOL_SOCKET, SO_RCVBUF, &granted, &len);
  return granted;
}

int64_t socket_drops(int fd) {
  uint32_t info[SK_MEMINFO_VARS] = {};
  socklen_t len = sizeof info;
  if (fd < 0 || getsockopt(fd, SOL_SOCKET, SO_MEMINFO, info, &len) != 0 || len <= SK_MEMINFO_DROPS * sizeof(uint32_t))
    return 0;
  return info[SK_MEMINFO_DROPS];
}

int64_t UdpmReceiver::kernel_drops() const { return socket_drops(fd_); }

UdpmReceiver::~UdpmReceiver() {
  if (fd_ >= 0) close(fd_);
}

int UdpmReceiver::receive(int max_datagrams, LcmSink sink, void* user) {
  if (fd_ < 0) return 0;
  auto* mm = reinterpret_cast<mmsghdr*>(headers_.data());
  auto* iov = reinterpret_cast<iovec*>(headers_.data() + size_t(batch_) * sizeof(mmsghdr));
  auto* from = reinterpret_cast<sockaddr_in*>(headers_.data() + size_t(batch_) * (sizeof(mmsghdr) + sizeof(iovec)));
  int total = 0;
  while (total < max_datagrams) {
    const int want = std::min(batch_, max_datagrams - total);
    for (int i = 0; i < want; ++i) {
      iov[i].iov_base = &buffers_[size_t(i) * kMaxDatagram];
      iov[i].iov_len = kMaxDatagram;
      mm[i].msg_hdr = msghdr{};
      mm[i].msg_hdr.msg_name = &from[i];
      mm[i].msg_hdr.msg_namelen = sizeof(sockaddr_in);
      mm[i].msg_hdr.msg_iov = &iov[i];
      mm[i].msg_hdr.msg_iovlen = 1;
      mm[i].msg_hdr.msg_control = &control_[size_t(i) * kControlBytes];
      mm[i].msg_hdr.msg_controllen = kControlBytes;
      mm[i].msg_len = 0;
    }
    const int n = recvmmsg(fd_, mm, unsigned(want), MSG_DONTWAIT, nullptr);
    if (n <= 0) break;  // EAGAIN: nothing more; an error: the caller's poll sees it
    for (int i = 0; i < n; ++i) {
      int64_t utime = 0;
      for (cmsghdr* c = CMSG_FIRSTHDR(&mm[i].msg_hdr); c; c = CMSG_NXTHDR(&mm[i].msg_hdr, c)) {
        if (c->cmsg_level != SOL_SOCKET) continue;
        if (c->cmsg_type == SCM_TIMESTAMP) {
          timeval tv;
          std::memcpy(&tv, CMSG_DATA(c), sizeof tv);
          utime = int64_t(tv.tv_sec) * 1'000'000 + tv.tv_usec;
        }
      }
      if (utime == 0) {
        timespec ts;
        clock_gettime(CLOCK_REALTIME, &ts);
        utime = int64_t(ts.tv_sec) * 1'000'000 + ts.tv_nsec / 1000;
      }
      if (mm[i].msg_hdr.msg_flags & MSG_TRUNC) {
        ++c_.datagrams;
        ++c_.malformed;
        continue;
      }
      feed(&buffers_[size_t(i) * kMaxDatagram], int(mm[i].msg_len), ntohl(from[i].sin_addr.s_addr),
           ntohs(from[i].sin_port), utime, sink, user);
    }
    total += n;
    if (n < want) break;
  }
  return total;
}

UdpmReceiver::Slot& UdpmReceiver::take_slot(uint64_t sender) {
  Slot* own = nullptr;  // the sender's least recently used open message
  int owned = 0;
  for (Slot& s : slots_)
    if (s.busy && s.sender == sender) {
      ++owned;
      if (!own || s.last_use < own->last_use) own = &s;
    }
  Slot* slot = nullptr;
  if (owned >= kUdpmSlotsPerSender) {
    slot = own;
  } else {
    for (Slot& s : slots_)  // a free slot, else the least recently used one
      if (!slot || (slot->busy && !s.busy) || (slot->busy == s.busy && s.last_use < slot->last_use)) slot = &s;
  }
  if (slot->busy) {
    ++c_.evicted;
    if (!slot->too_large) {
      ++c_.fragments_lost;
      c_.fragments_dropped += slot->got;
    }
    slot->busy = false;
  }
  return *slot;
}

int UdpmReceiver::feed(const uint8_t* d, int n, uint32_t sender_addr, uint16_t sender_port, int64_t recv_utime,
                       LcmSink sink, void* user) {
  ++c_.datagrams;
  if (n < kUdpmShortHeader) {
    ++c_.malformed;
    return 0;
  }
  const uint32_t magic = be32(d);
  if (magic == kUdpmMagicShort) {
    const int cl = channel_length(d + kUdpmShortHeader, n - kUdpmShortHeader);
    if (cl < 0) {
      ++c_.malformed;
      return 0;
    }
    const int size = n - kUdpmShortHeader - cl - 1;
    if (size > max_message_) {
      ++c_.oversize;
      return 0;
    }
    LcmMessage m;
    m.channel = reinterpret_cast<const char*>(d + kUdpmShortHeader);
    m.channel_len = cl;
    m.data = d + kUdpmShortHeader + cl + 1;
    m.size = size;
    m.recv_utime = recv_utime;
    ++c_.messages;
    sink(user, m);
    return 1;
  }
  if (magic != kUdpmMagicFragment || n < kUdpmFragmentHeader) {
    ++c_.malformed;
    return 0;
  }
  const uint32_t seq = be32(d + kUdpmSeqAt), size = be32(d + kUdpmSizeAt), offset = be32(d + kUdpmOffsetAt);
  const uint16_t no = be16(d + kUdpmNumberAt), count = be16(d + kUdpmCountAt);
  const uint8_t* p = d + kUdpmFragmentHeader;
  int len = n - kUdpmFragmentHeader;
  // more fragments than bytes: no sender cuts a message so (the form of garbage headers), and it takes no slot
  if (count == 0 || no >= count || size == 0 || count > size) {
    ++c_.malformed;
    return 0;
  }
  const uint64_t sender = uint64_t(sender_addr) << 16 | sender_port;
  Slot* slot = nullptr;
  for (Slot& s : slots_)
    if (s.busy && s.sender == sender && s.seq == seq) slot = &s;
  if (slot && slot->too_large) {
    // A message too large to reassemble is lost (oversize) once a second fragment of it (another number, the
    // same size and count) shows that it exists: one datagram claiming a huge size, the form of garbage
    // headers, stays a malformed datagram, however often it is repeated.
    if (size != slot->size || count != slot->fragments) {
      ++c_.malformed;
    } else if (no != slot->first_fragment && !slot->oversize_counted) {
      ++c_.oversize;
      slot->oversize_counted = true;
    }
    return 0;
  }
  if (!slot) {
    const bool too_large = size > uint32_t(max_message_);
    if (too_large) ++c_.malformed;  // until a second fragment confirms it
    slot = &take_slot(sender);
    slot->busy = true;
    slot->sender = sender;
    slot->seq = seq;
    slot->size = size;
    slot->fragments = count;
    slot->too_large = too_large;
    slot->oversize_counted = false;
    slot->first_fragment = no;
    if (too_large) {
      slot->last_use = ++use_;
      return 0;
    }
    slot->got = 0;
    slot->received_bytes = 0;
    slot->channel_len = -1;
    std::memset(slot->seen.data(), 0, (size_t(count) + 7) / 8);
  }
  slot->last_use = ++use_;
  if (slot->size != size || slot->fragments != count) {
    ++c_.malformed;
    return 0;
  }
  if (no == 0) {
    const int cl = channel_length(p, len);
    if (cl < 0) {
      ++c_.malformed;
      if (slot->got > 0) {  // the message it belongs to can no longer complete
        ++c_.fragments_lost;
        c_.fragments_dropped += slot->got;
      }
      slot->busy = false;
      return 0;
    }
    std::memcpy(slot->channel, p, size_t(cl) + 1);
    slot->channel_len = cl;
    p += cl + 1;
    len -= cl + 1;
  }
  if (uint64_t(offset) + uint64_t(len) > size) {
    ++c_.malformed;
    if (slot->got == 0) slot->busy = false;  // a slot opened by this datagram alone
    return 0;
  }
  const uint8_t bit = uint8_t(1u << (no & 7));
  if (slot->seen[no >> 3] & bit) {
    ++c_.duplicates;
    return 0;
  }
  slot->seen[no >> 3] |= bit;
  std::memcpy(slot->data.data() + offset, p, size_t(len));
  slot->received_bytes += uint32_t(len);
  if (++slot->got < slot->fragments) return 0;
  slot->busy = false;
  if (slot->channel_len < 0 || slot->received_bytes != slot->size) {
    ++c_.malformed;
    return 0;
  }
  LcmMessage m;
  m.channel = slot->channel;
  m.channel_len = slot->channel_len;
  m.data = slot->data.data();
  m.size = int(slot->size);
  m.recv_utime = recv_utime;
  ++c_.messages;
  sink(user, m);
  return 1;
}

}  // namespace hdrac::common
