#include "rover_server/server/session.h"

#include <algorithm>

#include <boost/asio/dispatch.hpp>
#include <spdlog/spdlog.h>

#include "common/framing/frame_codec.h"

namespace rover {

namespace asio = boost::asio;

namespace {
std::chrono::steady_clock::duration Seconds(double s) {
  return std::chrono::duration_cast<std::chrono::steady_clock::duration>(
      std::chrono::duration<double>(s));
}
}  // namespace

namespace {
ChannelOptions SessionChannelOptions(const proto::ServerOptions& o, std::shared_ptr<asio::ssl::context> tls,
                                     std::shared_ptr<BulkWriteGate> bulk_gate) {
  ChannelOptions c;
  // Until the hello is welcomed only small frames are read: a stranger's 4-byte header must not
  // make the server allocate megabytes.
  c.max_frame_bytes = std::min(o.max_frame_bytes(), o.max_hello_frame_bytes());
  c.max_pending_reliable = o.max_pending_reliable();
  c.max_pending_reliable_bytes = o.max_pending_reliable_bytes();
  c.write_timeout_s = o.write_timeout_s();
  c.keepalive_idle_s = o.keepalive_idle_s();
  c.handshake_timeout_s = o.handshake_timeout_s();
  c.tls = std::move(tls);
  c.tls_server = true;
  c.bulk_gate = std::move(bulk_gate);
  c.bulk_slot_s = o.bulk_slot_s();
  return c;
}
}  // namespace

Session::Session(asio::ip::tcp::socket socket, const proto::ServerOptions& options,
                 std::uint32_t client_id, SessionHost* host, std::shared_ptr<asio::ssl::context> tls,
                 std::shared_ptr<BulkWriteGate> bulk_gate)
    : options_(options), client_id_(client_id), host_(host),
      channel_(std::make_shared<FramedChannel>(std::move(socket),
                                               SessionChannelOptions(options, std::move(tls), std::move(bulk_gate)))),
      hello_timer_(channel_->strand()), heartbeat_timer_(channel_->strand()), link_timer_(channel_->strand()),
      last_heard_(std::chrono::steady_clock::now()), tokens_(options.command_burst()),
      tokens_at_(std::chrono::steady_clock::now()) {}

bool Session::TakeCommandToken() {
  if (options_.commands_per_s() <= 0) return true;
  const auto now = std::chrono::steady_clock::now();
  tokens_ = std::min<double>(options_.command_burst(),
                             tokens_ + options_.commands_per_s() * std::chrono::duration<double>(now - tokens_at_).count());
  tokens_at_ = now;
  if (tokens_ < 1.0) return false;
  tokens_ -= 1.0;
  return true;
}

void Session::Start() {
  auto self = shared_from_this();
  // The channel's handlers hold the session weakly: the session owns the channel, so a strong
  // hold would be a cycle that only the channel's close breaks, and a server stopped with
  // clients still connected (its io_context stopped before their goodbyes went out) would leak
  // every such session. Whoever owns the session (the server's table) keeps it alive.
  std::weak_ptr<Session> weak = self;
  channel_->Start(
      [weak](std::string payload) {
        if (auto session = weak.lock()) session->OnFrame(std::move(payload));
      },
      [weak](const std::string& reason) {
        auto session = weak.lock();
        if (!session) return;
        session->closing_ = true;
        session->hello_timer_.cancel();
        session->heartbeat_timer_.cancel();
        session->link_timer_.cancel();
        session->host_->OnSessionClosed(*session, reason, session->link_lost_);
      },
      [weak](const std::string& reason) {
        auto session = weak.lock();
        if (!session) return;
        spdlog::warn("client {} ({}): {}", session->client_id_, session->remote_endpoint(), reason);
        session->Refuse(proto::REASON_FRAME_TOO_LARGE, reason);
      });
  asio::dispatch(channel_->strand(), [self] {
    self->hello_timer_.expires_after(Seconds(self->options_.hello_timeout_s()));
    self->hello_timer_.async_wait([self](boost::system::error_code ec) {
      if (ec || self->welcomed_ || self->closing_) return;
      self->Refuse(proto::REASON_PROTOCOL_VIOLATION, "no hello within " +
                                                         std::to_string(self->options_.hello_timeout_s()) + " s");
    });
  });
}

void Session::Send(const proto::Envelope& envelope) {
  host_->OnSessionSending(*this, envelope);
  StatusOr<std::string> frame = EncodeFrameChecked(envelope, options_.max_frame_bytes());
  if (!frame.ok()) {
    spdlog::error("client {}: not sent: {}", client_id_, frame.status().message());
    return;
  }
  channel_->SendReliable(std::make_shared<const std::string>(std::move(frame).value()));
}

void Session::Refuse(proto::Reason reason, const std::string& message) {
  proto::Envelope envelope = NewEnvelope();
  envelope.mutable_refusal()->set_reason(reason);
  envelope.mutable_refusal()->set_message(message);
  Send(envelope);
  channel_->CloseAfterFlush(message);
}

void Session::SendEvent(proto::Severity severity, const std::string& text) {
  proto::Envelope envelope = NewEnvelope();
  envelope.mutable_event()->set_severity(severity);
  envelope.mutable_event()->set_source("server");
  envelope.mutable_event()->set_text(text);
  Send(envelope);
}

void Session::OnFrame(std::string payload) {
  if (closing_) return;
  last_heard_ = std::chrono::steady_clock::now();
  proto::Envelope envelope;
  if (Status status = DecodeEnvelope(payload, &envelope); !status.ok()) {
    spdlog::warn("client {} ({}): malformed frame: {}", client_id_, remote_endpoint(), status.message());
    closing_ = true;
    Refuse(proto::REASON_MALFORMED, "malformed frame: " + status.message());
    return;
  }
  host_->OnSessionReceived(*this, envelope);
  if (!welcomed_) {
    OnHelloFrame(envelope);
    return;
  }
  switch (envelope.body_case()) {
    case proto::Envelope::kHeartbeat:
      return;  // arrival alone keeps the link alive
    case proto::Envelope::kCommand:
      host_->OnCommand(*this, envelope.command());
      return;
    case proto::Envelope::BODY_NOT_SET:
      SendEvent(proto::SEVERITY_WARNING_LO,
                "ignored a message of a kind this server does not know (newer protocol?)");
      return;
    default:
      SendEvent(proto::SEVERITY_WARNING_LO,
                "ignored a '" +
                    envelope.GetDescriptor()->FindFieldByNumber(envelope.body_case())->name() +
                    "' message: clients may send heartbeat and command only");
      return;
  }
}

void Session::OnHelloFrame(const proto::Envelope& envelope) {
  if (envelope.body_case() != proto::Envelope::kHello) {
    closing_ = true;
    Refuse(proto::REASON_PROTOCOL_VIOLATION, "the first message must be a hello");
    return;
  }
  const proto::Hello& hello = envelope.hello();
  if (hello.protocol_version() != proto::PROTOCOL_VERSION_CURRENT) {
    const std::string message = "protocol version mismatch: server speaks " +
                                std::to_string(proto::PROTOCOL_VERSION_CURRENT) + ", client " +
                                std::to_string(hello.protocol_version());
    spdlog::warn("client {} ({}): {}", client_id_, remote_endpoint(), message);
    closing_ = true;
    Refuse(proto::REASON_VERSION_MISMATCH, message);
    return;
  }
  client_name_ = hello.client_name().substr(0, 64);
  hello_timer_.cancel();
  proto::Envelope reply = NewEnvelope();
  proto::Welcome* welcome = reply.mutable_welcome();
  welcome->set_protocol_version(proto::PROTOCOL_VERSION_CURRENT);
  welcome->set_server_name(options_.server_name());
  welcome->set_client_id(client_id_);
  welcome->set_heartbeat_period_s(options_.heartbeat_period_s());
  welcome->set_heartbeats_until_lost(options_.heartbeats_until_lost());
  welcome->set_max_frame_bytes(options_.max_frame_bytes());
  host_->OnHello(*this, hello, welcome);
  Send(reply);
  channel_->SetMaxFrameBytes(options_.max_frame_bytes());
  welcomed_ = true;
  host_->OnWelcomed(*this);
  OnHeartbeatTick();
  ArmLinkWatchdog();
}

void Session::ArmLinkWatchdog() {
  if (closing_) return;
  const auto limit = Seconds(options_.heartbeat_period_s() * options_.heartbeats_until_lost());
  const auto silence = std::chrono::steady_clock::now() - last_heard_;
  if (silence > limit) {
    link_lost_ = true;
    closing_ = true;
    const double silent_s = std::chrono::duration<double>(silence).count();
    spdlog::warn("client {} ({}): link lost, silent for {:.1f} s", client_id_, remote_endpoint(), silent_s);
    Refuse(proto::REASON_LINK_LOST, "link lost: no message for " + std::to_string(silent_s) + " s");
    return;
  }
  // A millisecond past the deadline, so the check above sees the silence exceed it.
  link_timer_.expires_at(last_heard_ + limit + std::chrono::milliseconds(1));
  link_timer_.async_wait([self = shared_from_this()](boost::system::error_code ec) {
    if (!ec) self->ArmLinkWatchdog();
  });
}

void Session::OnHeartbeatTick() {
  if (closing_) return;
  const double period = options_.heartbeat_period_s();
  proto::Envelope envelope = NewEnvelope();
  envelope.mutable_heartbeat()->set_count(++heartbeats_sent_);
  Send(envelope);
  heartbeat_timer_.expires_after(Seconds(period));
  heartbeat_timer_.async_wait([self = shared_from_this()](boost::system::error_code ec) {
    if (!ec) self->OnHeartbeatTick();
  });
}

}  // namespace rover
