// Safe decoding of hdrac's joint messages from raw packets (bus.hpp).
//
// lcm-gen's C++ decoders resize each std::vector to the array length read from the packet before they
// check that the packet holds that many bytes, so a hostile num_joints of 2^31 would allocate 16 GiB.
// These functions read the fingerprint and num_joints first and decode only a packet whose num_joints is
// the expected one; the message's vectors must have that capacity already (reserve once at setup, then
// decoding allocates nothing).
//
// Their string fields are another hazard: lcm-gen's C++ decoders assign a string's length - 1 bytes before
// anything checks that the length is at least 1, so a length of 0 or below in the packet throws
// std::length_error out of decode(). decode_config(), decode_controller_status() and decode_plant_status()
// read every string's length first.
#pragma once

#include <hdrac/config_t.hpp>
#include <hdrac/controller_status_t.hpp>
#include <hdrac/joint_state_t.hpp>
#include <hdrac/joint_torque_t.hpp>
#include <hdrac/plant_status_t.hpp>

#include "hdrac/runtime/bus.hpp"

namespace hdrac::common {

enum class DecodeResult {
  Ok,
  Undecodable,     // wrong fingerprint (another type), truncated, malformed, or bytes after the message
  WrongNumJoints,  // the right type, but num_joints differs from the expected count
};
const char* to_string(DecodeResult);

// Reserves the arrays of a message for `n` joints and sets num_joints = n (call at setup).
void prepare(hdrac::joint_state_t& m, int n);
void prepare(hdrac::joint_torque_t& m, int n);
void prepare(hdrac::controller_status_t& m, int n);

DecodeResult decode_joint_state(const Received& rx, int expected_joints, hdrac::joint_state_t& out);
DecodeResult decode_joint_torque(const Received& rx, int expected_joints, hdrac::joint_torque_t& out);

// Messages with strings (allocate: not for the tick). A status must have `expected_joints` joints.
DecodeResult decode_config(const Received& rx, hdrac::config_t& out);
DecodeResult decode_controller_status(const Received& rx, int expected_joints, hdrac::controller_status_t& out);
DecodeResult decode_plant_status(const Received& rx, hdrac::plant_status_t& out);

// Big-endian int32 at `offset` of a packet; false when the packet is too short.
bool peek_i32(const Received& rx, int offset, int32_t& out);
bool peek_i64(const Received& rx, int offset, int64_t& out);

}  // namespace hdrac::common
