#pragma once

#include <cstddef>
#include <cstdint>
#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <string>

#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/strand.hpp>

namespace rover {

struct ChannelOptions {
  std::uint32_t max_frame_bytes = 16u << 20;
  // Reliable frames (acks, events, replies) waiting to be written before the peer counts as too
  // slow and the channel closes. Latest-only frames never count: they are replaced, not queued.
  std::size_t max_pending_reliable = 1024;
};

// One framed, bidirectional TCP connection: 4-byte big-endian length + payload, both ways.
//
// Two send lanes keep a slow reader from stalling the sender or growing memory without bound:
// reliable frames are queued in order and never dropped (overflow closes the channel instead), and
// "latest" frames keep only the newest frame per lane (stale telemetry is dropped).
//
// All socket work runs on the channel's strand. The public methods are safe from any thread and
// never run inline (they post), so a caller holding its own lock cannot be re-entered. The
// transport lives here alone, so TLS can replace the plain socket in one place.
class FramedChannel : public std::enable_shared_from_this<FramedChannel> {
 public:
  using FrameHandler = std::function<void(std::string payload)>;
  using CloseHandler = std::function<void(const std::string& reason)>;
  // Told of a frame header over the limit. Reading has stopped (the stream cannot be trusted past
  // it); the owner may still send a last word and close.
  using OversizeHandler = std::function<void(const std::string& reason)>;
  using Strand = boost::asio::strand<boost::asio::any_io_executor>;

  FramedChannel(boost::asio::ip::tcp::socket socket, ChannelOptions options);

  // Starts reading. on_frame runs on the strand for every complete payload; on_close runs once, on
  // the strand, when the channel closes for any reason (peer gone, error, Close). Without an
  // on_oversize handler an oversize frame closes the channel at once.
  void Start(FrameHandler on_frame, CloseHandler on_close, OversizeHandler on_oversize = nullptr);

  void SendReliable(std::shared_ptr<const std::string> frame);
  void SendLatest(int lane, std::shared_ptr<const std::string> frame);

  // Writes what is already queued, then closes. Used for a last word such as a refusal.
  void CloseAfterFlush(std::string reason);
  void Close(std::string reason);

  const Strand& strand() const { return strand_; }
  const std::string& remote_endpoint() const { return remote_endpoint_; }

 private:
  void ReadHeader();
  void ReadBody(std::uint32_t length);
  void WriteNext();
  void Shutdown(const std::string& reason);

  boost::asio::ip::tcp::socket socket_;
  Strand strand_;
  ChannelOptions options_;
  std::string remote_endpoint_;
  FrameHandler on_frame_;
  CloseHandler on_close_;
  OversizeHandler on_oversize_;

  unsigned char header_[4] = {};
  std::string body_;
  std::deque<std::shared_ptr<const std::string>> reliable_;
  std::map<int, std::shared_ptr<const std::string>> latest_;
  std::shared_ptr<const std::string> writing_;
  bool close_after_flush_ = false;
  std::string close_reason_;
  bool closed_ = false;
};

}  // namespace rover
