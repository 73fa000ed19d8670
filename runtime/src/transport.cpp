#include "hdrac/runtime/transport.hpp"

#include <stdexcept>

#include "transports.hpp"

namespace hdrac::common {

const char* to_string(TransportKind k) {
  switch (k) {
    case TransportKind::Udpm: return "udpm";
    case TransportKind::Lcm: return "lcm";
    case TransportKind::Memory: return "memory";
  }
  return "?";
}

bool parse_transport(const std::string& name, TransportKind& out) {
  if (name == "udpm") out = TransportKind::Udpm;
  else if (name == "lcm") out = TransportKind::Lcm;
  else return false;
  return true;
}

std::unique_ptr<Transport> open_transport(TransportKind kind, const std::string& url, int max_message_bytes,
                                          int recv_batch, int default_recv_buf_bytes, int min_recv_buf_bytes) {
  if (kind == TransportKind::Lcm) return open_lcm_transport(url, default_recv_buf_bytes, min_recv_buf_bytes);
  if (kind == TransportKind::Memory) throw std::runtime_error("the memory transport opens on a MemoryBus (memory_transport.hpp)");
  return open_udpm_transport(url, max_message_bytes, recv_batch, default_recv_buf_bytes, min_recv_buf_bytes);
}

}  // namespace hdrac::common
