#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <memory>
#include <string>

#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/steady_timer.hpp>

#include "common/net/framed_channel.h"
#include "proto/envelope.pb.h"
#include "proto/options.pb.h"

namespace rover {

class Session;

// What a session needs from the server it belongs to. Called on the session's strand.
class SessionHost {
 public:
  virtual ~SessionHost() = default;
  // Fills the welcome for an accepted hello (client id and role are decided by the host).
  virtual void OnHello(Session& session, const proto::Hello& hello, proto::Welcome* welcome) = 0;
  virtual void OnCommand(Session& session, const proto::Command& command) = 0;
  // The session is over; the host drops it. `link_lost` when heartbeats stopped.
  virtual void OnSessionClosed(Session& session, const std::string& reason, bool link_lost) = 0;
  // After the welcome went out: the session now receives broadcasts.
  virtual void OnWelcomed(Session& /*session*/) {}
  // Every envelope the session decoded, before it is handled, and every one it sends on its own
  // (welcome, heartbeats, refusals, its own events) just before it goes: for the archive.
  virtual void OnSessionReceived(Session& /*session*/, const proto::Envelope& /*envelope*/) {}
  virtual void OnSessionSending(Session& /*session*/, const proto::Envelope& /*envelope*/) {}
};

// One client connection: the hello handshake, heartbeats both ways and link-loss detection, and
// turning frames into calls on the host. Everything here runs on the channel's strand.
class Session : public std::enable_shared_from_this<Session> {
 public:
  // With `tls`, the connection runs TLS 1.3 and the client must present a certificate the
  // context accepts; without it, plain TCP (the server allows that on loopback only). `bulk_gate`
  // is the server's, shared by all its sessions (null: bulk frames are not gated).
  Session(boost::asio::ip::tcp::socket socket, const proto::ServerOptions& options,
          std::uint32_t client_id, SessionHost* host,
          std::shared_ptr<boost::asio::ssl::context> tls = nullptr,
          std::shared_ptr<BulkWriteGate> bulk_gate = nullptr);

  void Start();

  // Thread-safe senders. Reliable envelopes are never dropped; telemetry keeps only the newest.
  void SendReliable(std::shared_ptr<const std::string> frame) { channel_->SendReliable(std::move(frame)); }
  void SendLatest(int lane, std::shared_ptr<const std::string> frame) {
    channel_->SendLatest(lane, std::move(frame));
  }
  void Send(const proto::Envelope& envelope);

  // Sends a refusal with the reason, then closes. Thread-safe.
  void Refuse(proto::Reason reason, const std::string& message);

  std::uint32_t client_id() const { return client_id_; }
  const std::string& client_name() const { return client_name_; }
  const std::string& remote_endpoint() const { return channel_->remote_endpoint(); }
  // Whether the hello was accepted: only welcomed sessions receive broadcasts.
  bool welcomed() const { return welcomed_.load(); }
  // The client's verified certificate (on the strand: known from the hello on).
  const PeerIdentity& peer() const { return channel_->peer(); }
  // What the certificate lets this client be; decided by the host at the hello.
  proto::Role certificate_role() const { return certificate_role_.load(); }
  void set_certificate_role(proto::Role role) { certificate_role_ = role; }
  // The per-client command rate (a token bucket of ServerOptions.commands_per_s and
  // command_burst): true when this command may run. Called on the session's strand.
  bool TakeCommandToken();
  // Counts one more rate-limited command; returns the count.
  std::uint64_t CountRateLimited() { return ++rate_limited_; }

 private:
  void OnFrame(std::string payload);
  void OnHelloFrame(const proto::Envelope& envelope);
  void OnHeartbeatTick();
  // Declares the link lost the moment the silence passes heartbeats_until_lost periods (not at the
  // next heartbeat tick, which could be a period later): re-armed at last_heard_ + that limit.
  void ArmLinkWatchdog();
  void SendEvent(proto::Severity severity, const std::string& text);

  proto::ServerOptions options_;
  std::uint32_t client_id_;
  SessionHost* host_;
  std::shared_ptr<FramedChannel> channel_;
  boost::asio::steady_timer hello_timer_;
  boost::asio::steady_timer heartbeat_timer_;
  boost::asio::steady_timer link_timer_;
  std::chrono::steady_clock::time_point last_heard_;
  std::uint64_t heartbeats_sent_ = 0;
  std::string client_name_;
  std::atomic<bool> welcomed_{false};
  bool link_lost_ = false;
  bool closing_ = false;
  std::atomic<proto::Role> certificate_role_{proto::ROLE_UNSPECIFIED};
  double tokens_ = 0.0;
  std::uint64_t rate_limited_ = 0;
  std::chrono::steady_clock::time_point tokens_at_;
};

}  // namespace rover
