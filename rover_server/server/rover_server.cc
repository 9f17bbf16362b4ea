#include "rover_server/server/rover_server.h"

#include <chrono>
#include <set>

#include <boost/asio/bind_executor.hpp>
#include <boost/asio/dispatch.hpp>
#include <spdlog/spdlog.h>

#include "common/framing/frame_codec.h"
#include "rover_server/behaviors/command_factory.h"
#include "rover_server/behaviors/perception_service.h"
#include "rover_server/planning/planning_options.h"

namespace rover {

namespace asio = boost::asio;
using asio::ip::tcp;

RoverServer::RoverServer(asio::io_context& io, const proto::RoverConfig& config,
                         RoverHardware* hardware, RoverStateStore* state, PerceptionService* perception,
                         ServerPersistence persistence)
    : io_(io), config_(config), hardware_(hardware), state_(state), strand_(asio::make_strand(io)),
      acceptor_(strand_), telemetry_timer_(strand_), stereo_timer_(strand_), recorder_(persistence.recorder),
      persistence_(std::move(persistence)) {
  if (config_.server().bulk_write_slots() > 0) {
    bulk_gate_ = std::make_shared<BulkWriteGate>(config_.server().bulk_write_slots());
  }
  auto arm = MakeArmServices(hardware_, state_, config_.manipulation());
  if (arm.ok()) {
    arm_ = std::move(arm).value();
  } else {
    spdlog::error("MicroArm-I disabled: {}", arm.status().message());
  }
  navigation_ = std::make_unique<NavigationServices>();
  navigation_setup_.planning = config_.has_planning() ? config_.planning() : DefaultPlanningOptions();
  navigation_setup_.services = navigation_.get();
  perception_ = perception;
  executive_setup_.navigation = navigation_setup_;
  executive_setup_.arm = arm_.get();
  executive_setup_.options = ResolveExecutiveOptions(config_.executive());  // validated with the config
  executive_setup_.board = &autonomy_board_;
  executor_ = std::make_unique<CommandExecutor>(
      hardware_, state_, config_.server().max_queued_commands(),
      [this](const proto::CommandAck& ack) { BroadcastAck(ack); }, perception, this);
  // Validated with the rest of the configuration; disabled, the behaviors run unmonitored.
  executor_->SetSafetyOptions(config_.safety());
  for (const std::string& note : persistence_.notes) {
    startup_events_.push_back(MakeEvent(proto::SEVERITY_ACTIVITY_HI, "archive", note));
  }
  bool arm_homed = false;
  if (persistence_.state) {
    keeper_ = std::make_unique<StateKeeper>(persistence_.state, arm_.get(), perception);
    if (!persistence_.restore) {
      startup_events_.push_back(MakeEvent(proto::SEVERITY_ACTIVITY_HI, "archive",
                                          "started fresh: the previous run's state is not reloaded"));
    } else if (std::string said = keeper_->Restore(&arm_homed); !said.empty()) {
      startup_events_.push_back(MakeEvent(proto::SEVERITY_ACTIVITY_HI, "archive", "from the previous run: " + said));
    }
  }
  for (const proto::Envelope& event : startup_events_) {
    spdlog::info("[archive] {}", event.event().text());
    if (recorder_) recorder_->RecordDurable(EnvelopeRecorder::Direction::kSent, 0, event);
  }
  // The arm knows where it is only after homing (thesis 2.2.3): do it before any command runs,
  // unless the homing of the previous run still holds.
  if (arm_ && arm_->controller->options().homing().at_startup() && !arm_homed) {
    executor_->Submit(0, 0, MakeHomeArmBehavior(arm_.get()));
  }
}

std::shared_ptr<const std::string> RoverServer::Frame(const proto::Envelope& envelope) const {
  StatusOr<std::string> frame = EncodeFrameChecked(envelope, config_.server().max_frame_bytes());
  if (frame.ok()) return std::make_shared<const std::string>(std::move(frame).value());
  spdlog::error("not sent: {} ({})", frame.status().message(),
                envelope.GetDescriptor()->FindFieldByNumber(envelope.body_case())
                    ? envelope.GetDescriptor()->FindFieldByNumber(envelope.body_case())->name()
                    : "empty");
  if (!envelope.has_ack()) return nullptr;
  proto::Envelope slim = NewEnvelope();
  proto::CommandAck* ack = slim.mutable_ack();
  ack->set_sequence(envelope.ack().sequence());
  ack->set_client_id(envelope.ack().client_id());
  ack->set_state(envelope.ack().state());
  ack->set_progress_pct(envelope.ack().progress_pct());
  ack->set_reason(envelope.ack().reason());
  ack->set_command_name(envelope.ack().command_name());
  ack->set_message(envelope.ack().message().substr(0, 512) + " (its result was over the frame limit and was dropped)");
  StatusOr<std::string> small = EncodeFrameChecked(slim, config_.server().max_frame_bytes());
  return small.ok() ? std::make_shared<const std::string>(std::move(small).value()) : nullptr;
}

void RoverServer::PublishData(const proto::Envelope& envelope) {
  if (recorder_) recorder_->Record(EnvelopeRecorder::Direction::kSent, 0, envelope);
  auto frame = Frame(envelope);
  if (!frame) return;
  std::lock_guard<std::mutex> lock(sessions_mutex_);
  for (auto& [id, session] : sessions_) {
    if (session->welcomed()) session->SendLatest(static_cast<int>(envelope.body_case()), frame);
  }
}

RoverServer::~RoverServer() {
  Stop("the server is shutting down");
  executor_->Shutdown();
}

Status RoverServer::Listen(const std::string& bind_address, std::uint16_t port) {
  boost::system::error_code ec;
  const auto address = asio::ip::make_address(bind_address, ec);
  if (ec) return Status::Error("'" + bind_address + "' is not an IP address: " + ec.message());
  const proto::TlsOptions& tls = config_.server().tls();
  if (tls.plain_tcp()) {
    if (!address.is_loopback()) {
      return Status::Error("plain TCP (server.tls.plain_tcp) is allowed on a loopback address only, not " +
                           bind_address + ": give the server certificates instead");
    }
    spdlog::warn("plain TCP without TLS on {} (server.tls.plain_tcp): anyone on this machine may connect",
                 bind_address);
  } else {
    auto context = MakeServerTlsContext({tls.ca_file(), tls.cert_file(), tls.key_file()});
    if (!context.ok()) return Status::Error("TLS: " + context.status().message());
    tls_ = std::move(context).value();
  }
  const tcp::endpoint endpoint(address, port);
  acceptor_.open(endpoint.protocol(), ec);
  if (!ec) acceptor_.set_option(tcp::acceptor::reuse_address(true), ec);
  if (!ec) acceptor_.bind(endpoint, ec);
  if (!ec) acceptor_.listen(asio::socket_base::max_listen_connections, ec);
  if (ec) {
    return Status::Error("cannot listen on " + bind_address + ":" + std::to_string(port) + ": " +
                         ec.message());
  }
  bind_address_ = bind_address;
  port_ = acceptor_.local_endpoint().port();
  asio::dispatch(strand_, [this] {
    Accept();
    ScheduleTelemetry();
    ScheduleStereoStream();
  });
  return Status::Ok();
}

void RoverServer::Accept() {
  acceptor_.async_accept(asio::make_strand(io_), [this](boost::system::error_code ec,
                                                        tcp::socket socket) {
    if (ec) {
      if (ec != asio::error::operation_aborted && !stopped_) {
        spdlog::warn("accept failed: {}", ec.message());
        Accept();
      }
      return;
    }
    if (stopped_) return;
    {
      std::lock_guard<std::mutex> lock(sessions_mutex_);
      if (sessions_.size() >= config_.server().max_sessions()) {
        boost::system::error_code ignored;
        const auto from = socket.remote_endpoint(ignored);
        spdlog::warn("refused a connection from {}:{}: {} sessions already (server.max_sessions)",
                     from.address().to_string(), from.port(), sessions_.size());
        socket.close(ignored);
        Accept();
        return;
      }
    }
    const std::uint32_t id = next_client_id_++;
    auto session = std::make_shared<Session>(std::move(socket), config_.server(), id, this, tls_, bulk_gate_);
    spdlog::info("client {} connected from {}", id, session->remote_endpoint());
    {
      std::lock_guard<std::mutex> lock(sessions_mutex_);
      sessions_[id] = session;
    }
    session->Start();
    Accept();
  });
}

void RoverServer::Stop(const std::string& why) {
  if (stopped_.exchange(true)) return;
  spdlog::info("stopping: {}", why);
  asio::dispatch(strand_, [this] {
    boost::system::error_code ignored;
    acceptor_.close(ignored);
    telemetry_timer_.cancel();
    stereo_timer_.cancel();
  });
  executor_->CancelAll(why);
  std::map<std::uint32_t, std::shared_ptr<Session>> sessions;
  {
    std::lock_guard<std::mutex> lock(sessions_mutex_);
    sessions = sessions_;
  }
  for (auto& [id, session] : sessions) session->Refuse(proto::REASON_SHUTTING_DOWN, why);
}

std::size_t RoverServer::session_count() const {
  std::lock_guard<std::mutex> lock(sessions_mutex_);
  return sessions_.size();
}

std::shared_ptr<Session> RoverServer::FindSession(std::uint32_t client_id) const {
  std::lock_guard<std::mutex> lock(sessions_mutex_);
  auto it = sessions_.find(client_id);
  return it == sessions_.end() ? nullptr : it->second;
}

std::string RoverServer::Describe(std::uint32_t client_id) const {
  auto session = FindSession(client_id);
  return "client " + std::to_string(client_id) +
         (session && !session->client_name().empty() ? " (" + session->client_name() + ")" : "");
}

void RoverServer::BroadcastReliable(const proto::Envelope& envelope, std::uint32_t first_client_id) {
  // On disk before any client can see it: an ack or event a client saw survives a crash.
  if (recorder_) recorder_->RecordDurable(EnvelopeRecorder::Direction::kSent, 0, envelope);
  auto frame = Frame(envelope);
  if (!frame) return;
  std::lock_guard<std::mutex> lock(sessions_mutex_);
  // The sender of the command first: each send is queued on the I/O threads in this order, and the
  // commander waiting for its ack must not wait behind 32 observers' copies of it.
  auto first = sessions_.find(first_client_id);
  if (first != sessions_.end() && first->second->welcomed()) first->second->SendReliable(frame);
  for (auto& [id, session] : sessions_) {
    if (id != first_client_id && session->welcomed()) session->SendReliable(frame);
  }
}

void RoverServer::BroadcastAck(const proto::CommandAck& ack) {
  // What the command changed (a sample designated or cached, the arm homed, a look's map) is saved
  // before its final ack tells anyone it happened.
  if (keeper_ && (ack.state() == proto::ACK_COMPLETED || ack.state() == proto::ACK_FAILED ||
                  ack.state() == proto::ACK_CANCELLED)) {
    if (Status s = keeper_->Save(); !s.ok()) spdlog::warn("the rover's state was not saved: {}", s.message());
  }
  proto::Envelope envelope = NewEnvelope();
  *envelope.mutable_ack() = ack;
  BroadcastReliable(envelope, ack.client_id());
}

proto::Envelope RoverServer::MakeEvent(proto::Severity severity, const std::string& source,
                                       const std::string& text) const {
  proto::Envelope envelope = NewEnvelope();
  proto::Event* event = envelope.mutable_event();
  event->set_severity(severity);
  event->set_source(source);
  event->set_text(text);
  event->set_rover_time_s(hardware_->clock ? hardware_->clock->NowS() : 0.0);
  return envelope;
}

void RoverServer::PublishEvent(proto::Severity severity, const std::string& source,
                               const std::string& text) {
  if (severity >= proto::SEVERITY_WARNING_LO) {
    spdlog::warn("[{}] {}", source, text);
  } else {
    spdlog::info("[{}] {}", source, text);
  }
  BroadcastReliable(MakeEvent(severity, source, text));
}

void RoverServer::OnWelcomed(Session& session) {
  // A console that joins later still learns what the server started from. These events were made
  // durable at start-up; the copies are recorded without waiting for a commit, because the welcome
  // goes out only after this handler returns.
  for (const proto::Envelope& event : startup_events_) {
    if (recorder_) recorder_->Record(EnvelopeRecorder::Direction::kSent, session.client_id(), event);
    if (auto frame = Frame(event)) session.SendReliable(frame);
  }
}

void RoverServer::OnSessionReceived(Session& session, const proto::Envelope& envelope) {
  if (recorder_) recorder_->Record(EnvelopeRecorder::Direction::kReceived, session.client_id(), envelope);
}

void RoverServer::OnSessionSending(Session& session, const proto::Envelope& envelope) {
  if (!recorder_) return;
  // Acks, events and refusals are on disk before they leave. A heartbeat or a welcome tells the
  // record nothing a crash could lose (the join is an event of its own), and a commit would sit
  // between a client's hello and its welcome.
  if (envelope.has_heartbeat() || envelope.has_welcome()) {
    recorder_->Record(EnvelopeRecorder::Direction::kSent, session.client_id(), envelope);
  } else {
    recorder_->RecordDurable(EnvelopeRecorder::Direction::kSent, session.client_id(), envelope);
  }
}

void RoverServer::AckNow(const Session& session, const proto::Command& command,
                         proto::AckState state, proto::Reason reason, const std::string& message) {
  proto::CommandAck ack;
  ack.set_sequence(command.sequence());
  ack.set_client_id(session.client_id());
  ack.set_state(state);
  ack.set_progress_pct(state == proto::ACK_COMPLETED ? 100 : 0);
  ack.set_reason(reason);
  ack.set_message(message);
  ack.set_command_name(CommandName(command));
  if (state == proto::ACK_REJECTED) {
    spdlog::info("rejected {} #{} from client {}: {}", ack.command_name(), ack.sequence(),
                 session.client_id(), message);
  }
  BroadcastAck(ack);
}

proto::Role RoverServer::RoleOf(const PeerIdentity& peer) const {
  // Plain TCP is the loopback escape hatch the config chose: everyone on the machine is trusted,
  // and the hello decides as before.
  if (!peer.tls) return proto::ROLE_COMMANDER;
  const proto::TlsOptions& tls = config_.server().tls();
  for (const std::string& name : tls.commander_names()) {
    if (name == peer.common_name) return proto::ROLE_COMMANDER;
  }
  for (const std::string& name : tls.observer_names()) {
    if (name == peer.common_name) return proto::ROLE_OBSERVER;
  }
  return peer.organizational_unit == "commander" ? proto::ROLE_COMMANDER : proto::ROLE_OBSERVER;
}

void RoverServer::ReplyNow(Session& session, const proto::Command& command, proto::Reason reason,
                           const std::string& message) {
  proto::Envelope envelope = NewEnvelope();
  proto::CommandAck* ack = envelope.mutable_ack();
  ack->set_sequence(command.sequence());
  ack->set_client_id(session.client_id());
  ack->set_state(proto::ACK_REJECTED);
  ack->set_reason(reason);
  ack->set_message(message);
  ack->set_command_name(CommandName(command));
  session.Send(envelope);
}

void RoverServer::OnHello(Session& session, const proto::Hello& hello, proto::Welcome* welcome) {
  const std::uint32_t id = session.client_id();
  const proto::Role permitted = RoleOf(session.peer());
  session.set_certificate_role(permitted);
  const bool commander =
      permitted == proto::ROLE_COMMANDER && hello.request_authority() && authority_.RequestIfFree(id);
  welcome->set_role(commander ? proto::ROLE_COMMANDER : proto::ROLE_OBSERVER);
  welcome->set_certificate_role(permitted);
  welcome->set_tls(session.peer().tls);
  welcome->set_peer_identity(session.peer().tls ? session.peer().common_name : "plain TCP");
  *welcome->mutable_telemetry() = BuildTelemetry();
  welcome->mutable_telemetry()->set_connected_clients(welcome->telemetry().connected_clients() + 1);  // this one
  *welcome->mutable_yard() = navigation_->yard().ToProto();
  PublishEvent(proto::SEVERITY_ACTIVITY_HI, "server",
               Describe(id) + " joined as " + (commander ? "commander" : "observer") + " (" +
                   session.peer().Describe() + ")");
}

void RoverServer::OnCommand(Session& session, const proto::Command& command) {
  const std::uint32_t id = session.client_id();
  if (command.kind_case() == proto::Command::KIND_NOT_SET) {
    AckNow(session, command, proto::ACK_REJECTED, proto::REASON_UNKNOWN_COMMAND,
           "command kind not recognized by this server (empty, or from a newer protocol)");
    return;
  }
  // The certificate, not the hello, says who may command: an observer's may stop the rover and
  // nothing else. Told to the sender alone, so a flood of them reaches no one else.
  if (session.certificate_role() != proto::ROLE_COMMANDER && !command.has_stop() && !command.has_autonomy_status()) {
    spdlog::warn("refused {} #{} from client {} ({}): an observer's certificate may send stop only",
                 CommandName(command), command.sequence(), id, session.peer().Describe());
    ReplyNow(session, command, proto::REASON_ROLE_FORBIDS,
             "this client's certificate (" + session.peer().Describe() + ") is an observer's: it may send stop only");
    return;
  }
  if (!command.has_stop() && !session.TakeCommandToken()) {
    // Logged at the first and then every hundredth, so a flood does not become one in the log.
    if (const std::uint64_t n = session.CountRateLimited(); n == 1 || n % 100 == 0) {
      spdlog::warn("refused {} #{} from client {}: over {} commands/s ({} refused so far)", CommandName(command),
                   command.sequence(), id, config_.server().commands_per_s(), n);
    }
    ReplyNow(session, command, proto::REASON_RATE_LIMITED,
             "more than " + std::to_string(config_.server().commands_per_s()) +
                 " commands a second from this client (server.commands_per_s)");
    return;
  }
  if (executor_->IsPending(id, command.sequence())) {
    AckNow(session, command, proto::ACK_REJECTED, proto::REASON_DUPLICATE_SEQUENCE,
           "sequence " + std::to_string(command.sequence()) + " is still in use by this client");
    return;
  }
  switch (command.kind_case()) {
    case proto::Command::kTakeAuthority: {
      const std::uint32_t previous = authority_.Take(id, command.take_authority().force());
      if (previous == AuthorityRegistry::kRefused) {
        AckNow(session, command, proto::ACK_REJECTED, proto::REASON_NO_AUTHORITY,
               Describe(authority_.Holder()) + " holds command authority; take it with force");
        return;
      }
      AckNow(session, command, proto::ACK_COMPLETED, proto::REASON_NONE, "this client commands the rover");
      if (previous != id) {
        PublishEvent(proto::SEVERITY_WARNING_LO, "server",
                     Describe(id) + " took command authority" +
                         (previous != AuthorityRegistry::kNobody ? " from " + Describe(previous) : ""));
      }
      return;
    }
    case proto::Command::kReleaseAuthority:
      if (authority_.Release(id)) {
        AckNow(session, command, proto::ACK_COMPLETED, proto::REASON_NONE, "authority released");
        PublishEvent(proto::SEVERITY_ACTIVITY_HI, "server", Describe(id) + " released command authority");
      } else {
        AckNow(session, command, proto::ACK_REJECTED, proto::REASON_NO_AUTHORITY,
               "this client does not hold command authority");
      }
      return;
    case proto::Command::kAutonomyStatus:
      // A question, not a command: anyone may ask, as anyone sees the telemetry that carries it.
      AckAutonomyStatus(session, command, "autonomy status");
      return;
    case proto::Command::kStop:
      // Anyone may stop the rover: an observer who sees it heading for trouble must not be
      // helpless. Stop is the one command that needs no authority.
      executor_->CancelAll("stop from " + Describe(id));
      AckNow(session, command, proto::ACK_COMPLETED, proto::REASON_NONE, "rover stopped");
      PublishEvent(proto::SEVERITY_COMMAND, "server", "stop from " + Describe(id));
      return;
    default:
      break;
  }
  if (authority_.Holder() != id) {
    const std::uint32_t holder = authority_.Holder();
    AckNow(session, command, proto::ACK_REJECTED, proto::REASON_NO_AUTHORITY,
           holder == AuthorityRegistry::kNobody
               ? "this client observes; no one holds command authority, take it first"
               : Describe(holder) + " holds command authority; this client observes");
    return;
  }
  if (command.kind_case() == proto::Command::kObstacle) {
    // The operator's obstacles change what the planner sees, not the rover: handled at once, so
    // an obstacle designated during a goto reaches its next step.
    ObstacleCommandOutcome outcome = HandleObstacleCommand(command.obstacle(), *navigation_);
    proto::CommandAck ack;
    ack.set_sequence(command.sequence());
    ack.set_client_id(id);
    ack.set_state(outcome.accepted ? proto::ACK_COMPLETED : proto::ACK_REJECTED);
    ack.set_progress_pct(outcome.accepted ? 100 : 0);
    ack.set_reason(outcome.reason);
    ack.set_message(outcome.message);
    ack.set_command_name(CommandName(command));
    *ack.mutable_navigation_result() = outcome.result;
    BroadcastAck(ack);
    return;
  }
  if (command.kind_case() == proto::Command::kAutonomyStop) {
    // Ends the run after the stage in progress: the executive's stop is the drive's and arm's stop.
    const bool running = executor_->PendingNavigationRoutine() == "autonomy_start";
    if (running) executor_->CancelAll("autonomy stop from " + Describe(id));
    AckAutonomyStatus(session, command, running ? "autonomy stopped" : "no autonomous run to stop");
    if (running) PublishEvent(proto::SEVERITY_COMMAND, "server", "autonomy stop from " + Describe(id));
    return;
  }
  if (IsNavigationRoutine(command) || command.kind_case() == proto::Command::kAutonomyStart) {
    // One routine at a time: a second goto or roam behind the first would start from wherever the
    // first left the rover, which the operator did not plan for.
    if (const std::string running = executor_->PendingNavigationRoutine(); !running.empty()) {
      AckNow(session, command, proto::ACK_REJECTED, proto::REASON_ROUTINE_RUNNING,
             "a navigation routine (" + running + ") is already running or queued; stop it first");
      return;
    }
  }
  if (command.kind_case() == proto::Command::kSimFault) {
    HandleSimFault(session, command);
    return;
  }
  if (IsArmCommand(command)) {
    const CommandExecutor::Activity activity = executor_->Current();
    if (activity.active_command == "drive_forward" || activity.active_command == "rotate" ||
        activity.active_command == "goto" || activity.active_command == "roam" ||
        activity.active_command == "autonomy_start") {
      AckNow(session, command, proto::ACK_REJECTED, proto::REASON_BUSY,
             "the rover is driving (" + activity.active_command + "); arm commands are refused until it stops");
      return;
    }
  }
  BehaviorOrRejection made =
      command.kind_case() == proto::Command::kAutonomyStart
          ? MakeExecutiveBehavior(command, executive_setup_,
                                  perception_ ? perception_->interest_options() : proto::InterestOptions())
          : MakeBehavior(command, config_.drive(), arm_.get(), &navigation_setup_);
  if (!made.behavior) {
    AckNow(session, command, proto::ACK_REJECTED, made.reason, made.message);
    return;
  }
  executor_->Submit(id, command.sequence(), std::move(made.behavior));
}

void RoverServer::AckAutonomyStatus(const Session& session, const proto::Command& command, const std::string& message) {
  proto::CommandAck ack;
  ack.set_sequence(command.sequence());
  ack.set_client_id(session.client_id());
  ack.set_state(proto::ACK_COMPLETED);
  ack.set_progress_pct(100);
  ack.set_message(message);
  ack.set_command_name(CommandName(command));
  *ack.mutable_autonomy_status() = autonomy_board_.Get();
  BroadcastAck(ack);
}

void RoverServer::HandleSimFault(const Session& session, const proto::Command& command) {
  const proto::SimFaultRequest& request = command.sim_fault();
  // Through the hardware seam, never a cast: only a simulator offers fault injection.
  if (!hardware_->faults) {
    AckNow(session, command, proto::ACK_REJECTED, proto::REASON_NOT_SIMULATED,
           "this rover is not simulated: faults can only be injected into the simulator");
    return;
  }
  const std::string name = FaultName(request.kind());
  if (Status s = hardware_->faults->SetFault(request.kind(), !request.clear()); !s.ok()) {
    AckNow(session, command, proto::ACK_REJECTED, proto::REASON_OUT_OF_RANGE, s.message());
    return;
  }
  std::string active;
  for (proto::FaultKind kind : hardware_->faults->ActiveFaults()) active += (active.empty() ? "" : ", ") + FaultName(kind);
  const std::string said = (request.clear() ? "cleared " : "injected ") + name + "; active faults: " +
                           (active.empty() ? "none" : active);
  AckNow(session, command, proto::ACK_COMPLETED, proto::REASON_NONE, said);
  PublishEvent(proto::SEVERITY_WARNING_LO, "sim", said + " (from " + Describe(session.client_id()) + ")");
}

void RoverServer::OnSessionClosed(Session& session, const std::string& reason, bool link_lost) {
  const std::uint32_t id = session.client_id();
  const std::string who = Describe(id);
  std::shared_ptr<Session> keep_alive;
  {
    std::lock_guard<std::mutex> lock(sessions_mutex_);
    auto it = sessions_.find(id);
    if (it == sessions_.end()) return;
    keep_alive = it->second;
    sessions_.erase(it);
  }
  const bool was_commander = authority_.Release(id);
  if (!session.welcomed()) {
    // Refused handshakes end here: each is logged with its reason (docs/security.md).
    spdlog::warn("{} from {} closed before its hello was accepted: {}", who, session.remote_endpoint(), reason);
    return;
  }
  PublishEvent(link_lost ? proto::SEVERITY_WARNING_HI : proto::SEVERITY_ACTIVITY_HI, "server",
               who + (link_lost ? " lost: " : " left: ") + reason +
                   (was_commander ? "; command authority is free" : ""));
  if (was_commander && link_lost) ApplyLinkLossPolicy(who);
}

void RoverServer::ApplyLinkLossPolicy(const std::string& who) {
  const CommandExecutor::Activity activity = executor_->Current();
  const std::string why = std::string(CommandExecutor::kLinkLostPrefix) + " (" + who + ")";
  if (activity.active_command.empty() && activity.queued == 0) {
    PublishEvent(proto::SEVERITY_WARNING_HI, "server", why + "; the rover was idle and stays so");
    return;
  }
  const bool stop = activity.autonomous
                        ? config_.server().autonomous_link_loss_policy() == proto::LINK_LOSS_STOP
                        : config_.server().stop_on_commander_link_loss();
  const std::string what = activity.active_command.empty() ? "the queued commands" : activity.active_command;
  if (stop) {
    executor_->CancelAll(why);
    PublishEvent(proto::SEVERITY_WARNING_HI, "server",
                 why + "; stopped " + what + (activity.autonomous ? " (autonomous: policy stop)" : " (a manual motion)"));
  } else {
    PublishEvent(proto::SEVERITY_WARNING_HI, "server",
                 why + "; carrying on with " + what +
                     (activity.autonomous ? " (autonomous: policy carry on)"
                                          : " (stop_on_commander_link_loss is off)"));
  }
}

void RoverServer::ScheduleTelemetry() {
  if (stopped_) return;
  telemetry_timer_.expires_after(std::chrono::duration_cast<std::chrono::steady_clock::duration>(
      std::chrono::duration<double>(config_.server().telemetry_period_s())));
  telemetry_timer_.async_wait([this](boost::system::error_code ec) {
    if (ec) return;
    PublishTelemetry();
    ScheduleTelemetry();
  });
}

void RoverServer::ScheduleStereoStream() {
  const double period_s = config_.server().stream_stereo_period_s();
  if (stopped_ || period_s <= 0 || !hardware_->stereo) return;
  stereo_timer_.expires_after(std::chrono::duration_cast<std::chrono::steady_clock::duration>(
      std::chrono::duration<double>(period_s)));
  stereo_timer_.async_wait([this](boost::system::error_code ec) {
    if (ec) return;
    if (!streamed_pair_.has_stereo_pair()) {
      // One capture, reused: the stream loads the link, not the renderer (and a render here would
      // race a look's on the simulated camera).
      StatusOr<StereoFrame> frame = hardware_->stereo->Capture();
      if (!frame.ok()) {
        spdlog::warn("stereo stream: {}", frame.status().message());
        ScheduleStereoStream();
        return;
      }
      *streamed_pair_.mutable_stereo_pair()->mutable_left() = EncodeGrayImage(frame->left);
      *streamed_pair_.mutable_stereo_pair()->mutable_right() = EncodeGrayImage(frame->right);
    }
    streamed_pair_.set_stamp_us(WallClockMicros());
    proto::StereoPair* pair = streamed_pair_.mutable_stereo_pair();
    pair->set_frame_id(pair->frame_id() + 1);
    pair->set_rover_time_s(hardware_->clock ? hardware_->clock->NowS() : 0.0);
    PublishData(streamed_pair_);
    ScheduleStereoStream();
  });
}

void RoverServer::PublishTelemetry() {
  proto::Envelope envelope = NewEnvelope();
  *envelope.mutable_telemetry() = BuildTelemetry();
  if (recorder_) recorder_->Record(EnvelopeRecorder::Direction::kSent, 0, envelope);
  auto frame = Frame(envelope);
  if (!frame) return;
  std::lock_guard<std::mutex> lock(sessions_mutex_);
  for (auto& [id, session] : sessions_) {
    if (session->welcomed()) session->SendLatest(proto::Envelope::kTelemetry, frame);
  }
}

proto::Telemetry RoverServer::BuildTelemetry() const {
  proto::Telemetry telemetry;
  proto::Telemetry* t = &telemetry;
  const RoverStateSnapshot snapshot = state_->Snapshot();
  t->set_rover_time_s(hardware_->clock ? hardware_->clock->NowS() : 0.0);
  t->mutable_estimate()->set_x_m(snapshot.T_world_rover.x_m);
  t->mutable_estimate()->set_y_m(snapshot.T_world_rover.y_m);
  t->mutable_estimate()->set_yaw_rad(snapshot.T_world_rover.yaw_rad);
  t->set_odometer_m(snapshot.odometer_m);
  if (!snapshot.covariance.isZero()) {
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) t->add_estimate_covariance(snapshot.covariance(r, c));
  }
  t->mutable_dead_reckoned()->set_x_m(snapshot.dead_reckoned.x_m);
  t->mutable_dead_reckoned()->set_y_m(snapshot.dead_reckoned.y_m);
  t->mutable_dead_reckoned()->set_yaw_rad(snapshot.dead_reckoned.yaw_rad);
  proto::RegistrationStatus* registration = t->mutable_registration();
  registration->set_registered(snapshot.registration.registered);
  registration->set_fused(snapshot.registration.fused);
  registration->set_pairs(static_cast<std::uint32_t>(snapshot.registration.pairs));
  registration->set_iterations(static_cast<std::uint32_t>(snapshot.registration.iterations));
  registration->set_residual_m(snapshot.registration.residual_m);
  registration->set_time_ms(snapshot.registration.time_ms);
  registration->set_summary(snapshot.registration.summary);
  registration->set_accepted_total(static_cast<std::uint32_t>(snapshot.registrations_accepted));
  registration->set_refused_total(static_cast<std::uint32_t>(snapshot.registrations_refused));
  if (hardware_->ground_truth) {
    if (auto truth = hardware_->ground_truth->TruePose()) {
      t->mutable_ground_truth()->set_x_m(truth->x_m);
      t->mutable_ground_truth()->set_y_m(truth->y_m);
      t->mutable_ground_truth()->set_yaw_rad(truth->yaw_rad);
    }
  }
  const CommandExecutor::Activity activity = executor_->Current();
  t->set_active_command(activity.active_command);
  t->set_active_progress_pct(activity.progress_pct);
  t->set_queued_commands(static_cast<std::uint32_t>(activity.queued));
  t->set_commander_client_id(authority_.Holder());
  if (arm_) {
    *t->mutable_arm() = arm_->controller->Telemetry();
    *t->mutable_sample_cache() = arm_->controller->cache().record();
    for (proto::CachedSampleRecord& s : *t->mutable_sample_cache()->mutable_samples()) s.clear_close_up_png();
    // An acquire deposits before it takes the sample off the catalog: a sample in the cache is
    // not listed as designated too.
    std::set<std::uint32_t> cached;
    for (const proto::CachedSampleRecord& s : t->sample_cache().samples()) cached.insert(s.sample_id());
    for (const CatalogedSample& s : arm_->catalog.All()) {
      if (cached.count(s.id)) continue;
      proto::CachedSampleRecord* d = t->add_designated_samples();
      *d = s.details;
      d->clear_close_up_png();
      d->set_sample_id(s.id);
      d->mutable_found_world_m()->set_x(s.position_world_m.x());
      d->mutable_found_world_m()->set_y(s.position_world_m.y());
      d->mutable_found_world_m()->set_z(s.position_world_m.z());
      if (d->diameter_m() <= 0.0) d->set_diameter_m(s.size_m);
    }
  }
  *t->mutable_navigation() = navigation_->Status();
  *t->mutable_autonomy() = autonomy_board_.Get();
  if (hardware_->faults) {
    proto::ActiveFaults* faults = t->mutable_faults();
    for (proto::FaultKind kind : hardware_->faults->ActiveFaults()) faults->add_active(kind);
  }

  std::lock_guard<std::mutex> lock(sessions_mutex_);
  std::size_t welcomed = 0;
  for (auto& [id, session] : sessions_) welcomed += session->welcomed() ? 1 : 0;
  t->set_connected_clients(static_cast<std::uint32_t>(welcomed));
  return telemetry;
}

}  // namespace rover
