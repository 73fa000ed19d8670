// LCM's UDP multicast wire format (udpm, version 2), how LCM 1.5 cuts a message into it, and hdrac's rule for
// reassembling it: the one place they are written. UdpmSender frames with them, UdpmReceiver parses and
// reassembles with them, the receive socket's filter matches on them, and the C API (udpm_c.h) hands them to
// Python (tools/hdrac_tools/busrecv.py).
//
// Every datagram starts with a magic and the message's sequence number, big-endian, 32 bits each.
// "LC02": a whole message: the header, the channel NUL-terminated, then the payload.
// "LC03": one fragment of a larger message: the header, the message's size and this fragment's offset in
// the payload (32 bits each), its number and the number of fragments (16 bits each); fragment 0 carries
// the channel NUL-terminated before its part of the payload.
#pragma once

#include <cstdint>

namespace hdrac::common {

inline constexpr uint32_t kUdpmMagicShort = 0x4c433032u;     // "LC02"
inline constexpr uint32_t kUdpmMagicFragment = 0x4c433033u;  // "LC03"
inline constexpr int kUdpmMagicAt = 0, kUdpmSeqAt = 4;
inline constexpr int kUdpmShortHeader = 8;
inline constexpr int kUdpmSizeAt = 8, kUdpmOffsetAt = 12, kUdpmNumberAt = 16, kUdpmCountAt = 18;
inline constexpr int kUdpmFragmentHeader = 20;
inline constexpr int kUdpmMaxChannel = 63;  // LCM's limit, without the NUL
inline constexpr int kUdpmMaxDatagram = 65536;

// Sending, as LCM 1.5's lcm_udpm_publish on Linux: a message whose channel, NUL and payload take at most
// kUdpmShortMaxPayload bytes goes whole; a larger one in ceil((channel + 1 + size) / kUdpmFragmentPayload)
// fragments (at most kUdpmMaxFragments), each carrying kUdpmFragmentPayload bytes of channel, NUL and payload
// but the last; fragment 0 carries the channel, NUL and the first kUdpmFragmentPayload - channel - 1 payload
// bytes, fragment k > 0 the payload from its offset on. The size field is the payload's size (without the
// channel). Every message, whole or fragmented, takes the sender's next sequence number, from 0.
inline constexpr int kUdpmShortMaxPayload = 65499;
inline constexpr int kUdpmFragmentPayload = 65487;
inline constexpr int kUdpmMaxFragments = 65535;

// Reassembly: a partial message is keyed by (sender address, sender port, sequence number), as LCM's own
// receiver keys it, in a pool of kUdpmSlots; a sender holds at most kUdpmSlotsPerSender of them (its next
// message takes its own least recently used one), so one sender's garbage cannot abandon another sender's
// message; otherwise a new message takes a free slot, else the pool's least recently used one.
inline constexpr int kUdpmSlots = 4, kUdpmSlotsPerSender = 2;

}  // namespace hdrac::common
