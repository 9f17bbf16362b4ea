// The transport seam's own hazards: a peer that stops reading must cost bounded memory and be cut
// off in bounded time, the kernel must probe idle connections, and bulk frames shared by many
// channels must neither hold an ack back nor let one slow reader stall the others.
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/socket.h>

#include <atomic>
#include <chrono>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include <boost/asio/executor_work_guard.hpp>
#include <boost/asio/io_context.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <gtest/gtest.h>

#include "common/net/bulk_write_gate.h"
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

// A frame as the channel sends it: 4-byte big-endian length, then `n` bytes of `fill`.
std::shared_ptr<const std::string> Frame(std::size_t n, char fill) {
  std::string frame(4 + n, fill);
  for (int i = 0; i < 4; ++i) frame[i] = static_cast<char>((n >> (8 * (3 - i))) & 0xff);
  return std::make_shared<const std::string>(std::move(frame));
}

// Reads `n` bytes from `fd` before `deadline`; false when they did not all come.
bool ReadExactly(int fd, char* out, std::size_t n, std::chrono::steady_clock::time_point deadline) {
  while (n > 0) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now());
    if (left.count() <= 0) return false;
    pollfd p{fd, POLLIN, 0};
    if (::poll(&p, 1, static_cast<int>(left.count())) <= 0) return false;
    const ssize_t got = ::recv(fd, out, n, 0);
    if (got <= 0) return false;
    out += got;
    n -= static_cast<std::size_t>(got);
  }
  return true;
}

// Reads one frame from the bare peer socket; empty when nothing complete came within `timeout_s`.
std::string ReadFrame(tcp::socket& peer, double timeout_s) {
  const auto deadline = std::chrono::steady_clock::now() +
                        std::chrono::duration_cast<std::chrono::steady_clock::duration>(std::chrono::duration<double>(timeout_s));
  unsigned char header[4];
  if (!ReadExactly(peer.native_handle(), reinterpret_cast<char*>(header), 4, deadline)) return "";
  const std::size_t n = (std::size_t{header[0]} << 24) | (std::size_t{header[1]} << 16) |
                        (std::size_t{header[2]} << 8) | header[3];
  std::string body(n, '\0');
  return ReadExactly(peer.native_handle(), body.data(), n, deadline) ? body : "";
}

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

TEST(BulkWriteGateTest, SlotsGoFirstComeFirstServedAndPassOverWaitersThatLeft) {
  BulkWriteGate gate(1);
  std::vector<std::string> granted;
  ASSERT_TRUE(gate.Acquire([] { return true; }));
  EXPECT_FALSE(gate.Acquire([&] { granted.push_back("a"); return true; }));
  EXPECT_FALSE(gate.Acquire([&] { granted.push_back("gone"); return false; }));  // its channel closed
  EXPECT_FALSE(gate.Acquire([&] { granted.push_back("c"); return true; }));
  EXPECT_EQ(gate.waiting(), 3u);
  gate.Release();
  EXPECT_EQ(granted, (std::vector<std::string>{"a"}));
  gate.Release();
  EXPECT_EQ(granted, (std::vector<std::string>{"a", "gone", "c"}));
  EXPECT_EQ(gate.free_slots(), 0u);
  gate.Release();
  EXPECT_EQ(gate.free_slots(), 1u);
  EXPECT_EQ(gate.waiting(), 0u);
}

TEST(FramedChannelTest, AnAckOvertakesABulkFrameThatWaitsForTheGate) {
  ChannelPair pair;
  auto gate = std::make_shared<BulkWriteGate>(1);
  ASSERT_TRUE(gate->Acquire([] { return true; }));  // another session is writing its stereo pair
  ChannelOptions options;
  options.bulk_gate = gate;
  auto channel = std::make_shared<FramedChannel>(pair.TakeServer(), options);
  channel->Start([](std::string) {}, [](const std::string&) {});
  // The camera's frame is queued first; ungated it would be on the wire before the ack.
  channel->SendLatest(1, Frame(256u << 10, 'p'));
  channel->SendReliable(Frame(40, 'a'));
  channel->SendLatest(2, Frame(200, 't'));  // telemetry: small, never gated
  const std::string first = ReadFrame(pair.peer(), 5.0);
  const std::string second = ReadFrame(pair.peer(), 5.0);
  ASSERT_FALSE(first.empty());
  ASSERT_FALSE(second.empty());
  EXPECT_EQ(first, std::string(40, 'a')) << "the ack waited behind a frame of " << first.size() << " bytes";
  EXPECT_EQ(second, std::string(200, 't'));
  ASSERT_TRUE(WaitFor([&] { return gate->waiting() == 1; }, 5.0)) << "the bulk frame did not ask the gate";
  gate->Release();  // the other session's write ended: this one's turn
  EXPECT_EQ(ReadFrame(pair.peer(), 5.0).size(), 256u << 10);
  ASSERT_TRUE(WaitFor([&] { return gate->free_slots() == 1; }, 5.0)) << "the slot was not given back";
}

TEST(FramedChannelTest, AReaderThatStallsGivesTheBulkSlotBackSoOthersStillGetTheirs) {
  ChannelPair stalled, reading;
  auto gate = std::make_shared<BulkWriteGate>(1);
  ChannelOptions options;
  options.bulk_gate = gate;
  options.bulk_slot_s = 0.5;
  options.write_timeout_s = 0;  // only the slot's own deadline may free it
  auto slow = std::make_shared<FramedChannel>(stalled.TakeServer(), options);
  auto fast = std::make_shared<FramedChannel>(reading.TakeServer(), options);
  slow->Start([](std::string) {}, [](const std::string&) {});
  fast->Start([](std::string) {}, [](const std::string&) {});
  // Far more than the socket buffers hold: the stalled peer's write never finishes.
  slow->SendLatest(1, Frame(32u << 20, 'p'));
  ASSERT_TRUE(WaitFor([&] { return gate->free_slots() == 0; }, 5.0));
  fast->SendLatest(1, Frame(64u << 10, 'q'));
  EXPECT_EQ(ReadFrame(reading.peer(), 5.0).size(), 64u << 10)
      << "one stalled reader held every other channel's camera frames back";
  slow->Close("test over");
  fast->Close("test over");
  ASSERT_TRUE(WaitFor([&] { return gate->free_slots() == 1; }, 5.0));
}

}  // namespace
}  // namespace rover
