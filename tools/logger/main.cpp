// hdrac-logger: records LCM traffic into an lcm_eventlog file (what lcm-logplayer and LCM's EventLog read),
// losing nothing silently.
//
// Threads and who owns what:
//   main     reads the LCM socket itself (the udpm transport's UdpmReceiver: LCM's wire format, fragments
//            reassembled, the kernel's receive timestamps; with --transport lcm, LCM's lcm_handle) and copies each message on a recorded channel into the
//            preallocated ring (RecordRing) or, when it does not fit, counts it as dropped
//            (Shared::dropped_*). It takes everything waiting, then naps 1 ms: at most about one wake-up a
//            millisecond; meanwhile the socket's buffer (--recv-buf-mib) holds what arrives. LCM's own
//            receive thread is not used: it woke for every datagram.
//   writer   ring -> lcm_eventlog_write_event(), per-channel counts and seq accounting (ChannelStats),
//            throttled warnings, the kernel's drop count on our socket once a second. All disk I/O is here.
//            It passes over the ring every 10 ms (woken earlier only when 1 MiB waits), not per message.
// On SIGINT/SIGTERM the main thread takes what the socket still holds, the writer empties the ring and
// flushes, the summary goes to stderr (and --stats-json), and the exit status is 0 (1 if a write failed).
#include <fcntl.h>
#include <lcm/eventlog.h>
#include <poll.h>
#include <regex.h>
#include <pthread.h>
#include <sched.h>
#include <sys/eventfd.h>
#include <sys/mman.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cerrno>
#include <cinttypes>
#include <cmath>
#include <cstdarg>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include <hdrac/channels.hpp>
#include <hdrac/runtime/bus.hpp>  // kDefaultLcmUrl
#include <hdrac/runtime/cli.hpp>
#include <hdrac/runtime/clock.hpp>
#include <hdrac/runtime/realtime.hpp>
#include <hdrac/runtime/shutdown.hpp>
#include <hdrac/runtime/transport.hpp>
#include <hdrac/runtime/udpm_receiver.hpp>

#include "channel_stats.hpp"
#include "record_ring.hpp"

namespace {
using namespace hdrac;
using logger::ChannelStats;
using logger::RecordRing;
using common::mono_ns;

constexpr const char* kProgram = "hdrac-logger";
constexpr int kOther = logger::kSeqChannels;  // drop-count slot of every channel without a seq

struct Settings {
  std::string lcm_url, prefix, channels, log, stats_json;
  common::TransportKind transport = common::kDefaultTransport;
  bool force = false, quiet = false;
  bool quiet_answers = false;  // no warnings about state_seq on the controller's channels (still counted)
  double ring_mib = 64;
  double recv_buf_mib = 32;
  int priority = 20;
};

using Json = nlohmann::ordered_json;

// Channel names come off the wire and need not be UTF-8: such bytes are written as U+FFFD, not an error.
std::string dump(const Json& j, int indent = -1) { return j.dump(indent, ' ', false, Json::error_handler_t::replace); }

std::string settings_json(const Settings& s) {
  return dump(Json{{"program", kProgram}, {"lcm_url", s.lcm_url}, {"transport", common::to_string(s.transport)},
                   {"channel_prefix", s.prefix},
                   {"channels", s.channels}, {"log", s.log}, {"force", s.force}, {"ring_mib", s.ring_mib},
                   {"recv_buf_mib", s.recv_buf_mib}, {"priority", s.priority}, {"stats_json", s.stats_json},
                   {"quiet", s.quiet}, {"quiet_answers", s.quiet_answers}});
}

// State the LCM handler (main thread) and the writer share; the rest of each side is its own.
// The writer's nap between passes over the ring, and the ring fill at which the handler wakes it early.
constexpr int kWriterNapMs = 10;
// The main thread's nap after taking what the socket holds.
constexpr int kBatchMs = 1;
constexpr size_t kWakeBytes = 1 << 20;
// The largest message reassembled from fragments (larger ones are counted as oversize), and the datagrams
// read per system call.
constexpr int kMaxMessage = 4 << 20;
constexpr int kRecvBatch = 32;

struct Shared {
  explicit Shared(size_t ring_bytes) : ring(ring_bytes) {}
  RecordRing ring;
  int wake_fd = -1;                     // eventfd: the handler wakes a sleeping writer
  std::atomic<bool> writer_sleeping{false};
  std::atomic<bool> done{false};        // main -> writer: nothing more will be pushed
  std::atomic<int64_t> received{0};     // messages the handler saw
  std::atomic<int64_t> dropped_full{0}, dropped_oversize{0};
  std::array<std::atomic<int64_t>, logger::kSeqChannels + 1> dropped_by{};
  // The channels to record (--channels, anchored at both ends as LCM does), and what each channel seen
  // so far matched: the regex runs once per channel name, not per message.
  regex_t channels{};
  struct Seen {
    std::array<char, 64> name{};
    int len = 0;
    bool record = false;
  };
  std::array<Seen, 256> seen{};
  int n_seen = 0;
  int64_t not_recorded = 0;  // messages on other channels
  // The receiver's counters, copied by the main thread after each read: datagrams that are not LCM's
  // format, messages abandoned part-way (a fragment lost), messages too large to reassemble.
  std::atomic<int64_t> malformed{0}, fragments_lost{0}, too_large{0};
};

bool recorded(Shared& sh, const char* channel, int len) {
  for (int i = 0; i < sh.n_seen; ++i)
    if (sh.seen[size_t(i)].len == len && std::memcmp(sh.seen[size_t(i)].name.data(), channel, size_t(len)) == 0)
      return sh.seen[size_t(i)].record;
  const bool record = regexec(&sh.channels, channel, 0, nullptr, 0) == 0;
  if (sh.n_seen < int(sh.seen.size())) {
    Shared::Seen& e = sh.seen[size_t(sh.n_seen++)];
    std::memcpy(e.name.data(), channel, size_t(len));
    e.len = len;
    e.record = record;
  }
  return record;
}

void on_message(void* user, const common::LcmMessage& m) {
  auto* sh = static_cast<Shared*>(user);
  const char* channel = m.channel;
  const size_t len = size_t(m.channel_len);
  if (!recorded(*sh, channel, m.channel_len)) {
    ++sh->not_recorded;
    return;
  }
  sh->received.fetch_add(1, std::memory_order_relaxed);
  const uint32_t data_size = uint32_t(m.size);
  if (!sh->ring.push(m.recv_utime, channel, uint32_t(len), m.data, data_size)) {
    (sh->ring.oversize(uint32_t(len), data_size) ? sh->dropped_oversize : sh->dropped_full)
        .fetch_add(1, std::memory_order_relaxed);
    const int k = logger::seq_channel_index(channel, len);
    sh->dropped_by[size_t(k < 0 ? kOther : k)].fetch_add(1, std::memory_order_relaxed);
  }
  // The writer wakes itself every kWriterNapMs; woken here only when the ring fills up faster than that
  // empties it. A wake-up per message was a third SCHED_FIFO thread switch per message, each preempting the
  // daemons on a small machine.
  std::atomic_thread_fence(std::memory_order_seq_cst);
  if (sh->writer_sleeping.load() && sh->ring.used() >= kWakeBytes) {
    const uint64_t one = 1;
    ssize_t r = write(sh->wake_fd, &one, sizeof one);
    (void)r;
  }
}

// The writer thread's side.
class Writer {
 public:
  Writer(Shared& sh, lcm_eventlog_t* log, const Settings& s, const common::Transport& rx)
      : sh_(sh), log_(log), s_(s), rx_(rx) {}

  void run() {
    int64_t last_flush = mono_ns(), last_check = 0, unflushed = 0;
    for (;;) {
      RecordRing::Record r;
      int batch = 0;
      while (sh_.ring.front(r)) {
        write(r);
        unflushed += r.data_len;
        sh_.ring.pop();
        if (++batch == 4096) break;  // now and then: the warnings and the flush below
      }
      const int64_t now = mono_ns();
      const bool drained = sh_.ring.empty();
      if (unflushed && (unflushed > (1 << 20) || (drained && now - last_flush > 50'000'000))) {
        if (std::fflush(log_->f) != 0) flush_failed_ = true;
        unflushed = 0;
        last_flush = now;
      }
      if (now - last_check >= common::kNsPerSec) {
        check_drops();
        last_check = now;
      }
      if (!drained) continue;
      if (sh_.done.load()) {
        if (sh_.ring.empty()) break;  // (seen after `done`: every push before it is visible now)
        continue;
      }
      sh_.writer_sleeping.store(true);
      std::atomic_thread_fence(std::memory_order_seq_cst);  // pairs with the handler's: one of us sees the other
      if (sh_.ring.empty() && !sh_.done.load()) {
        pollfd p{sh_.wake_fd, POLLIN, 0};
        if (poll(&p, 1, kWriterNapMs) > 0) {
          uint64_t v;
          ssize_t n = read(sh_.wake_fd, &v, sizeof v);
          (void)n;
        }
      }
      sh_.writer_sleeping.store(false);
    }
    if (std::fflush(log_->f) != 0) flush_failed_ = true;
    check_drops();
    if (suppressed_)
      std::fprintf(stderr, "%s: warning: %lld more event(s) not shown (throttled; see the summary)\n", kProgram,
                   (long long)suppressed_);
  }

  int64_t written() const { return written_; }
  int64_t write_failed() const { return write_failed_ + (flush_failed_ ? 1 : 0); }
  int64_t socket_dropped() const { return socket_drops_; }
  const std::vector<ChannelStats>& channels() const { return channels_; }

 private:
  ChannelStats& stats_for(const RecordRing::Record& r) {
    for (ChannelStats& c : channels_)
      if (c.name.size() == r.channel_len && std::memcmp(c.name.data(), r.channel, r.channel_len) == 0) return c;
    channels_.emplace_back();
    ChannelStats& c = channels_.back();
    c.name.assign(r.channel, r.channel_len);
    c.kind = logger::seq_channel_index(c.name.data(), c.name.size());  // any prefix: each channel on its own
    return c;
  }

  void write(const RecordRing::Record& r) {
    lcm_eventlog_event_t ev{};
    ev.timestamp = r.utime;
    ev.channellen = int32_t(r.channel_len);
    ev.datalen = int32_t(r.data_len);
    ev.channel = const_cast<char*>(r.channel);
    ev.data = const_cast<uint8_t*>(r.data);
    if (lcm_eventlog_write_event(log_, &ev) != 0) {
      if (write_failed_++ == 0)
        warn("cannot write to %s (%s): the log is incomplete", s_.log.c_str(), std::strerror(errno));
      return;
    }
    ++written_;
    ChannelStats& c = stats_for(r);
    int64_t prev = 0, seq = 0;
    const ChannelStats::Event e = c.add(r.data, r.data_len, prev, seq);
    if (s_.quiet_answers && c.kind >= 2 && e != ChannelStats::Event::Undecodable) return;
    switch (e) {
      case ChannelStats::Event::None: break;
      case ChannelStats::Event::Gap:
        warn("%s: %s gap %lld -> %lld (%lld missing)", c.name.c_str(), logger::seq_channel(c.kind).field,
             (long long)prev, (long long)seq, (long long)(seq - prev - 1));
        break;
      case ChannelStats::Event::Repeat:
        if (!(c.kind == 0 && c.resends)) warn("%s: %s %lld repeated", c.name.c_str(), logger::seq_channel(c.kind).field, (long long)seq);
        break;
      case ChannelStats::Event::OutOfOrder:
        warn("%s: %s %lld after %lld (out of order)", c.name.c_str(), logger::seq_channel(c.kind).field,
             (long long)seq, (long long)prev);
        break;
      case ChannelStats::Event::Restart:
        warn("%s: %s back to 0 after %lld (a restarted publisher)", c.name.c_str(), logger::seq_channel(c.kind).field,
             (long long)prev);
        break;
      case ChannelStats::Event::Undecodable:
        warn("%s: a message of %u bytes that does not decode as this channel's type (logged, not counted in "
             "the sequence)", c.name.c_str(), r.data_len);
        break;
    }
  }

  void check_drops() {
    const int64_t bad = sh_.malformed.load();
    if (bad > malformed_seen_) {
      warn("%lld datagram(s) on the group that are not LCM messages (%lld in all): not logged",
           (long long)(bad - malformed_seen_), (long long)bad);
      malformed_seen_ = bad;
    }
    const int64_t lost = sh_.fragments_lost.load();
    if (lost > fragments_seen_) {
      warn("%lld fragmented message(s) incomplete (%lld in all): a fragment never came", (long long)(lost - fragments_seen_),
           (long long)lost);
      fragments_seen_ = lost;
    }
    const int64_t ring = sh_.dropped_full.load() + sh_.dropped_oversize.load();
    if (ring > ring_seen_) {
      warn("dropped %lld message(s) (%lld in all): the ring of %.0f MiB was full or a message larger than half of it",
           (long long)(ring - ring_seen_), (long long)ring, s_.ring_mib);
      ring_seen_ = ring;
    }
    const int64_t sock = rx_.kernel_drops();  // a getsockopt on the main thread's socket
    if (sock > socket_drops_) {
      warn("the kernel dropped %lld datagram(s) on the logger's socket (%lld in all): its receive buffer was full",
           (long long)(sock - socket_drops_), (long long)sock);
      socket_drops_ = sock;
    }
  }

  // One line per second at most; what is held back is counted into the next line.
  void warn(const char* fmt, ...) __attribute__((format(printf, 2, 3))) {
    const int64_t now = mono_ns();
    if (last_warn_ != 0 && now - last_warn_ < common::kNsPerSec) {
      ++suppressed_;
      return;
    }
    char buf[512];
    va_list ap;
    va_start(ap, fmt);
    std::vsnprintf(buf, sizeof buf, fmt, ap);
    va_end(ap);
    if (suppressed_)
      std::fprintf(stderr, "%s: warning: %s (and %lld more event(s) in the last %.1f s)\n", kProgram, buf,
                   (long long)suppressed_, double(now - last_warn_) / 1e9);
    else
      std::fprintf(stderr, "%s: warning: %s\n", kProgram, buf);
    suppressed_ = 0;
    last_warn_ = now;
  }

  Shared& sh_;
  lcm_eventlog_t* log_;
  const Settings& s_;
  const common::Transport& rx_;
  std::vector<ChannelStats> channels_;
  int64_t written_ = 0, write_failed_ = 0, ring_seen_ = 0, socket_drops_ = 0, malformed_seen_ = 0, fragments_seen_ = 0;
  bool flush_failed_ = false;
  int64_t last_warn_ = 0, suppressed_ = 0;
};

}  // namespace

int main(int argc, char** argv) {
  std::vector<common::CliOption> extra = {
      {"--channels", "REGEX", "channels to record, an LCM regex (default: PREFIX + HDRAC_.*)", "", false},
      {"--stats-json", "FILE", "write the summary (counts, seq gaps and repeats, drops) as JSON at exit", "", false},
      {"--force", "", "overwrite LOG if it exists", "", false},
      {"--ring-mib", "M", "the buffer between receiving and writing, MiB (default 64)", "", false},
      {"--recv-buf-mib", "M", "the socket's receive buffer, MiB (default 32, or the URL's recv_buf_size\n"
                              "                          if larger; forced past net.core.rmem_max\n"
                              "                          where permitted): what waits while the logger naps or stalls", "", false},
      {"--priority", "P", "SCHED_FIFO priority when permitted (default 20: below the daemons' 80); 0: none", "", false},
      {"-q", "", "no start line and no summary unless something was lost (warnings always)", "", false},
      {"--quiet-answers", "", "no warnings about state_seq gaps and repeats on HDRAC_COMMAND, HDRAC_STATUS and\n"
                              "                          HDRAC_TIMING (counted all the same): in real time the controller\n"
                              "                          answers only the newest state", "", false},
  };
  const common::CliShape shape{false, false, "LOG"};
  common::CommonOptions opt;
  std::string err;
  if (!common::parse_cli(argc, argv, opt, err, &extra, shape)) common::exit_usage_error(kProgram, err);
  if (opt.help) {
    std::fputs(common::usage(kProgram,
                             "Records the hdrac channels (or --channels) into LOG, an lcm_eventlog file as lcm-logger\n"
                             "writes it. Counts gaps and repeats of the seq on HDRAC_STATE and HDRAC_PLANT_STATUS and\n"
                             "of state_seq on HDRAC_COMMAND, HDRAC_STATUS and HDRAC_TIMING, and every message it drops\n"
                             "itself; warns (at most once a second) when either happens; prints a summary at the end.",
                             &extra, shape)
                   .c_str(),
               stdout);
    return 0;
  }
  Settings s;
  s.lcm_url = opt.lcm_url;
  s.transport = opt.transport;
  s.prefix = opt.channel_prefix;
  s.log = opt.positional;
  std::string prefix_re;
  for (char c : s.prefix) {
    if (std::strchr(".^$|()[]{}*+?\\", c)) prefix_re += '\\';
    prefix_re += c;
  }
  s.channels = extra[0].given ? extra[0].value : prefix_re + hdrac::channels::kFamilyRegex;
  s.stats_json = extra[1].value;
  s.force = extra[2].given;
  s.quiet = extra[6].given;
  s.quiet_answers = extra[7].given;
  auto number = [&](const common::CliOption& o, double lo, double hi, double& out) {
    if (!o.given) return;
    char* end = nullptr;
    const double v = std::strtod(o.value.c_str(), &end);
    if (end == o.value.c_str() || *end || !(v >= lo && v <= hi))
      common::exit_usage_error(kProgram, o.flag + " wants a number in [" + std::to_string(int64_t(lo)) + ", " +
                                             std::to_string(int64_t(hi)) + "], got '" + o.value + "'");
    out = v;
  };
  double prio = s.priority;
  number(extra[3], 1, 65536, s.ring_mib);
  number(extra[4], 1, 1024, s.recv_buf_mib);
  number(extra[5], 0, 99, prio);
  s.priority = int(prio);
  if (opt.print_config) {
    std::printf("%s\n", settings_json(s).c_str());
    return 0;
  }
  if (s.log.empty()) common::exit_usage_error(kProgram, "no LOG given");
  if (!s.force && access(s.log.c_str(), F_OK) == 0)
    common::exit_usage_error(kProgram, s.log + " exists (--force to overwrite)");

  // Before anything else runs: the ring is written (resident) now, then locked with the rest.
  auto sh = std::make_unique<Shared>(size_t(s.ring_mib * 1024 * 1024));
  common::RealtimeResult rt;
  if (s.priority > 0) {
    rt = common::setup_realtime(kProgram, s.priority);
  } else if (mlockall(MCL_CURRENT | MCL_FUTURE) == 0) {
    rt.locked = true;
  } else {
    std::fprintf(stderr, "%s: warning: mlockall not permitted (%s); memory may page\n", kProgram, std::strerror(errno));
  }
  sh->wake_fd = eventfd(0, EFD_CLOEXEC | EFD_NONBLOCK);
  if (sh->wake_fd < 0) {
    std::fprintf(stderr, "%s: error: eventfd: %s\n", kProgram, std::strerror(errno));
    return 1;
  }
  common::install_stop_handlers();
  const std::string anchored = "^(" + s.channels + ")$";
  if (int rc = regcomp(&sh->channels, anchored.c_str(), REG_EXTENDED | REG_NOSUB); rc != 0) {
    char why[256];
    regerror(rc, &sh->channels, why, sizeof why);
    common::exit_usage_error(kProgram, "--channels '" + s.channels + "' is not a regular expression: " + why);
  }
  common::UdpmEndpoint ep;
  std::string url_err;
  if (!common::parse_udpm_url(s.lcm_url, ep, url_err)) common::exit_usage_error(kProgram, url_err);
  // A URL's recv_buf_size is sized for the daemons, which read every period; the logger naps and must
  // outlast a host stall under a flood, so it takes the larger of the two.
  const int recv_buf = int(s.recv_buf_mib * 1024 * 1024);
  std::unique_ptr<common::Transport> rx;
  try {
    rx = common::open_transport(s.transport, s.lcm_url, kMaxMessage, kRecvBatch, recv_buf, recv_buf);
    rx->listen("");  // every channel: the regex is matched here, once per channel name
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: error: cannot open LCM on %s: %s\n", kProgram, s.lcm_url.c_str(), e.what());
    return 1;
  }
  // The log is created once the socket has joined the group (what arrives meanwhile waits in its buffer):
  // the log's existence tells a caller that recording has begun.
  lcm_eventlog_t* log = lcm_eventlog_create(s.log.c_str(), "w");
  if (!log) {
    std::fprintf(stderr, "%s: error: cannot create %s: %s\n", kProgram, s.log.c_str(), std::strerror(errno));
    return 1;
  }
  std::setvbuf(log->f, nullptr, _IOFBF, 1 << 20);

  Writer writer(*sh, log, s, *rx);
  std::thread wt([&] {
    if (rt.fifo && s.priority > 1) {  // below the receiving side: a backlog is copied in before it is written
      sched_param sp{};
      sp.sched_priority = s.priority - 1;
      pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp);
    }
    writer.run();
  });
  if (!s.quiet)
    std::fprintf(stderr, "%s: recording '%s' from %s to %s (ring %.0f MiB, socket buffer %.0f MiB, %s, %s)\n",
                 kProgram, s.channels.c_str(), s.lcm_url.c_str(), s.log.c_str(), s.ring_mib,
                 rx->recv_buf_bytes() / 1048576.0,
                 rt.fifo ? ("SCHED_FIFO " + std::to_string(s.priority)).c_str() : "default scheduler",
                 rt.locked ? "memory locked" : "memory not locked");
  const int64_t t0 = mono_ns();
  const auto take = [&] {
    const int n = rx->receive(1 << 30, on_message, sh.get());
    const common::UdpmReceiver::Counters c = rx->receive_counters();
    sh->malformed.store(c.malformed);
    sh->fragments_lost.store(c.fragments_lost);
    sh->too_large.store(c.oversize);
    return n;
  };

  // Read until a signal (its self-pipe wakes the polls): everything waiting, then a nap of kBatchMs, so
  // that this SCHED_FIFO thread wakes at most about once a millisecond however many messages come (it woke
  // once per message, preempting the daemons of a lockstep run each time). What arrives meanwhile waits in
  // the socket's buffer (--recv-buf-mib).
  while (!common::stop_requested()) {
    pollfd fds[2] = {{rx->fd(), POLLIN, 0}, {common::stop_fd(), POLLIN, 0}};
    if (poll(fds, 2, 200) > 0 && (fds[0].revents & POLLIN)) {
      take();
      pollfd nap{common::stop_fd(), POLLIN, 0};
      poll(&nap, 1, kBatchMs);
    }
  }
  // What the socket already holds, and whatever is still arriving (up to 0.5 s, until 10 ms pass without one).
  const int64_t drain_end = mono_ns() + 500'000'000;
  take();
  while (mono_ns() < drain_end) {
    pollfd p{rx->fd(), POLLIN, 0};
    if (poll(&p, 1, 10) <= 0) break;
    take();
  }
  sh->done.store(true);
  {
    const uint64_t one = 1;
    ssize_t r = write(sh->wake_fd, &one, sizeof one);
    (void)r;
  }
  wt.join();
  const double wall = double(mono_ns() - t0) / 1e9;
  const int recv_buf_bytes = rx->recv_buf_bytes();
  rx.reset();
  regfree(&sh->channels);
  const bool close_failed = std::fclose(log->f) != 0;
  log->f = nullptr;
  std::free(log);

  // The summary.
  const int64_t full = sh->dropped_full.load(), oversize = sh->dropped_oversize.load() + sh->too_large.load();
  const int64_t write_failed = writer.write_failed() + (close_failed ? 1 : 0), sock = writer.socket_dropped();
  const int64_t dropped = full + oversize + write_failed + sock;
  int64_t bytes = 0;
  for (const ChannelStats& c : writer.channels()) bytes += c.bytes;
  if (!s.quiet || dropped) {
    std::fprintf(stderr,
                 "%s: %lld messages (%.1f MB) in %.1f s to %s; dropped %lld (ring full %lld, oversize %lld, write "
                 "failed %lld, socket %lld); ring high water %.2f of %.0f MiB%s\n",
                 kProgram, (long long)writer.written(), double(bytes) / 1e6, wall, s.log.c_str(), (long long)dropped,
                 (long long)full, (long long)oversize, (long long)write_failed, (long long)sock,
                 double(sh->ring.high_water()) / (1 << 20), s.ring_mib,
                 (sh->malformed.load() || sh->fragments_lost.load())
                     ? ("; " + std::to_string(sh->malformed.load()) + " datagram(s) not LCM's format, " +
                        std::to_string(sh->fragments_lost.load()) + " fragmented message(s) incomplete, not logged")
                           .c_str()
                     : "");
    for (const ChannelStats& c : writer.channels()) {
      if (c.kind < 0) {
        std::fprintf(stderr, "%s:   %s %lld\n", kProgram, c.name.c_str(), (long long)c.messages);
        continue;
      }
      std::fprintf(stderr,
                   "%s:   %s %lld (%s %lld..%lld): %lld gaps (%lld missing), %lld repeats, %lld out of order, %lld "
                   "restarts, %lld undecodable%s\n",
                   kProgram, c.name.c_str(), (long long)c.messages, logger::seq_channel(c.kind).field,
                   (long long)c.first_seq, (long long)c.last_seq, (long long)c.gaps, (long long)c.missing,
                   (long long)c.repeats, (long long)c.out_of_order, (long long)c.restarts, (long long)c.undecodable,
                   c.kind == 0 ? (", " + std::to_string(c.resends) + " resends").c_str() : "");
    }
  }
  if (!s.stats_json.empty()) {
    Json by_channel = Json::object();
    for (int k = 0; k <= kOther; ++k)
      by_channel[k == kOther ? "other" : logger::seq_channel(k).name] = sh->dropped_by[size_t(k)].load();
    Json chans = Json::object();
    for (const ChannelStats& c : writer.channels()) {
      Json ch = {{"messages", c.messages}, {"bytes", c.bytes}};
      if (c.kind >= 0) {
        ch["seq_field"] = logger::seq_channel(c.kind).field;
        ch["first_seq"] = c.first_seq;
        ch["last_seq"] = c.last_seq;
        ch["gaps"] = c.gaps;
        ch["missing"] = c.missing;
        ch["repeats"] = c.repeats;
        ch["out_of_order"] = c.out_of_order;
        ch["restarts"] = c.restarts;
        ch["undecodable"] = c.undecodable;
        if (c.kind == 0) ch["resends"] = c.resends;
      }
      chans[c.name] = std::move(ch);
    }
    const Json stats = {
        {"program", kProgram},
        {"log", s.log},
        {"wall_s", wall},
        {"messages", writer.written()},
        {"bytes", bytes},
        {"received", sh->received.load()},
        {"dropped",
         {{"total", dropped}, {"ring_full", full}, {"oversize", oversize}, {"write_failed", write_failed},
          {"socket", sock}, {"by_channel", by_channel}}},
        {"malformed", {{"total", sh->malformed.load()}, {"what", "datagrams on the group that are not LCM messages"}}},
        {"fragments_lost", sh->fragments_lost.load()},
        {"not_recorded", sh->not_recorded},
        {"ring", {{"bytes", sh->ring.capacity()}, {"high_water_bytes", sh->ring.high_water()}}},
        {"recv_buf_bytes", recv_buf_bytes},
        {"realtime", {{"sched_fifo", rt.fifo}, {"priority", rt.fifo ? s.priority : 0}, {"mlockall", rt.locked}}},
        {"channels", chans}};
    std::ofstream f(s.stats_json);
    f << dump(stats, 1) << "\n";
    if (!f) std::fprintf(stderr, "%s: error: cannot write %s\n", kProgram, s.stats_json.c_str());
  }
  return write_failed ? 1 : 0;
}
