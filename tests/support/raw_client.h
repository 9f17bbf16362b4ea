#pragma once

#include <functional>
#include <optional>
#include <string>

#include "proto/envelope.pb.h"

namespace rover::testing {

// A bare TCP client speaking the framing by hand, for feeding the server bad input and for
// playing a slow or silent peer. Every read is bounded.
class RawClient {
 public:
  explicit RawClient(int port);
  ~RawClient();

  bool connected() const { return fd_ >= 0; }
  void SendBytes(const std::string& bytes);
  void SendEnvelope(const proto::Envelope& envelope);
  void SendHello(bool request_authority = true, std::uint32_t version = 1);

  // Reads the next envelope, or nothing on timeout or close.
  std::optional<proto::Envelope> Read(double timeout_s);
  // Reads until `match` accepts an envelope; returns it, or nothing on timeout or close.
  std::optional<proto::Envelope> ReadUntil(const std::function<bool(const proto::Envelope&)>& match,
                                           double timeout_s);
  // True once the server has closed the connection (reads drained), within timeout_s.
  bool WaitClosed(double timeout_s);

 private:
  bool Fill(std::size_t bytes, double timeout_s);
  int fd_ = -1;
  std::string buffer_;
  bool eof_ = false;
};

}  // namespace rover::testing
