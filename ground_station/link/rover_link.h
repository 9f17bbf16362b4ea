#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>

#include "common/net/tls.h"
#include "common/status/status.h"
#include "proto/envelope.pb.h"

namespace rover {

inline constexpr std::uint16_t kDefaultRoverPort = 47800;

struct LinkOptions {
  std::string host = "127.0.0.1";
  std::uint16_t port = kDefaultRoverPort;
  std::string client_name = "client";
  bool request_authority = true;   // ask for command authority in the hello
  double connect_timeout_s = 5.0;  // TCP connect plus the hello exchange
  bool auto_reconnect = false;     // keep trying after a failure or a lost link (consoles)
  double reconnect_delay_s = 1.0;
  // The frame limit until the welcome; from then on the welcome's max_frame_bytes.
  std::uint32_t max_frame_bytes = 16u << 20;
  // TLS 1.3 with this client's certificate (the server takes the client's role from it). Empty:
  // plain TCP, which only a server configured for plain TCP on loopback accepts. rover_cli and
  // the console fill it from --ca --cert --key, or from the development PKI (common/net/dev_pki.h).
  TlsFiles tls;
  // Sent in the hello instead of this build's version. For testing refusals; leave unset.
  std::optional<std::uint32_t> protocol_version_override;
};

enum class LinkState { kDisconnected, kConnecting, kConnected };
const char* LinkStateName(LinkState state);

// A client connection to rover_server: hello, heartbeats both ways, link-loss detection, command
// sequence numbers and acks. Qt-free; the console and rover_cli both use it.
//
// Handlers run on the link's own I/O thread: keep them short, and hop to your own thread (e.g.
// Qt's queued invocation) before touching widgets. Set handlers before Connect() or Start().
class RoverLink {
 public:
  explicit RoverLink(LinkOptions options);
  ~RoverLink();
  RoverLink(const RoverLink&) = delete;
  RoverLink& operator=(const RoverLink&) = delete;

  void OnTelemetry(std::function<void(const proto::Telemetry&)> handler);
  void OnEvent(std::function<void(const proto::Event&)> handler);
  // Every ack the server broadcasts, this client's and other clients'.
  void OnAck(std::function<void(const proto::CommandAck&)> handler);
  void OnStateChange(std::function<void(LinkState, const std::string& detail)> handler);
  // What the rover sees: stereo pairs, terrain maps, the world map, sky images (and any kind this
  // library does not handle itself). The envelope is the link's; copy what you keep.
  void OnData(std::function<void(const proto::Envelope&)> handler);

  // Connects and completes the hello exchange, blocking up to connect_timeout_s. The error says
  // why: refused connection, timeout, or the server's refusal (e.g. a version mismatch).
  Status Connect();
  // Connects in the background and, with auto_reconnect, keeps reconnecting until Close().
  void Start();
  // Closes the connection and stops reconnecting. Idempotent; the destructor calls it.
  void Close();

  LinkState state() const;
  std::string state_detail() const;  // the last reason for the current state
  proto::Welcome welcome() const;    // valid while connected
  std::optional<proto::Telemetry> latest_telemetry() const;
  // Seconds since the server was last heard from (any message); negative when never.
  double SecondsSinceHeard() const;

  // Sends a command with a fresh sequence number (returned), or fails when not connected.
  StatusOr<std::uint32_t> Send(proto::Command command);
  // Waits for the final ack (COMPLETED, FAILED, CANCELLED or REJECTED) of one of this client's
  // commands. Empty on timeout or when the link drops first.
  std::optional<proto::CommandAck> AwaitFinal(std::uint32_t sequence, double timeout_s);
  // Send and AwaitFinal in one; an error when the command could not be sent or no final ack came.
  StatusOr<proto::CommandAck> Execute(proto::Command command, double timeout_s);

  // Sends bytes as they are, unframed: for tests of the server's handling of bad input.
  void SendRawBytesForTesting(std::string bytes);

 private:
  class Impl;
  std::unique_ptr<Impl> impl_;
};

bool IsFinalAckState(proto::AckState state);

}  // namespace rover
