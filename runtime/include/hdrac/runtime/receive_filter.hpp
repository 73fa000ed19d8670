// A classic BPF socket filter for a udpm receive socket: the kernel drops (1) the datagrams whose source is
// the local send socket bound to `send_port` (that port and one of this host's addresses) and (2) the whole
// LCM messages ("LC02", udpm_wire.hpp) on channels not in `channels`; fragments, and anything the receiver
// would count as malformed, pass. With `channels` empty only (1) applies. Setup only: it allocates.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace hdrac::common {

// False, with nothing attached, when the program cannot be built or the kernel refuses it.
bool attach_receive_filter(int recv_fd, uint16_t send_port, const std::vector<std::string>& channels);

}  // namespace hdrac::common
