// Raw LCM helpers of the bench: a request/answer driver that times "publish on A -> matching message on B",
// the raw pong responder (the baseline), and the allocation snapshots of a daemon run under the shim.
#pragma once

#include <lcm/lcm.h>

#include <cstdint>
#include <string>
#include <vector>

#include "proc.hpp"

namespace hdrac::bench {

// Offset of the int64 that ties an answer to its request: joint_state_t.seq and joint_torque_t.state_seq
// both sit after the 8-byte fingerprint and the 8-byte utime.
constexpr int kSeqOffset = 16;

int64_t get_i64_be(const uint8_t* p);

class RoundTripper {
 public:
  RoundTripper(const std::string& url, const std::string& answer_channel);
  ~RoundTripper();
  // Publishes `payload` on `channel` and waits up to timeout_s for a message on the answer channel whose
  // int64 at kSeqOffset equals `seq`. Returns the round trip in ns, or -1 on a timeout.
  int64_t once(const std::string& channel, const std::vector<uint8_t>& payload, int64_t seq, double timeout_s);
  // Also decodes HDRAC_TIMING (controller_timing_t) while collecting is on: the controller's own view of
  // each tick (compute_ns, latency_ns = state arrival -> after the status publish).
  void subscribe_timing();
  void collect_timing(bool on) { collect_ = on; }
  const std::vector<int64_t>& timing_compute_ns() const { return compute_; }
  const std::vector<int64_t>& timing_latency_ns() const { return latency_; }

 private:
  static void on_answer(const lcm_recv_buf_t* rbuf, const char*, void* user);
  static void on_timing(const lcm_recv_buf_t* rbuf, const char*, void* user);
  bool collect_ = false;
  std::vector<int64_t> compute_, latency_;
  lcm_t* lcm_ = nullptr;
  lcm_subscription_t* sub_ = nullptr;
  int64_t want_ = -1, got_at_ = -1;
};

// The raw responder (hdrac-bench --pong URL IN OUT BYTES): answers every message on IN with BYTES bytes on
// OUT carrying the request's int64 at kSeqOffset. Runs until killed.
int pong_main(const std::string& url, const std::string& in, const std::string& out, int bytes);

// The floor of the kernel path: a UDP ping-pong between two processes over loopback, no LCM. The
// responder (hdrac-bench --udp-pong PORT_FILE BYTES) binds 127.0.0.1 on a free port, writes the port to
// PORT_FILE, and answers every datagram with BYTES bytes carrying the request's int64 at kSeqOffset.
int udp_pong_main(const std::string& port_file, int bytes);

class UdpRoundTripper {
 public:
  explicit UdpRoundTripper(int port);  // the responder on 127.0.0.1:port
  ~UdpRoundTripper();
  // Sends `payload` padded with `pad` bytes (so that the datagram is as long as LCM's for the same message)
  // and waits up to timeout_s for the answer carrying `seq`. Returns the round trip in ns, or -1.
  int64_t once(const std::vector<uint8_t>& payload, size_t pad, int64_t seq, double timeout_s);

 private:
  int fd_ = -1;
  std::vector<uint8_t> out_, in_;
};

// Reads the shim's snapshot lines ("main=N other=M"); waits up to timeout_s for at least `lines` of them.
struct AllocSnapshot {
  long main = -1, other = -1;
};
bool alloc_snapshots(const std::string& path, size_t lines, double timeout_s, std::vector<AllocSnapshot>& out);

}  // namespace hdrac::bench
