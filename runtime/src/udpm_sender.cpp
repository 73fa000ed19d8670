#include "hdrac/runtime/udpm_sender.hpp"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <stdexcept>

namespace hdrac::common {
namespace {

void put32(uint8_t* p, uint32_t v) {
  p[0] = uint8_t(v >> 24);
  p[1] = uint8_t(v >> 16);
  p[2] = uint8_t(v >> 8);
  p[3] = uint8_t(v);
}
void put16(uint8_t* p, uint16_t v) {
  p[0] = uint8_t(v >> 8);
  p[1] = uint8_t(v);
}

}  // namespace

int udpm_datagram_count(int channel_len, int size) {
  if (channel_len < 1 || channel_len > kUdpmMaxChannel || size < 0) return 0;
  const int64_t payload = int64_t(channel_len) + 1 + size;
  if (payload <= kUdpmShortMaxPayload) return 1;
  const int64_t n = (payload + kUdpmFragmentPayload - 1) / kUdpmFragmentPayload;
  return n > kUdpmMaxFragments ? 0 : int(n);
}

int udpm_datagram(uint32_t seq, const char* channel, int channel_len, const uint8_t* data, int size, int number,
                  uint8_t* header, iovec parts[3]) {
  const int count = udpm_datagram_count(channel_len, size);
  if (count == 0 || number < 0 || number >= count) return 0;
  uint8_t* d = const_cast<uint8_t*>(data);
  char* ch = const_cast<char*>(channel);
  if (count == 1) {
    put32(header + kUdpmMagicAt, kUdpmMagicShort);
    put32(header + kUdpmSeqAt, seq);
    parts[0] = {header, size_t(kUdpmShortHeader)};
    parts[1] = {ch, size_t(channel_len) + 1};
    parts[2] = {d, size_t(size)};
    return 3;
  }
  const int first = kUdpmFragmentPayload - channel_len - 1;  // payload bytes in fragment 0
  const int offset = number == 0 ? 0 : first + (number - 1) * kUdpmFragmentPayload;
  const int len = number == 0 ? first : std::min(kUdpmFragmentPayload, size - offset);
  put32(header + kUdpmMagicAt, kUdpmMagicFragment);
  put32(header + kUdpmSeqAt, seq);
  put32(header + kUdpmSizeAt, uint32_t(size));
  put32(header + kUdpmOffsetAt, uint32_t(offset));
  put16(header + kUdpmNumberAt, uint16_t(number));
  put16(header + kUdpmCountAt, uint16_t(count));
  parts[0] = {header, size_t(kUdpmFragmentHeader)};
  if (number == 0) {
    parts[1] = {ch, size_t(channel_len) + 1};
    parts[2] = {d, size_t(len)};
    return 3;
  }
  parts[1] = {d + offset, size_t(len)};
  return 2;
}

UdpmSender::UdpmSender(const UdpmEndpoint& ep) : group_(ep.group), group_port_(ep.port) {
  const auto fail = [&](const char* what) {
    const std::string msg = std::string("LCM send socket: ") + what + ": " + std::strerror(errno);
    if (fd_ >= 0) close(fd_);
    fd_ = -1;
    throw std::runtime_error(msg);
  };
  fd_ = socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  if (fd_ < 0) fail("socket");
  sockaddr_in dest{};
  dest.sin_family = AF_INET;
  dest.sin_addr.s_addr = htonl(group_);
  dest.sin_port = htons(group_port_);
  {  // LCM's check that the group has a route, on a socket of its own
    const int probe = socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
    const bool routed = probe >= 0 && connect(probe, reinterpret_cast<sockaddr*>(&dest), sizeof dest) == 0;
    const int e = errno;
    if (probe >= 0) close(probe);
    errno = e;
    if (!routed) fail("no route to the group (ip route add 224.0.0.0/4 dev lo, or tests/netns-run)");
  }
  const int ttl = ep.ttl, loop = 1;
  if (setsockopt(fd_, IPPROTO_IP, IP_MULTICAST_TTL, &ttl, sizeof ttl) != 0) fail("IP_MULTICAST_TTL");
  if (setsockopt(fd_, IPPROTO_IP, IP_MULTICAST_LOOP, &loop, sizeof loop) != 0) fail("IP_MULTICAST_LOOP");
  sockaddr_in any{};
  any.sin_family = AF_INET;
  any.sin_addr.s_addr = htonl(INADDR_ANY);
  any.sin_port = 0;
  if (bind(fd_, reinterpret_cast<sockaddr*>(&any), sizeof any) != 0) fail("bind");
  socklen_t n = sizeof any;
  if (getsockname(fd_, reinterpret_cast<sockaddr*>(&any), &n) != 0) fail("getsockname");
  port_ = ntohs(any.sin_port);
}

UdpmSender::~UdpmSender() {
  if (fd_ >= 0) close(fd_);
}

bool UdpmSender::send(const iovec* parts, int n) {
  sockaddr_in dest{};
  dest.sin_family = AF_INET;
  dest.sin_addr.s_addr = htonl(group_);
  dest.sin_port = htons(group_port_);
  msghdr m{};
  m.msg_name = &dest;
  m.msg_namelen = sizeof dest;
  m.msg_iov = const_cast<iovec*>(parts);
  m.msg_iovlen = size_t(n);
  size_t want = 0;
  for (int i = 0; i < n; ++i) want += parts[i].iov_len;
  ssize_t rc;
  do rc = sendmsg(fd_, &m, 0);
  while (rc < 0 && errno == EINTR);
  if (rc != ssize_t(want)) return false;
  ++datagrams_;
  return true;
}

bool UdpmSender::publish(const std::string& channel, const void* data, int size) {
  const int count = udpm_datagram_count(int(channel.size()), size);
  if (count == 0) {
    ++errors_;
    return false;
  }
  const uint32_t seq = take_seq();
  uint8_t header[kUdpmFragmentHeader];
  iovec parts[3];
  for (int k = 0; k < count; ++k) {
    const int n = udpm_datagram(seq, channel.c_str(), int(channel.size()), static_cast<const uint8_t*>(data), size, k,
                                header, parts);
    if (!send(parts, n)) {  // LCM stops at the first fragment not sent whole
      ++errors_;
      return false;
    }
  }
  ++messages_;
  return true;
}

bool UdpmSender::send_datagram(uint32_t seq, const std::string& channel, const void* data, int size, int number) {
  uint8_t header[kUdpmFragmentHeader];
  iovec parts[3];
  const int n = udpm_datagram(seq, channel.c_str(), int(channel.size()), static_cast<const uint8_t*>(data), size,
                              number, header, parts);
  return n > 0 && send(parts, n);
}

}  // namespace hdrac::common
