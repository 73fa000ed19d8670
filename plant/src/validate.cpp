#include "hdrac/plant/validate.hpp"

#include <hdrac/runtime/joint_codec.hpp>

#include <cmath>

namespace hdrac::plant {

const char* to_string(Verdict v) {
  switch (v) {
    case Verdict::Apply: return "apply";
    case Verdict::Duplicate: return "duplicate";
    case Verdict::Undecodable: return "undecodable";
    case Verdict::NumJoints: return "wrong num_joints";
    case Verdict::NonFinite: return "non-finite torque";
    case Verdict::BadSeq: return "state_seq answers no recent state";
    case Verdict::BadUtime: return "utime is not the answered state's";
    case Verdict::OverLimit: return "torque beyond its limit";
  }
  return "?";
}

namespace {
// |a - b| <= tol, for any two int64 (the difference of a hostile utime and a genuine one may not fit).
bool within(int64_t a, int64_t b, int64_t tol) {
  return (a >= b ? uint64_t(a) - uint64_t(b) : uint64_t(b) - uint64_t(a)) <= uint64_t(tol);
}
}  // namespace

template <int N>
CommandValidatorN<N>::CommandValidatorN(const Vec& limits, bool enforce, bool reject_over_limit, int64_t window)
    : limits_(limits), enforce_(enforce), reject_(reject_over_limit), window_(window < kRing ? window : kRing - 1) {
  common::prepare(msg_, N);
  for (int i = 0; i < kRing; ++i) ring_seq_[i] = ring_utime_[i] = -1;
}

template <int N>
void CommandValidatorN<N>::record_state(int64_t seq, int64_t utime) {
  const int i = int(seq % kRing);
  ring_seq_[i] = seq;
  ring_utime_[i] = utime;
}

template <int N>
Verdict CommandValidatorN<N>::check(const common::Received& rx, int64_t newest, int64_t answered, Vec& tau,
                                    bool& clipped) {
  ++c_.received;
  clipped = false;
  switch (common::decode_joint_torque(rx, N, msg_)) {
    case common::DecodeResult::Undecodable: ++c_.undecodable; return Verdict::Undecodable;
    case common::DecodeResult::WrongNumJoints: ++c_.num_joints; return Verdict::NumJoints;
    case common::DecodeResult::Ok: break;
  }
  for (int i = 0; i < N; ++i) {
    if (!std::isfinite(msg_.torque[size_t(i)])) {
      ++c_.non_finite;
      return Verdict::NonFinite;
    }
  }
  if (msg_.state_seq < 0 || msg_.state_seq > newest || msg_.state_seq < newest - window_) {
    ++c_.bad_seq;
    return Verdict::BadSeq;
  }
  const int slot = int(msg_.state_seq % kRing);
  if (ring_seq_[slot] != msg_.state_seq || !within(msg_.utime, ring_utime_[slot], kUtimeTolerance)) {
    ++c_.bad_utime;
    return Verdict::BadUtime;
  }
  for (int i = 0; i < N; ++i) {
    if (std::abs(msg_.torque[size_t(i)]) > kImplausibleTorque) {
      ++c_.over_limit;
      return Verdict::OverLimit;
    }
  }
  if (msg_.state_seq <= answered) {
    ++c_.duplicates;
    return Verdict::Duplicate;
  }
  for (int i = 0; i < N; ++i) {
    double t = msg_.torque[size_t(i)];
    if (enforce_ && std::abs(t) > limits_[i]) {
      if (reject_) {
        ++c_.over_limit;
        return Verdict::OverLimit;
      }
      t = std::copysign(limits_[i], t);
      clipped = true;
    }
    tau[i] = t;
  }
  if (clipped) ++c_.clipped;
  ++c_.applied;
  return Verdict::Apply;
}

template class CommandValidatorN<6>;
template class CommandValidatorN<7>;

}  // namespace hdrac::plant
