#include "replay.hpp"

#include <hdrac/channels.hpp>
#include <hdrac/config_t.hpp>
#include <hdrac/controller_status_t.hpp>
#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cstdio>
#include <cmath>
#include <cstring>
#include <memory>
#include <stdexcept>

#include "controller_node.hpp"
#include "state_gate.hpp"
#include "hdrac/runtime/clock.hpp"
#include "hdrac/runtime/joint_codec.hpp"

namespace hdrac::replay {
namespace {

// The log mapped into memory (MappedLog) and read in place (LogView): LCM's own reader
// (lcm_eventlog_read_next_event) allocates and fills an event per message with an fread per field (and an
// fseeko), which cost more than the ticks. The format is LCM's event log: per event, the sync word
// 0xEDA1DA01, the event number and timestamp (int64), the channel and data lengths (int32), all big-endian,
// then the channel and the data. As LCM's reader: bytes up to the next sync word are skipped; a length out
// of range or a truncated event ends the log.
class MappedLog {
 public:
  explicit MappedLog(const std::string& path) {
    const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
    if (fd < 0) throw std::runtime_error(path + ": cannot open the log");
    struct stat st;
    if (fstat(fd, &st) != 0) {
      ::close(fd);
      throw std::runtime_error(path + ": cannot open the log");
    }
    size_ = size_t(st.st_size);
    if (size_ > 0) {
      // MAP_POPULATE: the page tables are filled here, not by a fault per page inside the timed loop
      void* m = mmap(nullptr, size_, PROT_READ, MAP_PRIVATE | MAP_POPULATE, fd, 0);
      if (m == MAP_FAILED) {
        ::close(fd);
        throw std::runtime_error(path + ": cannot map the log");
      }
      base_ = static_cast<const uint8_t*>(m);
      madvise(m, size_, MADV_SEQUENTIAL);
    }
    ::close(fd);
  }
  ~MappedLog() {
    if (base_) munmap(const_cast<uint8_t*>(base_), size_);
  }
  MappedLog(const MappedLog&) = delete;
  MappedLog& operator=(const MappedLog&) = delete;
  const uint8_t* data() const { return base_; }
  size_t size() const { return size_; }

 private:
  const uint8_t* base_ = nullptr;
  size_t size_ = 0;
};

class LogView {
 public:
  struct Event {
    const char* channel;
    int channellen;
    const uint8_t* data;
    int datalen;
  };
  LogView(const uint8_t* data, size_t size) : base_(data), size_(size) {}

  bool next(Event& e) {
    constexpr size_t kHeader = 4 + 8 + 8 + 4 + 4;
    while (pos_ + kHeader <= size_) {
      const uint8_t* h = base_ + pos_;
      if (be32(h) != 0xEDA1DA01u) {
        ++pos_;
        continue;
      }
      const int64_t cl = int32_t(be32(h + 20)), dl = int32_t(be32(h + 24));
      if (cl <= 0 || cl >= 1000 || dl < 0) {  // LCM's reader ends the log here, and so does this one
        std::fprintf(stderr, "Log event has invalid %s length: %lld\n", cl <= 0 || cl >= 1000 ? "channel" : "data",
                     (long long)(cl <= 0 || cl >= 1000 ? cl : dl));
        return false;
      }
      if (pos_ + kHeader + size_t(cl) + size_t(dl) > size_) return false;
      e.channel = reinterpret_cast<const char*>(h + kHeader);
      e.channellen = int(cl);
      e.data = h + kHeader + cl;
      e.datalen = int(dl);
      pos_ += kHeader + size_t(cl) + size_t(dl);
      // a few events ahead: the hardware's prefetch stops at page boundaries, and each event header missed
      __builtin_prefetch(base_ + std::min(pos_ + 2048, size_ - 1));
      return true;
    }
    return false;
  }

 private:
  static uint32_t be32(const uint8_t* p) {
    return uint32_t(p[0]) << 24 | uint32_t(p[1]) << 16 | uint32_t(p[2]) << 8 | uint32_t(p[3]);
  }
  const uint8_t* base_;
  size_t size_, pos_ = 0;
};

bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

// The joint count of the log's robot: num_joints of its first HDRAC_COMMAND (6 in a log without one).
int log_num_joints(LogView f, const std::string& ch_cmd) {
  LogView::Event ev;
  while (f.next(ev)) {
    if (size_t(ev.channellen) != ch_cmd.size() || std::memcmp(ev.channel, ch_cmd.data(), ch_cmd.size()) != 0)
      continue;
    common::Received rx;
    rx.data = ev.data;
    rx.size = ev.datalen;
    int32_t n = 0;
    if (common::peek_i32(rx, 24, n) && n >= 6 && n <= kMaxJoints) return n;
  }
  return 6;
}

}  // namespace

Result replay_log(const std::string& path, const std::string& prefix) {
  const MappedLog log(path);
  return replay_buffer(log.data(), log.size(), path, prefix);
}

Result replay_buffer(const uint8_t* data, size_t size, const std::string& path, const std::string& prefix) {
  LogView f(data, size);
  const std::string ch_state = prefix + channels::kState, ch_cmd = prefix + channels::kCommand,
                    ch_config = prefix + channels::kConfig, ch_status = prefix + channels::kStatus;
  Result r;
  std::unique_ptr<controller::ControllerNode> node;
  std::string config_text;
  constexpr int kKeep = 256;
  std::array<hdrac::joint_state_t, kKeep> states;
  std::array<bool, kKeep> have{};
  const int n = log_num_joints(f, ch_cmd);
  for (auto& s : states) common::prepare(s, n);
  hdrac::joint_state_t scratch;
  common::prepare(scratch, n);
  hdrac::joint_torque_t logged, cmd;
  common::prepare(logged, n);
  common::prepare(cmd, n);
  hdrac::config_t config;
  bool saw_config = false;
  // The content rules of the daemon's gate; its seq and time rules need the controller's clock, and which
  // states the controller answered the logged commands say.
  controller::GateConfig gate_config;
  gate_config.num_joints = n;
  controller::StateGate gate(gate_config);

  // A command is compared with the command the node computes for its state. The logger may receive a command
  // before its state (a multicast send reaches the subscribers' sockets one after another, and the controller
  // may answer in between): such a command waits, at most kPending of them, for its state.
  const auto compare = [&](const hdrac::joint_state_t& st, const hdrac::joint_torque_t& lg, int64_t index,
                           int64_t event) {
    node->tick(st, cmd);
    ++r.compared;
    bool same = cmd.num_joints == lg.num_joints && cmd.flags == lg.flags && cmd.utime == lg.utime;
    Mismatch m;
    if (!same) m.what = cmd.num_joints != lg.num_joints ? "num_joints" : cmd.flags != lg.flags ? "flags" : "utime";
    for (int j = 0; j < n; ++j) {
      const double d = std::abs(cmd.torque[j] - lg.torque[j]);
      if (d > r.max_abs_diff || std::isnan(d)) r.max_abs_diff = std::isnan(d) ? INFINITY : std::max(r.max_abs_diff, d);
      if (!same_bits(cmd.torque[j], lg.torque[j]) && m.joint < 0 && m.what.empty()) {
        same = false;
        m.joint = j;
        m.what = "torque";
        m.logged = lg.torque[j];
        m.replayed = cmd.torque[j];
      }
    }
    if (same) {
      ++r.identical;
    } else if (!r.has_mismatch) {
      r.has_mismatch = true;
      m.index = index;
      m.event = event;
      m.utime = lg.utime;
      m.state_seq = lg.state_seq;
      r.first = m;
    }
  };
  constexpr int kPending = 8;
  struct Pending {
    hdrac::joint_torque_t cmd;
    int64_t index = 0, event = 0;
    bool used = false;
  };
  std::array<Pending, kPending> pending;
  for (auto& q : pending) common::prepare(q.cmd, n);
  // States are logged in seq order: once the state numbered `seq` is in, a command still waiting for an
  // earlier state will not get it. The controller answered that state all the same, and the node's next
  // tick measures its sampling interval from it.
  const auto lost_before = [&](int64_t seq) {
    for (auto& q : pending)
      if (q.used && q.cmd.state_seq < seq) {
        if (node) node->answered(q.cmd.state_seq);
        q.used = false;
        ++r.skipped_no_state;
      }
  };
  const int64_t t0 = common::mono_ns();
  LogView::Event e;
  const LogView::Event* ev = &e;
  while (f.next(e)) {
    ++r.events;
    const auto is = [&](const std::string& name) {
      return size_t(ev->channellen) == name.size() && std::memcmp(ev->channel, name.data(), name.size()) == 0;
    };
    common::Received rx;
    rx.data = ev->data;
    rx.size = ev->datalen;
    if (is(ch_state)) {
      const controller::Verdict v = gate.inspect_state(rx, scratch);
      if (v == controller::Verdict::Undecodable) {
        ++r.undecodable;
        continue;
      }
      ++r.states;
      if (v != controller::Verdict::Use) {
        ++r.states_rejected;  // no command may answer it: one that does is counted without its state
        continue;
      }
      const int slot = int(((scratch.seq % kKeep) + kKeep) % kKeep);
      std::swap(states[slot], scratch);  // both keep their capacity: no allocation per state
      have[slot] = true;
      lost_before(states[slot].seq);
      for (auto& q : pending)
        if (q.used && q.cmd.state_seq == states[slot].seq && node) {
          compare(states[slot], q.cmd, q.index, q.event);
          q.used = false;
        }
    } else if (is(ch_config)) {
      if (common::decode_config(rx, config) != common::DecodeResult::Ok) {
        ++r.undecodable;
        continue;
      }
      if (config.source != "controller" || config.text == config_text) continue;
      saw_config = true;
      // The configuration the daemon republishes after capturing the hold posture and target from its first
      // state is the one this node has just captured from the same state: the daemon keeps its node, and so
      // does the replay. Any other text rebuilds the node (model and scenario loaded: timed apart).
      if (!node || node->config_json() != config.text) {
        const int64_t c0 = common::mono_ns();
        try {
          Scenario sc = parse_scenario(config.text, path + " HDRAC_CONFIG");
          // logged before controller.sample_interval existed: those controllers always used the period
          if (config.text.find("\"sample_interval\"") == std::string::npos) sc.controller.measured_interval = false;
          auto next = std::make_unique<controller::ControllerNode>(std::move(sc));
          if (node) next->follow(*node);
          node = std::move(next);
        } catch (const std::exception& e) {
          throw std::runtime_error(std::string("the logged controller configuration does not load: ") + e.what());
        }
        r.config_seconds += double(common::mono_ns() - c0) * 1e-9;
      }
      if (node->num_joints() != n)
        throw std::runtime_error(path + ": the commands have " + std::to_string(n) + " joints, the configuration's robot " +
                                 std::to_string(node->num_joints()));
      config_text = config.text;
      ++r.configs;
    } else if (is(ch_cmd)) {
      const int64_t index = r.commands++;
      if (common::decode_joint_torque(rx, n, logged) != common::DecodeResult::Ok) {
        ++r.undecodable;
        continue;
      }
      if (!node) {
        ++r.skipped_no_config;
        continue;
      }
      const int slot = int(((logged.state_seq % kKeep) + kKeep) % kKeep);
      if (!have[slot] || states[slot].seq != logged.state_seq) {
        Pending* free = nullptr;
        for (auto& q : pending)
          if (!q.used) free = &q;
        if (!free) {
          ++r.skipped_no_state;
          continue;
        }
        std::swap(free->cmd, logged);  // both keep their capacity
        free->index = index;
        free->event = r.events - 1;
        free->used = true;
        continue;
      }
      lost_before(logged.state_seq);
      compare(states[slot], logged, index, r.events - 1);
    } else if (is(ch_status) && node) {
      // A status follows its tick's command: one with no command before it answered a state whose command
      // the log lacks (or the controller withheld, a torque not finite).
      int64_t hash = 0, seq = 0;
      if (!common::peek_i64(rx, 0, hash) || hash != hdrac::controller_status_t::getHash() || !common::peek_i64(rx, 16, seq))
        continue;
      bool waiting = false;
      for (auto& q : pending) waiting = waiting || (q.used && q.cmd.state_seq == seq);
      if (!waiting) node->answered(seq);
    }
  }
  for (auto& q : pending)
    if (q.used) ++r.skipped_no_state;
  r.seconds = double(common::mono_ns() - t0) * 1e-9 - r.config_seconds;
  if (!saw_config)
    throw std::runtime_error(path + ": no controller configuration (HDRAC_CONFIG from the controller) in the log; "
                             "replay needs one and will not guess");
  return r;
}

}  // namespace hdrac::replay
