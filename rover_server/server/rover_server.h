#pragma once

#include <atomic>
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include <boost/asio/io_context.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/steady_timer.hpp>
#include <boost/asio/ssl/context.hpp>
#include <boost/asio/strand.hpp>

#include "common/status/status.h"
#include "proto/envelope.pb.h"
#include "proto/options.pb.h"
#include "rover_server/behaviors/arm_behaviors.h"
#include "rover_server/behaviors/command_executor.h"
#include "rover_server/behaviors/executive.h"
#include "rover_server/behaviors/navigation_behaviors.h"
#include "rover_server/behaviors/navigation_services.h"
#include "rover_server/behaviors/publisher.h"
#include "rover_server/behaviors/persistent_state.h"
#include "rover_server/behaviors/rover_state.h"
#include "rover_server/behaviors/state_keeper.h"
#include "rover_server/hardware/rover_hardware.h"
#include "rover_server/server/authority.h"
#include "rover_server/server/envelope_recorder.h"
#include "rover_server/server/session.h"

namespace rover {

// The archive's two seams, both optional: where envelopes are recorded, and where the rover's
// state is kept across restarts.
struct ServerPersistence {
  EnvelopeRecorder* recorder = nullptr;       // null: nothing recorded
  PersistentStateInterface* state = nullptr;  // null: nothing kept across restarts
  bool restore = true;                        // false (--fresh): start clean, overwrite at the first save
  // Sentences for the start-up event, e.g. where this run records.
  std::vector<std::string> notes;
};

// The rover's TCP server (listener / session, a strand per session, after Boost.Beast's async
// server). Many clients at once; at most one holds command authority, the rest observe. Acks and
// events go to every client reliably; telemetry keeps only the newest per client, so a slow client
// never stalls the rover or the others.
class RoverServer : public SessionHost, public PublisherInterface {
 public:
  // `hardware`, `state` and `perception` (null: no cameras) must outlive the server. Options
  // must already be validated.
  // With `persistence.recorder`, every envelope in and out is recorded, acks and events durably
  // before they leave; with `persistence.state`, the rover's state is reloaded now (unless
  // restore is false) and saved after every command that ends. Both must outlive the server.
  RoverServer(boost::asio::io_context& io, const proto::RoverConfig& config,
              RoverHardware* hardware, RoverStateStore* state, PerceptionService* perception = nullptr,
              ServerPersistence persistence = {});
  ~RoverServer() override;

  // Binds and starts accepting. Port 0 picks a free port; port() then tells which. TLS 1.3 with
  // client certificates from config.server.tls's files (which must be given); plain TCP only
  // when tls.plain_tcp says so and the address is a loopback one.
  Status Listen(const std::string& bind_address, std::uint16_t port);
  std::uint16_t port() const { return port_; }
  const std::string& bind_address() const { return bind_address_; }

  // Stops accepting, cancels every command, says goodbye to every client. Idempotent.
  void Stop(const std::string& why);

  // Publishes an event to every connected client, and logs it.
  void PublishEvent(proto::Severity severity, const std::string& source, const std::string& text) override;

  std::size_t session_count() const;

  // The yard the navigation routines keep inside and the Welcome tells every client (the
  // composition root knows it from the hardware backend). Call before Listen.
  void SetYard(const YardBounds& yard) { navigation_->SetYard(yard); }
  NavigationServices& navigation() { return *navigation_; }
  // The instrument deployment's visual fixes (stereo_target_tracker.h), wired by the composition
  // root before Listen; null: the deployment drives open loop. Must outlive the server.
  void SetArmTracker(TargetTracker* tracker) {
    if (arm_) arm_->tracker = tracker;
  }

  // PublisherInterface: stereo pairs, maps and sky images to every client, newest only.
  void PublishData(const proto::Envelope& envelope) override;

  // SessionHost:
  void OnHello(Session& session, const proto::Hello& hello, proto::Welcome* welcome) override;
  void OnCommand(Session& session, const proto::Command& command) override;
  void OnSessionClosed(Session& session, const std::string& reason, bool link_lost) override;
  void OnWelcomed(Session& session) override;
  void OnSessionReceived(Session& session, const proto::Envelope& envelope) override;
  void OnSessionSending(Session& session, const proto::Envelope& envelope) override;

 private:
  void Accept();
  void ScheduleTelemetry();
  void ScheduleStereoStream();
  void PublishTelemetry();
  // The rover's state now, as telemetry carries it (the welcome carries one too).
  proto::Telemetry BuildTelemetry() const;
  // What a verified certificate lets its holder be: the allow-lists first, then the OU.
  proto::Role RoleOf(const PeerIdentity& peer) const;
  // A frame of `envelope` within the negotiated limit. Over it: an error logged, and for an ack a
  // copy without its payload (the client still learns how its command ended).
  std::shared_ptr<const std::string> Frame(const proto::Envelope& envelope) const;
  // To every welcomed session; `first_client_id`'s first (0: none first).
  void BroadcastReliable(const proto::Envelope& envelope, std::uint32_t first_client_id = 0);
  void BroadcastAck(const proto::CommandAck& ack);
  void AckNow(const Session& session, const proto::Command& command, proto::AckState state,
              proto::Reason reason, const std::string& message);
  // A rejection told to `session` alone (role and rate refusals: never broadcast, so a flood
  // of them costs the other clients nothing).
  // The executive's status in a COMPLETED ack (autonomy_status, autonomy_stop).
  void AckAutonomyStatus(const Session& session, const proto::Command& command, const std::string& message);
  void ReplyNow(Session& session, const proto::Command& command, proto::Reason reason, const std::string& message);
  // rover_cli sim fault: through RoverHardware::faults, refused by a rover without it.
  void HandleSimFault(const Session& session, const proto::Command& command);
  // The commander's link is lost: a manual motion stops (stop_on_commander_link_loss), an
  // autonomous routine follows autonomous_link_loss_policy; an event says which.
  void ApplyLinkLossPolicy(const std::string& who);
  std::shared_ptr<Session> FindSession(std::uint32_t client_id) const;
  std::string Describe(std::uint32_t client_id) const;
  proto::Envelope MakeEvent(proto::Severity severity, const std::string& source, const std::string& text) const;

  boost::asio::io_context& io_;
  proto::RoverConfig config_;
  RoverHardware* hardware_;
  RoverStateStore* state_;
  boost::asio::strand<boost::asio::io_context::executor_type> strand_;
  boost::asio::ip::tcp::acceptor acceptor_;
  std::shared_ptr<boost::asio::ssl::context> tls_;  // null: plain TCP on loopback
  // Stereo pairs and maps to all sessions go out server.bulk_write_slots at a time (null: no limit).
  std::shared_ptr<BulkWriteGate> bulk_gate_;
  boost::asio::steady_timer telemetry_timer_;
  boost::asio::steady_timer stereo_timer_;
  proto::Envelope streamed_pair_;  // server.stream_stereo_period_s: the pair sent each period
  std::string bind_address_;
  std::uint16_t port_ = 0;
  AuthorityRegistry authority_;
  std::atomic<std::uint32_t> next_client_id_{1};
  std::atomic<bool> stopped_{false};

  mutable std::mutex sessions_mutex_;
  std::map<std::uint32_t, std::shared_ptr<Session>> sessions_;

  EnvelopeRecorder* recorder_;
  ServerPersistence persistence_;
  std::unique_ptr<StateKeeper> keeper_;
  std::vector<proto::Envelope> startup_events_;  // told again to each client that joins

  // MicroArm-I's autonomy, when the hardware has an arm; outlives the executor that runs its behaviors.
  std::unique_ptr<ArmServices> arm_;

  // The operator's obstacles, the yard and the navigator's status; outlives the executor.
  std::unique_ptr<NavigationServices> navigation_;
  PerceptionService* perception_ = nullptr;  // may be null: no cameras
  ExecutiveStatusBoard autonomy_board_;  // the executive's status for telemetry and autonomy_status
  ExecutiveSetup executive_setup_;       // navigation_setup_, the arm, config.executive, the board
  NavigationSetup navigation_setup_;  // the planners' options (config.planning) and navigation_

  // Last, so it is destroyed first: its final acks still find the sessions above.
  std::unique_ptr<CommandExecutor> executor_;
};

}  // namespace rover
