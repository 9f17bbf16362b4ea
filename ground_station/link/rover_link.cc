#include "ground_station/link/rover_link.h"

#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <deque>
#include <map>
#include <mutex>
#include <thread>

#include <boost/asio/connect.hpp>
#include <boost/asio/executor_work_guard.hpp>
#include <boost/asio/io_context.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/post.hpp>
#include <boost/asio/steady_timer.hpp>

#include "common/framing/frame_codec.h"
#include "common/net/framed_channel.h"

namespace rover {

namespace asio = boost::asio;
using asio::ip::tcp;
using Clock = std::chrono::steady_clock;

namespace {
Clock::duration Seconds(double s) {
  return std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(s));
}
constexpr std::size_t kFinalAcksKept = 4096;
constexpr double kMinHeartbeatPeriodS = 0.05;
constexpr double kMaxHeartbeatPeriodS = 60.0;
std::int64_t NowNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(Clock::now().time_since_epoch()).count();
}
}  // namespace

const char* LinkStateName(LinkState state) {
  switch (state) {
    case LinkState::kDisconnected: return "disconnected";
    case LinkState::kConnecting: return "connecting";
    case LinkState::kConnected: return "connected";
  }
  return "unknown";
}

bool IsFinalAckState(proto::AckState state) {
  return state == proto::ACK_COMPLETED || state == proto::ACK_FAILED ||
         state == proto::ACK_CANCELLED || state == proto::ACK_REJECTED;
}

class RoverLink::Impl {
 public:
  explicit Impl(LinkOptions options)
      : options_(std::move(options)), work_(asio::make_work_guard(io_)), resolver_(io_),
        attempt_timer_(io_), heartbeat_timer_(io_), reconnect_timer_(io_) {
    if (!options_.tls.empty()) {
      auto context = MakeClientTlsContext(options_.tls);
      if (context.ok()) {
        tls_ = std::move(context).value();
      } else {
        tls_error_ = "TLS: " + context.status().message();
      }
    }
    thread_ = std::thread([this] { io_.run(); });
  }

  ~Impl() {
    Close();
    work_.reset();
    io_.stop();
    if (thread_.joinable()) thread_.join();
  }

  // --- public operations --------------------------------------------------------------------

  Status Connect() {
    if (!tls_error_.empty()) return Status::Error(tls_error_);
    std::unique_lock<std::mutex> lock(mutex_);
    closed_ = false;
    const std::uint64_t attempt = ++attempts_started_;
    lock.unlock();
    asio::post(io_, [this] { StartAttempt(); });
    lock.lock();
    const bool finished = cv_.wait_for(lock, Seconds(options_.connect_timeout_s + 1.0), [&] {
      return attempts_finished_ >= attempt;
    });
    if (state_ == LinkState::kConnected) return Status::Ok();
    return Status::Error(finished ? detail_ : "timed out connecting to " + Target());
  }

  void Start() {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      closed_ = false;
      ++attempts_started_;
    }
    asio::post(io_, [this] { StartAttempt(); });
  }

  void Close() {
    std::shared_ptr<FramedChannel> channel;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      closed_ = true;
      channel = channel_;
    }
    asio::post(io_, [this] {
      reconnect_timer_.cancel();
      heartbeat_timer_.cancel();
      if (attempt_in_flight_) FailAttempt(attempt_id_, "closed by the client");
    });
    if (channel) channel->Close("closed by the client");
  }

  StatusOr<std::uint32_t> Send(proto::Command command) {
    std::shared_ptr<FramedChannel> channel;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (state_ != LinkState::kConnected || !channel_) {
        return Status::Error("not connected to " + Target() + (detail_.empty() ? "" : ": " + detail_));
      }
      channel = channel_;
    }
    const std::uint32_t sequence = next_sequence_++;
    command.set_sequence(sequence);
    proto::Envelope envelope = NewEnvelope();
    *envelope.mutable_command() = std::move(command);
    channel->SendReliable(std::make_shared<const std::string>(EncodeFrame(envelope)));
    return sequence;
  }

  std::optional<proto::CommandAck> AwaitFinal(std::uint32_t sequence, double timeout_s) {
    std::unique_lock<std::mutex> lock(mutex_);
    const std::uint64_t connection = connection_generation_;
    cv_.wait_for(lock, Seconds(timeout_s), [&] {
      return finals_.count(sequence) > 0 || connection_generation_ != connection ||
             state_ != LinkState::kConnected;
    });
    auto it = finals_.find(sequence);
    if (it == finals_.end()) return std::nullopt;
    return it->second;
  }

  void SendRaw(std::string bytes) {
    std::shared_ptr<FramedChannel> channel;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      channel = channel_;
    }
    if (channel) channel->SendReliable(std::make_shared<const std::string>(std::move(bytes)));
  }

  LinkState state() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return state_;
  }
  std::string detail() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return detail_;
  }
  proto::Welcome welcome() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return welcome_;
  }
  std::optional<proto::Telemetry> latest_telemetry() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return telemetry_;
  }
  double SecondsSinceHeard() const {
    const auto heard = last_heard_ns_.load();
    if (heard == 0) return -1.0;
    return std::chrono::duration<double>(Clock::now().time_since_epoch() -
                                         std::chrono::nanoseconds(heard))
        .count();
  }

  std::function<void(const proto::Telemetry&)> on_telemetry_;
  std::function<void(const proto::Event&)> on_event_;
  std::function<void(const proto::CommandAck&)> on_ack_;
  std::function<void(LinkState, const std::string&)> on_state_;
  std::function<void(const proto::Envelope&)> on_data_;

 private:
  std::string Target() const { return options_.host + ":" + std::to_string(options_.port); }

  // Everything below runs on the I/O thread.

  void SetState(LinkState state, const std::string& detail) {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (state_ == state && detail_ == detail) return;
      state_ = state;
      detail_ = detail;
    }
    cv_.notify_all();
    if (on_state_) on_state_(state, detail);
  }

  void FinishAttempt() {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      attempts_finished_ = attempts_started_;
    }
    cv_.notify_all();
  }

  bool IsClosed() {
    std::lock_guard<std::mutex> lock(mutex_);
    return closed_;
  }

  void StartAttempt() {
    if (IsClosed()) return;
    if (!tls_error_.empty()) {
      SetState(LinkState::kDisconnected, tls_error_);
      FinishAttempt();
      return;
    }
    bool busy;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      busy = channel_ != nullptr || attempt_in_flight_;
      // Already connected: this attempt is done. Already connecting: that attempt's end ends it.
      if (busy && state_ == LinkState::kConnected) attempts_finished_ = attempts_started_;
    }
    if (busy) {
      cv_.notify_all();
      return;
    }
    attempt_in_flight_ = true;
    const std::uint64_t id = ++attempt_id_;
    SetState(LinkState::kConnecting, "connecting to " + Target());
    // Handlers hold the socket, so a socket given up on stays alive until they have run.
    auto socket = std::make_shared<tcp::socket>(io_);
    socket_ = socket;
    attempt_timer_.expires_after(Seconds(options_.connect_timeout_s));
    attempt_timer_.async_wait([this, id](boost::system::error_code ec) {
      if (!ec) FailAttempt(id, "timed out connecting to " + Target());
    });
    resolver_.async_resolve(
        options_.host, std::to_string(options_.port),
        [this, id, socket](boost::system::error_code ec, tcp::resolver::results_type results) {
          if (id != attempt_id_) return;
          if (ec) {
            FailAttempt(id, "cannot resolve " + options_.host + ": " + ec.message());
            return;
          }
          asio::async_connect(*socket, results,
                              [this, id, socket](boost::system::error_code ec, const tcp::endpoint&) {
                                if (id != attempt_id_) return;
                                if (ec) {
                                  FailAttempt(id, "cannot connect to " + Target() + ": " + ec.message());
                                  return;
                                }
                                OnTcpConnected(std::move(*socket));
                              });
        });
  }

  // Ends connection attempt `id` (if it is still the current one) with the reason.
  void FailAttempt(std::uint64_t id, const std::string& why) {
    if (id != attempt_id_ || !attempt_in_flight_) return;
    EndAttempt();
    std::shared_ptr<FramedChannel> channel;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      channel.swap(channel_);
      ++connection_generation_;  // the dropped channel's close handler must not report again
    }
    if (channel) channel->Close(why);
    SetState(LinkState::kDisconnected, why);
    FinishAttempt();
    ScheduleReconnect();
  }

  // The attempt is over, one way or the other: nothing of it may fire later.
  void EndAttempt() {
    ++attempt_id_;
    attempt_in_flight_ = false;
    attempt_timer_.cancel();
    resolver_.cancel();
    if (socket_) {
      boost::system::error_code ignored;
      socket_->close(ignored);
      socket_.reset();
    }
  }

  void ScheduleReconnect() {
    if (!options_.auto_reconnect || IsClosed()) return;
    reconnect_timer_.expires_after(Seconds(options_.reconnect_delay_s));
    reconnect_timer_.async_wait([this](boost::system::error_code ec) {
      if (!ec) StartAttempt();
    });
  }

  void OnTcpConnected(tcp::socket socket) {
    socket_.reset();
    ChannelOptions channel_options;
    channel_options.max_frame_bytes = options_.max_frame_bytes;
    channel_options.max_pending_reliable = 1u << 16;
    channel_options.max_pending_reliable_bytes = std::size_t{1} << 30;
    channel_options.tls = tls_;
    channel_options.tls_server = false;
    channel_options.tls_host = options_.host;
    channel_options.handshake_timeout_s = options_.connect_timeout_s;
    auto channel = std::make_shared<FramedChannel>(std::move(socket), channel_options);
    std::uint64_t generation;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      channel_ = channel;
      generation = ++connection_generation_;
    }
    refusal_.clear();
    last_heard_ns_ = NowNs();
    // The channel's strand lives on this link's single I/O thread, so its handlers run there too.
    channel->Start([this, generation](std::string payload) { OnFrame(generation, payload); },
                   [this, generation](const std::string& reason) { OnChannelClosed(generation, reason); });
    proto::Envelope hello = NewEnvelope();
    hello.mutable_hello()->set_protocol_version(static_cast<proto::ProtocolVersion>(
        options_.protocol_version_override.value_or(proto::PROTOCOL_VERSION_CURRENT)));
    hello.mutable_hello()->set_client_name(options_.client_name);
    hello.mutable_hello()->set_request_authority(options_.request_authority);
    channel->SendReliable(std::make_shared<const std::string>(EncodeFrame(hello)));
  }

  // Why a welcome cannot be used, or "" when it can. The heartbeat period drives a timer and the
  // link-loss test: zero, NaN or a microsecond would spin, an hour would never notice a loss.
  static std::string CheckWelcome(const proto::Welcome& w) {
    const double period = w.heartbeat_period_s();
    if (!std::isfinite(period) || period < kMinHeartbeatPeriodS || period > kMaxHeartbeatPeriodS) {
      return "heartbeat period " + std::to_string(period) + " s is outside [" +
             std::to_string(kMinHeartbeatPeriodS) + ", " + std::to_string(kMaxHeartbeatPeriodS) + "]";
    }
    if (w.heartbeats_until_lost() < 2 || w.heartbeats_until_lost() > 100) {
      return "heartbeats_until_lost " + std::to_string(w.heartbeats_until_lost()) + " is outside [2, 100]";
    }
    if (w.max_frame_bytes() < 1024 || w.max_frame_bytes() > kAbsoluteMaxFrameBytes) {
      return "max_frame_bytes " + std::to_string(w.max_frame_bytes()) + " is outside [1024, " +
             std::to_string(kAbsoluteMaxFrameBytes) + "]";
    }
    return "";
  }

  bool IsCurrent(std::uint64_t generation) {
    std::lock_guard<std::mutex> lock(mutex_);
    return generation == connection_generation_ && channel_ != nullptr;
  }

  void OnFrame(std::uint64_t generation, const std::string& payload) {
    if (!IsCurrent(generation)) return;
    last_heard_ns_ = NowNs();
    proto::Envelope envelope;
    if (!DecodeEnvelope(payload, &envelope).ok()) return;  // a server bug; keep the link
    switch (envelope.body_case()) {
      case proto::Envelope::kWelcome: {
        const proto::Welcome& w = envelope.welcome();
        if (std::string bad = CheckWelcome(w); !bad.empty()) {
          refusal_ = "unusable welcome from the server: " + bad;
          std::shared_ptr<FramedChannel> channel;
          {
            std::lock_guard<std::mutex> lock(mutex_);
            channel = channel_;
          }
          if (channel) channel->Close(refusal_);
          return;
        }
        EndAttempt();
        {
          std::lock_guard<std::mutex> lock(mutex_);
          welcome_ = w;
          if (w.has_telemetry()) telemetry_ = w.telemetry();
          if (channel_) channel_->SetMaxFrameBytes(w.max_frame_bytes());
        }
        SetState(LinkState::kConnected, "connected to " + Target() + " as client " + std::to_string(w.client_id()) +
                                            " (" + (w.tls() ? w.peer_identity() + ", TLS" : "plain TCP") + ")");
        // The welcome's state counts as the first telemetry: a status needs nothing more.
        if (w.has_telemetry() && on_telemetry_) on_telemetry_(w.telemetry());
        FinishAttempt();
        ScheduleHeartbeat(generation);
        break;
      }
      case proto::Envelope::kRefusal:
        refusal_ = "refused by the server: " + envelope.refusal().message();
        break;
      case proto::Envelope::kTelemetry:
        {
          std::lock_guard<std::mutex> lock(mutex_);
          telemetry_ = envelope.telemetry();
        }
        if (on_telemetry_) on_telemetry_(envelope.telemetry());
        break;
      case proto::Envelope::kEvent:
        if (on_event_) on_event_(envelope.event());
        break;
      case proto::Envelope::kAck: {
        const proto::CommandAck& ack = envelope.ack();
        // The handler sees the ack before any AwaitFinal caller wakes, so a caller can rely on
        // its handler having recorded everything up to the final ack.
        if (on_ack_) on_ack_(ack);
        bool mine;
        {
          std::lock_guard<std::mutex> lock(mutex_);
          mine = ack.client_id() == welcome_.client_id();
          if (mine && IsFinalAckState(ack.state())) {
            finals_[ack.sequence()] = ack;
            finals_order_.push_back(ack.sequence());
            if (finals_order_.size() > kFinalAcksKept) {
              finals_.erase(finals_order_.front());
              finals_order_.pop_front();
            }
          }
        }
        if (mine) cv_.notify_all();
        break;
      }
      case proto::Envelope::kHeartbeat:
        break;  // arrival alone is the point
      default:
        if (on_data_) on_data_(envelope);
        break;
    }
  }

  void ScheduleHeartbeat(std::uint64_t generation) {
    const proto::Welcome w = welcome();
    const double period = w.heartbeat_period_s();  // checked by CheckWelcome
    heartbeat_timer_.expires_after(Seconds(period));
    heartbeat_timer_.async_wait([this, generation, period, until = w.heartbeats_until_lost()](
                                    boost::system::error_code ec) {
      if (ec || !IsCurrent(generation)) return;
      if (SecondsSinceHeard() > period * until) {
        std::shared_ptr<FramedChannel> channel;
        {
          std::lock_guard<std::mutex> lock(mutex_);
          channel = channel_;
        }
        refusal_ = "link lost: nothing heard from the server for " +
                   std::to_string(static_cast<int>(SecondsSinceHeard())) + " s";
        if (channel) channel->Close(refusal_);
        return;
      }
      proto::Envelope beat = NewEnvelope();
      beat.mutable_heartbeat()->set_count(++heartbeats_sent_);
      std::shared_ptr<FramedChannel> channel;
      {
        std::lock_guard<std::mutex> lock(mutex_);
        channel = channel_;
      }
      if (channel) channel->SendReliable(std::make_shared<const std::string>(EncodeFrame(beat)));
      ScheduleHeartbeat(generation);
    });
  }

  void OnChannelClosed(std::uint64_t generation, const std::string& reason) {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (generation != connection_generation_) return;
      channel_.reset();
      ++connection_generation_;  // wakes AwaitFinal callers of the old connection
    }
    heartbeat_timer_.cancel();
    const bool during_hello = attempt_in_flight_;
    if (attempt_in_flight_) EndAttempt();  // refused during the hello
    std::string why = refusal_.empty() ? reason : refusal_;
    // TLS 1.3 finishes the client's handshake before the server has checked the client's
    // certificate; the server's verdict arrives as an alert on the first read.
    if (refusal_.empty() && tls_ && reason.find("alert") != std::string::npos) {
      why = "the server refused this client's certificate: " + reason;
    } else if (refusal_.empty() && tls_ && reason.rfind("TLS handshake failed", 0) == 0) {
      why = "this client refused the server's certificate: " + reason;
    } else if (refusal_.empty() && tls_ && during_hello) {
      why = "the server closed the connection before the hello was answered (did it refuse this client's "
            "certificate?): " + reason;
    } else if (refusal_.empty() && !tls_ && during_hello && reason == "peer closed the connection") {
      why = "the server closed the connection before the hello (does it want TLS? give --ca --cert --key)";
    }
    SetState(LinkState::kDisconnected, why);
    FinishAttempt();
    ScheduleReconnect();
  }

  LinkOptions options_;
  std::shared_ptr<asio::ssl::context> tls_;
  std::string tls_error_;
  asio::io_context io_;
  asio::executor_work_guard<asio::io_context::executor_type> work_;
  tcp::resolver resolver_;
  asio::steady_timer attempt_timer_;
  asio::steady_timer heartbeat_timer_;
  asio::steady_timer reconnect_timer_;
  std::thread thread_;
  // I/O thread only:
  std::shared_ptr<tcp::socket> socket_;  // the socket of the attempt in flight
  std::uint64_t attempt_id_ = 0;
  bool attempt_in_flight_ = false;
  std::string refusal_;
  std::uint64_t heartbeats_sent_ = 0;
  std::atomic<std::uint32_t> next_sequence_{1};
  std::atomic<std::int64_t> last_heard_ns_{0};

  mutable std::mutex mutex_;
  std::condition_variable cv_;
  LinkState state_ = LinkState::kDisconnected;
  std::string detail_;
  bool closed_ = false;
  std::uint64_t attempts_started_ = 0;
  std::uint64_t attempts_finished_ = 0;
  std::uint64_t connection_generation_ = 0;
  std::shared_ptr<FramedChannel> channel_;
  proto::Welcome welcome_;
  std::optional<proto::Telemetry> telemetry_;
  std::map<std::uint32_t, proto::CommandAck> finals_;
  std::deque<std::uint32_t> finals_order_;
};

RoverLink::RoverLink(LinkOptions options) : impl_(std::make_unique<Impl>(std::move(options))) {}
RoverLink::~RoverLink() = default;

void RoverLink::OnTelemetry(std::function<void(const proto::Telemetry&)> h) { impl_->on_telemetry_ = std::move(h); }
void RoverLink::OnEvent(std::function<void(const proto::Event&)> h) { impl_->on_event_ = std::move(h); }
void RoverLink::OnAck(std::function<void(const proto::CommandAck&)> h) { impl_->on_ack_ = std::move(h); }
void RoverLink::OnStateChange(std::function<void(LinkState, const std::string&)> h) {
  impl_->on_state_ = std::move(h);
}
void RoverLink::OnData(std::function<void(const proto::Envelope&)> h) { impl_->on_data_ = std::move(h); }

Status RoverLink::Connect() { return impl_->Connect(); }
void RoverLink::Start() { impl_->Start(); }
void RoverLink::Close() { impl_->Close(); }
LinkState RoverLink::state() const { return impl_->state(); }
std::string RoverLink::state_detail() const { return impl_->detail(); }
proto::Welcome RoverLink::welcome() const { return impl_->welcome(); }
std::optional<proto::Telemetry> RoverLink::latest_telemetry() const { return impl_->latest_telemetry(); }
double RoverLink::SecondsSinceHeard() const { return impl_->SecondsSinceHeard(); }
StatusOr<std::uint32_t> RoverLink::Send(proto::Command command) { return impl_->Send(std::move(command)); }
std::optional<proto::CommandAck> RoverLink::AwaitFinal(std::uint32_t sequence, double timeout_s) {
  return impl_->AwaitFinal(sequence, timeout_s);
}
void RoverLink::SendRawBytesForTesting(std::string bytes) { impl_->SendRaw(std::move(bytes)); }

StatusOr<proto::CommandAck> RoverLink::Execute(proto::Command command, double timeout_s) {
  StatusOr<std::uint32_t> sequence = Send(std::move(command));
  if (!sequence.ok()) return sequence.status();
  std::optional<proto::CommandAck> ack = AwaitFinal(*sequence, timeout_s);
  if (!ack) {
    return Status::Error(state() == LinkState::kConnected
                             ? "no final acknowledgement within " + std::to_string(timeout_s) + " s"
                             : "the link dropped before the command finished: " + state_detail());
  }
  return *ack;
}

}  // namespace rover
