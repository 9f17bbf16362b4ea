#pragma once

#include <cstddef>
#include <cstdint>
#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>

#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/ssl/context.hpp>
#include <boost/asio/ssl/stream.hpp>
#include <boost/asio/steady_timer.hpp>
#include <boost/asio/strand.hpp>

#include "common/net/bulk_write_gate.h"
#include "common/net/tls.h"

namespace rover {

struct ChannelOptions {
  std::uint32_t max_frame_bytes = 16u << 20;
  // Reliable frames (acks, events, replies) waiting to be written before the peer counts as too
  // slow and the channel closes. Latest-only frames never count: they are replaced, not queued.
  std::size_t max_pending_reliable = 1024;
  // The same bound in bytes: an ack can carry an image, so a count alone bounds nothing.
  std::size_t max_pending_reliable_bytes = 64u << 20;
  // One write that has not finished after this long closes the channel: a peer that stopped
  // reading must not hold the connection (and its authority) open forever. 0: no limit.
  double write_timeout_s = 10.0;
  // TCP keepalive: probes after this much idle time, so a peer gone without a word is noticed by
  // the kernel too. 0: off.
  double keepalive_idle_s = 10.0;
  // TLS: with a context the channel runs TLS over the socket, as server or client. The client
  // checks that the server's certificate names `tls_host`.
  std::shared_ptr<boost::asio::ssl::context> tls;
  bool tls_server = true;
  std::string tls_host;
  double handshake_timeout_s = 5.0;
  // Shared by the channels of one server: latest-lane frames of at least bulk_min_bytes are written
  // only while this channel holds one of the gate's slots (bulk_write_gate.h). Reliable frames
  // and small latest frames never wait for it. Null: no gate.
  std::shared_ptr<BulkWriteGate> bulk_gate;
  std::size_t bulk_min_bytes = 16u << 10;  // one TLS record: below it a frame costs what an ack costs
  // A slot is given back after this long even when its write has not finished, so a consumer that
  // reads slowly cannot stall everyone else's camera stream. 0: held until the write ends.
  double bulk_slot_s = 0.05;
};

// One framed, bidirectional connection: 4-byte big-endian length + payload, both ways, over plain
// TCP or TLS 1.3 with mutual certificates (ChannelOptions::tls).
//
// Two send lanes keep a slow reader from stalling the sender or growing memory without bound:
// reliable frames are queued in order and never dropped (overflow, by count or bytes, closes the
// channel instead), and "latest" frames keep only the newest frame per lane (stale telemetry is
// dropped). A write that blocks past write_timeout_s closes the channel.
//
// All socket work runs on the channel's strand. The public methods are safe from any thread and
// never run inline (they post), so a caller holding its own lock cannot be re-entered. The
// transport lives here alone: TLS and plain TCP differ only inside this class.
class FramedChannel : public std::enable_shared_from_this<FramedChannel> {
 public:
  using FrameHandler = std::function<void(std::string payload)>;
  using CloseHandler = std::function<void(const std::string& reason)>;
  // Told of a frame header over the limit. Reading has stopped (the stream cannot be trusted past
  // it); the owner may still send a last word and close.
  using OversizeHandler = std::function<void(const std::string& reason)>;
  using Strand = boost::asio::strand<boost::asio::any_io_executor>;
  using SslStream = boost::asio::ssl::stream<boost::asio::ip::tcp::socket>;

  FramedChannel(boost::asio::ip::tcp::socket socket, ChannelOptions options);
  ~FramedChannel();

  // Runs the TLS handshake (when TLS is on), then starts reading. Frames sent before the handshake
  // ends wait for it. on_frame runs on the strand for every complete payload; on_close runs once,
  // on the strand, when the channel closes for any reason (handshake refused, peer gone, error,
  // Close). Without an on_oversize handler an oversize frame closes the channel at once.
  void Start(FrameHandler on_frame, CloseHandler on_close, OversizeHandler on_oversize = nullptr);

  void SendReliable(std::shared_ptr<const std::string> frame);
  void SendLatest(int lane, std::shared_ptr<const std::string> frame);

  // Changes the frame limit for frames whose header is read from now on (e.g. small before the
  // hello, the negotiated limit after). Thread-safe.
  void SetMaxFrameBytes(std::uint32_t max_frame_bytes);

  // Writes what is already queued, then closes. Used for a last word such as a refusal. The write
  // timeout still applies: a peer that does not read its last word is cut off.
  void CloseAfterFlush(std::string reason);
  void Close(std::string reason);

  const Strand& strand() const { return strand_; }
  const std::string& remote_endpoint() const { return remote_endpoint_; }
  // The peer's verified certificate. Set before the first frame is delivered; read it on the strand.
  const PeerIdentity& peer() const { return peer_; }
  // The socket's own descriptor, for tests that check its options.
  int native_handle_for_testing() { return Socket().native_handle(); }

 private:
  boost::asio::ip::tcp::socket& Socket() { return tls_ ? tls_->next_layer() : *plain_; }
  void Handshake();
  void ReadHeader();
  void ReadBody(std::uint32_t length);
  void WriteNext();
  void ArmTimer(double seconds, std::string reason);
  bool IsBulk(const std::string& frame) const {
    return options_.bulk_gate && frame.size() >= options_.bulk_min_bytes;
  }
  // True when this channel holds a slot of the gate now; otherwise WriteNext runs again once the
  // gate grants one.
  bool RequestBulkSlot();
  void HoldBulkSlot();
  void ReleaseBulkSlot();
  void Shutdown(const std::string& reason);

  std::optional<boost::asio::ip::tcp::socket> plain_;
  std::optional<SslStream> tls_;
  Strand strand_;
  ChannelOptions options_;
  std::string remote_endpoint_;
  PeerIdentity peer_;
  FrameHandler on_frame_;
  CloseHandler on_close_;
  OversizeHandler on_oversize_;
  boost::asio::steady_timer timer_;  // the handshake's, then each write's deadline
  std::uint64_t timer_generation_ = 0;

  bool ready_ = false;  // handshake done (or plain TCP): writes may go
  unsigned char header_[4] = {};
  std::string body_;
  std::deque<std::shared_ptr<const std::string>> reliable_;
  std::size_t reliable_bytes_ = 0;
  std::map<int, std::shared_ptr<const std::string>> latest_;
  std::shared_ptr<const std::string> writing_;
  bool writing_bulk_ = false;
  bool bulk_slot_ = false;     // holds one of the gate's slots
  bool bulk_waiting_ = false;  // asked the gate, not granted yet
  boost::asio::steady_timer bulk_timer_;  // gives the slot back after bulk_slot_s
  std::uint64_t bulk_generation_ = 0;
  bool close_after_flush_ = false;
  std::string close_reason_;
  bool closed_ = false;
};

}  // namespace rover
