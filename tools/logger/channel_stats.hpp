// What hdrac-logger counts per channel: messages and bytes written, and on the hdrac channels that carry a
// sample counter the gaps and repeats in it. Those channels (any prefix) and their counter:
//   HDRAC_STATE, HDRAC_PLANT_STATUS            seq        (the plant: +1 per state; a lockstep resend repeats it)
//   HDRAC_COMMAND, HDRAC_STATUS, HDRAC_TIMING  state_seq  (the state answered: in real time the controller
//                                                          answers only the newest, so a gap there may be a
//                                                          state it skipped; a stale report repeats it)
// Every one of these types starts with int64 utime and then the int64 counter, so the counter is read at
// bytes 16..23 of the payload (after the 8-byte fingerprint), big-endian, once the fingerprint matches.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>

namespace hdrac::logger {

struct SeqChannel {
  const char* name;     // without prefix
  int64_t fingerprint;  // of the lcm type (generated getHash())
  const char* field;    // "seq" or "state_seq"
};
constexpr int kSeqChannels = 5;
const SeqChannel& seq_channel(int index);  // 0, 1: the plant's channels; 2..4: the controller's
// The index of the seq channel `channel` names (PREFIX + one of the names above, any prefix), else -1.
int seq_channel_index(const char* channel, size_t len);

struct ChannelStats {
  enum class Event { None, Gap, Repeat, OutOfOrder, Restart, Undecodable };

  std::string name;
  int kind = -1;  // seq_channel_index, -1: no counter
  int64_t messages = 0, bytes = 0;
  // kind >= 0
  bool have = false;
  int64_t first_seq = 0, last_seq = 0;  // the first and the last counter logged
  int64_t high = 0;          // the highest counter since the start (or the last restart)
  int64_t gaps = 0;          // places where the counter jumped more than one above the highest so far
  int64_t missing = 0;       // the values skipped there
  int64_t repeats = 0;       // the counter equal to the highest so far
  int64_t out_of_order = 0;  // the counter below the highest so far, not 0 (stray or foreign traffic)
  int64_t restarts = 0;      // the counter back to 0 (a restarted publisher): counting starts again
  int64_t undecodable = 0;   // too short, or another type's fingerprint: not counted in the sequence
  int64_t resends = 0;       // HDRAC_STATE with FLAG_RESEND (also counted in repeats)

  // Counts one message. For a counter event, `prev` (the highest before) and `seq` say where it was.
  Event add(const uint8_t* data, uint32_t size, int64_t& prev, int64_t& seq);
};

}  // namespace hdrac::logger
