#include "tests/support/raw_client.h"

#include <arpa/inet.h>
#include <chrono>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include "common/framing/frame_codec.h"

namespace rover::testing {

using Clock = std::chrono::steady_clock;

RawClient::RawClient(int port) {
  fd_ = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = htons(static_cast<std::uint16_t>(port));
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  if (connect(fd_, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)) != 0) {
    close(fd_);
    fd_ = -1;
  }
}

RawClient::~RawClient() {
  if (fd_ >= 0) close(fd_);
}

void RawClient::SendBytes(const std::string& bytes) {
  std::size_t sent = 0;
  while (fd_ >= 0 && sent < bytes.size()) {
    const ssize_t n = send(fd_, bytes.data() + sent, bytes.size() - sent, MSG_NOSIGNAL);
    if (n <= 0) return;
    sent += static_cast<std::size_t>(n);
  }
}

void RawClient::SendEnvelope(const proto::Envelope& envelope) { SendBytes(EncodeFrame(envelope)); }

void RawClient::SendHello(bool request_authority, std::uint32_t version) {
  proto::Envelope e = NewEnvelope();
  e.mutable_hello()->set_protocol_version(static_cast<proto::ProtocolVersion>(version));
  e.mutable_hello()->set_client_name("raw_client");
  e.mutable_hello()->set_request_authority(request_authority);
  SendEnvelope(e);
}

bool RawClient::Fill(std::size_t bytes, double timeout_s) {
  const auto deadline = Clock::now() + std::chrono::duration<double>(timeout_s);
  while (buffer_.size() < bytes) {
    if (eof_ || fd_ < 0) return false;
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now()).count();
    if (left <= 0) return false;
    pollfd p{fd_, POLLIN, 0};
    if (poll(&p, 1, static_cast<int>(left)) <= 0) return false;
    char buf[65536];
    const ssize_t n = recv(fd_, buf, sizeof(buf), 0);
    if (n <= 0) {
      eof_ = true;
      return false;
    }
    buffer_.append(buf, static_cast<std::size_t>(n));
  }
  return true;
}

std::optional<proto::Envelope> RawClient::Read(double timeout_s) {
  const auto deadline = Clock::now() + std::chrono::duration<double>(timeout_s);
  if (!Fill(kFrameHeaderBytes, timeout_s)) return std::nullopt;
  const std::uint32_t length = DecodeFrameLength(reinterpret_cast<const unsigned char*>(buffer_.data()));
  const double left = std::chrono::duration<double>(deadline - Clock::now()).count();
  if (!Fill(kFrameHeaderBytes + length, std::max(0.0, left))) return std::nullopt;
  proto::Envelope envelope;
  const bool ok = envelope.ParseFromArray(buffer_.data() + kFrameHeaderBytes, static_cast<int>(length));
  buffer_.erase(0, kFrameHeaderBytes + length);
  if (!ok) return std::nullopt;
  return envelope;
}

std::optional<proto::Envelope> RawClient::ReadUntil(const std::function<bool(const proto::Envelope&)>& match,
                                                    double timeout_s) {
  const auto deadline = Clock::now() + std::chrono::duration<double>(timeout_s);
  for (;;) {
    const double left = std::chrono::duration<double>(deadline - Clock::now()).count();
    if (left <= 0) return std::nullopt;
    std::optional<proto::Envelope> e = Read(left);
    if (!e) return std::nullopt;
    if (match(*e)) return e;
  }
}

bool RawClient::WaitClosed(double timeout_s) {
  const auto deadline = Clock::now() + std::chrono::duration<double>(timeout_s);
  while (!eof_) {
    const double left = std::chrono::duration<double>(deadline - Clock::now()).count();
    if (left <= 0) return false;
    buffer_.clear();
    Fill(1 << 20, left);  // drains until close or timeout
  }
  return true;
}

}  // namespace rover::testing
