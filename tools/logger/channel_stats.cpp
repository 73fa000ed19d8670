#include "channel_stats.hpp"

#include <hdrac/channels.hpp>
#include <hdrac/controller_status_t.hpp>
#include <hdrac/controller_timing_t.hpp>
#include <hdrac/joint_state_t.hpp>
#include <hdrac/joint_torque_t.hpp>
#include <hdrac/plant_status_t.hpp>

#include <cstdint>
#include <cstring>

namespace hdrac::logger {
namespace {

const SeqChannel kChannels[kSeqChannels] = {
    {channels::kState, joint_state_t::getHash(), "seq"},
    {channels::kPlantStatus, plant_status_t::getHash(), "seq"},
    {channels::kCommand, joint_torque_t::getHash(), "state_seq"},
    {channels::kStatus, controller_status_t::getHash(), "state_seq"},
    {channels::kTiming, controller_timing_t::getHash(), "state_seq"},
};

int64_t be64(const uint8_t* p) {
  uint64_t v = 0;
  for (int i = 0; i < 8; ++i) v = (v << 8) | p[i];
  return int64_t(v);
}
int32_t be32(const uint8_t* p) { return int32_t(uint32_t(p[0]) << 24 | uint32_t(p[1]) << 16 | uint32_t(p[2]) << 8 | p[3]); }

}  // namespace

const SeqChannel& seq_channel(int index) { return kChannels[index]; }

int seq_channel_index(const char* channel, size_t len) {
  for (int i = 0; i < kSeqChannels; ++i) {
    const size_t n = std::strlen(kChannels[i].name);
    if (len >= n && std::memcmp(channel + len - n, kChannels[i].name, n) == 0) return i;
  }
  return -1;
}

ChannelStats::Event ChannelStats::add(const uint8_t* data, uint32_t size, int64_t& prev, int64_t& seq) {
  ++messages;
  bytes += size;
  if (kind < 0) return Event::None;
  if (size < 24 || be64(data) != kChannels[kind].fingerprint) {
    ++undecodable;
    return Event::Undecodable;
  }
  seq = be64(data + 16);
  if (kind == 0 && size >= 32) {  // joint_state_t: flags follow num_joints and three arrays of doubles
    const int32_t nj = be32(data + 24);
    const uint64_t at = 28 + 24 * uint64_t(nj >= 0 ? nj : 0);
    if (nj >= 0 && at + 4 <= size && (be32(data + at) & joint_state_t::FLAG_RESEND)) ++resends;
  }
  last_seq = seq;
  prev = high;
  if (!have) {
    have = true;
    first_seq = high = seq;
    return Event::None;
  }
  // Judged against the highest counter so far, so that one stray low value (hostile or foreign traffic)
  // does not make the next genuine message look like a gap; 0 after more is a restarted publisher.
  if (uint64_t(seq) == uint64_t(high) + 1) {
    high = seq;
    return Event::None;
  }
  if (seq == high) {
    ++repeats;
    return Event::Repeat;
  }
  if (seq == 0) {
    ++restarts;
    high = 0;
    return Event::Restart;
  }
  if (seq < high) {
    ++out_of_order;
    return Event::OutOfOrder;
  }
  ++gaps;
  const uint64_t skipped = uint64_t(seq) - uint64_t(high) - 1;
  missing = skipped > uint64_t(INT64_MAX - missing) ? INT64_MAX : missing + int64_t(skipped);
  high = seq;
  return Event::Gap;
}

}  // namespace hdrac::logger
