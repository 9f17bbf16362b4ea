// The transport seam's own hazards: a peer that stops reading must cost bounded memory and be cut
// off in bounded time, and the kernel must probe idle connections.
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <sys/socket.h>

#include <atomic>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include <boost/asio/executor_work_guard.hpp>
#include <boost/asio/io_context.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <gtest/gtest.h>

#include "common/net/framed_channel.h"
#include "tests/support/wait_for.h"

namespace rover {
namespace {

namespace asio = boost::asio;
using asio::ip::tcp;
using testing::WaitFor;

// A connected pair on loopback: `server` is handed to a FramedChannel, `peer` stays a bare socket
// the test reads (or not) by hand.
class ChannelPair {
 public:
  ChannelPair() : work_(asio::make_work_guard(io_)) {
    tcp::acceptor acceptor(io_, tcp::endpoint(asio::ip::address_v4::loopback(), 0));
    peer_ = std::make_unique<tcp::socket>(io_);
    // A small receive buffer so "the peer stopped reading" fills up after little data.
    peer_->open(tcp::v4());
    peer_->set_option(asio::socket_base::receive_buffer_size(16 * 1024));
    peer_->connect(acceptor.local_endpoint());
    server_ = std::make_unique<tcp::socket>(acceptor.accept());
    thread_ = std::thread([this] { io_.run(); });
  }
  ~ChannelPair() {
    work_.reset();
    io_.stop();
    thread_.join();
  }
  tcp::socket TakeServer() { return std::move(*server_); }
  tcp::socket& peer() { return *peer_; }

 private:
  asio::io_context io_;
  asio::executor_work_guard<asio::io_context::executor_type> work_;
  std::unique_ptr<tcp::socket> peer_, server_;
  std::thread thread_;
};

struct Closed {
  std::mutex mutex;
  std::string reason;
  std::atomic<bool> done{false};
  void Set(const std::string& r) {
    std::lock_guard<std::mutex> lock(mutex);
    reason = r;
    done = true;
  }
  std::string Reason() {
    std::lock_guard<std::mutex> lock(mutex);
    return reason;
  }
};

std::shared_ptr<const std::string> Bytes(std::size_t n) { return std::make_shared<const std::string>(n, 'x'); }

TEST(FramedChannelTest, ReliableQueueIsBoundedByBytesNotOnlyByCount) {
  ChannelPair pair;
  ChannelOptions options;
  options.max_pending_reliable = 1024;            // the count alone would allow a gigabyte here
  options.max_pending_reliable_bytes = 8u << 20;  // 8 MiB
  options.write_timeout_s = 0;                    // only the queue bound may close it
  auto channel = std::make_shared<FramedChannel>(pair.TakeServer(), options);
  auto closed = std::make_shared<Closed>();
  channel->Start([](std::string) {}, [closed](const std::string& r) { closed->Set(r); });
  // The peer never reads: 64 frames of 1 MiB, each the size of an ack carrying an image.
  for (int i = 0; i < 64; ++i) channel->SendReliable(Bytes(1u << 20));
  ASSERT_TRUE(WaitFor([&] { return closed->done.load(); }, 10.0)) << "64 MiB queued for a peer that does not read";
  EXPECT_NE(closed->Reason().find("peer too slow"), std::string::npos) << closed->Reason();
}

TEST(FramedChannelTest, AWriteThatBlocksPastTheTimeoutClosesTheChannel) {
  ChannelPair pair;
  ChannelOptions options;
  options.write_timeout_s = 0.5;
  auto channel = std::make_shared<FramedChannel>(pair.TakeServer(), options);
  auto closed = std::make_shared<Closed>();
  channel->Start([](std::string) {}, [closed](const std::string& r) { closed->Set(r); });
  // Far more than the socket buffers hold; the peer never reads, so the write blocks.
  channel->SendReliable(Bytes(32u << 20));
  channel->CloseAfterFlush("refused");
  ASSERT_TRUE(WaitFor([&] { return closed->done.load(); }, 5.0)) << "a write to a frozen peer never ended";
  EXPECT_NE(closed->Reason().find("write timed out"), std::string::npos) << closed->Reason();
}

TEST(FramedChannelTest, TcpKeepaliveIsOnWithTheConfiguredIdleTime) {
  ChannelPair pair;
  ChannelOptions options;
  options.keepalive_idle_s = 7;
  auto channel = std::make_shared<FramedChannel>(pair.TakeServer(), options);
  const int fd = channel->native_handle_for_testing();
  int on = 0, idle = 0;
  socklen_t size = sizeof(int);
  ASSERT_EQ(getsockopt(fd, SOL_SOCKET, SO_KEEPALIVE, &on, &size), 0);
  EXPECT_EQ(on, 1);
  size = sizeof(int);
  ASSERT_EQ(getsockopt(fd, IPPROTO_TCP, TCP_KEEPIDLE, &idle, &size), 0);
  EXPECT_EQ(idle, 7);
}

}  // namespace
}  // namespace rover
