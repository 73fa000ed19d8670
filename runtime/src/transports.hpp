// The transports open_transport() opens (transport.hpp).
#pragma once

#include <memory>
#include <string>

#include "hdrac/runtime/transport.hpp"

namespace hdrac::common {

std::unique_ptr<Transport> open_udpm_transport(const std::string& url, int max_message_bytes, int recv_batch,
                                               int default_recv_buf_bytes, int min_recv_buf_bytes);
std::unique_ptr<Transport> open_lcm_transport(const std::string& url, int default_recv_buf_bytes,
                                              int min_recv_buf_bytes);

}  // namespace hdrac::common
