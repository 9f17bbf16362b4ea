#include "rover_server/server/session.h"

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

Session::Session(asio::ip::tcp::socket socket, const proto::ServerOptions& options,
                 std::uint32_t client_id, SessionHost* host)
    : options_(options), client_id_(client_id), host_(host),
      channel_(std::make_shared<FramedChannel>(
          std::move(socket), ChannelOptions{options.max_frame_bytes(), options.max_pending_reliable()})),
      hello_timer_(channel_->strand()), heartbeat_timer_(channel_->strand()), link_timer_(channel_->strand()),
      last_heard_(std::chrono::steady_clock::now()) {}

void Session::Start() {
  auto self = shared_from_this();
  channel_->Start(
      [self](std::string payload) { self->OnFrame(std::move(payload)); },
      [self](const std::string& reason) {
        self->closing_ = true;
        self->hello_timer_.cancel();
        self->heartbeat_timer_.cancel();
        self->link_timer_.cancel();
        self->host_->OnSessionClosed(*self, reason, self->link_lost_);
      },
      [self](const std::string& reason) {
        spdlog::warn("client {} ({}): {}", self->client_id_, self->remote_endpoint(), reason);
        self->Refuse(proto::REASON_FRAME_TOO_LARGE, reason);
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
  channel_->SendReliable(std::make_shared<const std::string>(EncodeFrame(envelope)));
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
