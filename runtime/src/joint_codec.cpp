#include "hdrac/runtime/joint_codec.hpp"

namespace hdrac::common {

const char* to_string(DecodeResult r) {
  switch (r) {
    case DecodeResult::Ok: return "ok";
    case DecodeResult::Undecodable: return "undecodable";
    case DecodeResult::WrongNumJoints: return "wrong num_joints";
  }
  return "?";
}

bool peek_i32(const Received& rx, int offset, int32_t& out) {
  if (offset < 0 || rx.size < offset + 4) return false;
  uint32_t v = 0;
  for (int i = 0; i < 4; ++i) v = (v << 8) | rx.data[offset + i];
  out = int32_t(v);
  return true;
}

void prepare(hdrac::joint_state_t& m, int n) {
  m.num_joints = n;
  m.position.reserve(size_t(n));
  m.velocity.reserve(size_t(n));
  m.torque_applied.reserve(size_t(n));
  m.position.assign(size_t(n), 0.0);
  m.velocity.assign(size_t(n), 0.0);
  m.torque_applied.assign(size_t(n), 0.0);
}

void prepare(hdrac::joint_torque_t& m, int n) {
  m.num_joints = n;
  m.torque.reserve(size_t(n));
  m.torque.assign(size_t(n), 0.0);
}

void prepare(hdrac::controller_status_t& m, int n) {
  m.num_joints = n;
  m.qdd_command.assign(size_t(n), 0.0);
  m.torque_command.assign(size_t(n), 0.0);
}

bool peek_i64(const Received& rx, int offset, int64_t& out) {
  if (offset < 0 || rx.size < offset + 8) return false;
  uint64_t v = 0;
  for (int i = 0; i < 8; ++i) v = (v << 8) | rx.data[offset + i];
  out = int64_t(v);
  return true;
}

namespace {

// Both types start with the fingerprint (8 bytes), utime (8), a seq field (8) and num_joints (4).
constexpr int kNumJointsOffset = 24;

template <class T>
DecodeResult decode_checked(const Received& rx, int expected, T& out) {
  int64_t hash = 0;
  int32_t n = 0;
  if (!peek_i64(rx, 0, hash) || hash != T::getHash() || !peek_i32(rx, kNumJointsOffset, n))
    return DecodeResult::Undecodable;
  if (n != expected) return DecodeResult::WrongNumJoints;
  if (out.decode(rx.data, 0, rx.size) != rx.size) return DecodeResult::Undecodable;  // short, or trailing bytes
  return DecodeResult::Ok;
}

// `count` strings from `offset` on (an int32 length that counts the terminating NUL, then the bytes): true
// when each length is at least 1 and within the packet; `end` is the offset after the last one.
bool strings_fit(const Received& rx, int offset, int count, int& end) {
  for (int i = 0; i < count; ++i) {
    int32_t len = 0;
    if (!peek_i32(rx, offset, len) || len < 1 || len > rx.size - offset - 4) return false;
    offset += 4 + len;
  }
  end = offset;
  return true;
}

// T's fingerprint, then `strings` strings from `offset` on; `end`: the offset after them.
template <class T>
bool fingerprint_and_strings(const Received& rx, int offset, int strings, int& end) {
  int64_t hash = 0;
  return peek_i64(rx, 0, hash) && hash == T::getHash() && strings_fit(rx, offset, strings, end);
}
}  // namespace

DecodeResult decode_config(const Received& rx, hdrac::config_t& out) {
  // fingerprint, utime, then source and text
  int end = 0;
  if (!fingerprint_and_strings<hdrac::config_t>(rx, 16, 2, end) || out.decode(rx.data, 0, rx.size) != rx.size)
    return DecodeResult::Undecodable;
  return DecodeResult::Ok;
}

DecodeResult decode_controller_status(const Received& rx, int expected, hdrac::controller_status_t& out) {
  // fingerprint, utime, state_seq, the five names (scheme, variant, damping, task, limits), num_joints
  int end = 0;
  int32_t n = 0;
  if (!fingerprint_and_strings<hdrac::controller_status_t>(rx, 24, 5, end) || !peek_i32(rx, end, n))
    return DecodeResult::Undecodable;
  if (n != expected) return DecodeResult::WrongNumJoints;
  if (out.decode(rx.data, 0, rx.size) != rx.size) return DecodeResult::Undecodable;
  return DecodeResult::Ok;
}

DecodeResult decode_plant_status(const Received& rx, hdrac::plant_status_t& out) {
  // fingerprint, utime, seq, then mode
  int end = 0;
  if (!fingerprint_and_strings<hdrac::plant_status_t>(rx, 24, 1, end) || out.decode(rx.data, 0, rx.size) != rx.size)
    return DecodeResult::Undecodable;
  return DecodeResult::Ok;
}

DecodeResult decode_joint_state(const Received& rx, int expected, hdrac::joint_state_t& out) {
  return decode_checked(rx, expected, out);
}
DecodeResult decode_joint_torque(const Received& rx, int expected, hdrac::joint_torque_t& out) {
  return decode_checked(rx, expected, out);
}

}  // namespace hdrac::common
