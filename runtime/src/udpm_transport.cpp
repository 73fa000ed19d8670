// The udpm transport (transport.hpp): UdpmSender and UdpmReceiver on one URL.
#include <algorithm>
#include <stdexcept>

#include "hdrac/runtime/receive_filter.hpp"
#include "hdrac/runtime/udpm_receiver.hpp"
#include "hdrac/runtime/udpm_sender.hpp"
#include "transports.hpp"

namespace hdrac::common {
namespace {

class UdpmTransport final : public Transport {
 public:
  UdpmTransport(const UdpmEndpoint& ep, int max_message_bytes, int recv_batch, int default_recv_buf_bytes)
      : ep_(ep), tx_(ep), max_message_(max_message_bytes), batch_(recv_batch), recv_buf_(default_recv_buf_bytes) {}

  TransportKind kind() const override { return TransportKind::Udpm; }

  bool publish(const std::string& channel, const void* data, int size) override {
    if (tx_.publish(channel, data, size)) return true;
    ++publish_errors_;
    return false;
  }

  void listen(const std::string&) override {
    if (!rx_) rx_ = std::make_unique<UdpmReceiver>(ep_, max_message_, batch_, recv_buf_);
  }
  int fd() const override { return rx_ ? rx_->fd() : -1; }
  int receive(int max_datagrams, LcmSink sink, void* user) override {
    return rx_ ? rx_->receive(max_datagrams, sink, user) : 0;
  }

  UdpmReceiver::Counters receive_counters() const override { return rx_ ? rx_->counters() : UdpmReceiver::Counters{}; }
  int64_t kernel_drops() const override { return rx_ ? rx_->kernel_drops() : 0; }
  int recv_buf_bytes() const override { return rx_ ? rx_->recv_buf_bytes() : 0; }

  bool filter_received(const std::vector<std::string>& channels) override {
    return rx_ && attach_receive_filter(rx_->fd(), tx_.port(), channels);
  }

 private:
  UdpmEndpoint ep_;
  UdpmSender tx_;
  std::unique_ptr<UdpmReceiver> rx_;
  int max_message_, batch_, recv_buf_;
};

}  // namespace

std::unique_ptr<Transport> open_udpm_transport(const std::string& url, int max_message_bytes, int recv_batch,
                                               int default_recv_buf_bytes, int min_recv_buf_bytes) {
  UdpmEndpoint ep;
  std::string err;
  if (!parse_udpm_url(url, ep, err)) throw std::runtime_error(err);
  if (min_recv_buf_bytes > 0) ep.recv_buf_bytes = std::max(ep.recv_buf_bytes, min_recv_buf_bytes);
  return std::make_unique<UdpmTransport>(ep, max_message_bytes, recv_batch, default_recv_buf_bytes);
}

}  // namespace hdrac::common
