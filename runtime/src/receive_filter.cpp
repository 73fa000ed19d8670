#include "hdrac/runtime/receive_filter.hpp"

#include <arpa/inet.h>
#include <ifaddrs.h>
#include <linux/filter.h>
#include <netinet/in.h>
#include <sys/socket.h>

#include "hdrac/runtime/udpm_wire.hpp"

namespace hdrac::common {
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

bool attach_receive_filter(int recv_fd, uint16_t send_port, const std::vector<std::string>& channels) {
  if (recv_fd < 0 || send_port == 0) return false;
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
  // short message passes only when its channel is one of `channels`, byte for byte with the NUL; everything
  // else (fragments, anything the receiver would count as malformed) passes to the receiver, which
  // reassembles or counts it.
  constexpr uint32_t kUdp = 8, kChannelAt = kUdp + kUdpmShortHeader;
  Bpf b;
  const int ip = b.label(), chan = b.label(), accept = b.label(), drop = b.label();
  b.stmt(BPF_LD | BPF_H | BPF_ABS, 0);
  b.jeq(uint32_t(send_port), ip, chan);
  b.place(ip);
  b.stmt(BPF_LD | BPF_W | BPF_ABS, uint32_t(SKF_NET_OFF + 12));
  for (uint32_t a : local) b.jeq(a, drop, -1);
  b.place(chan);
  if (!channels.empty()) {
    int next = b.label();
    b.stmt(BPF_LD | BPF_W | BPF_ABS, kUdp + kUdpmMagicAt);
    b.jeq(kUdpmMagicShort, next, accept);
    for (const std::string& name : channels) {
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

}  // namespace hdrac::common
