#include "rover_server/server/server_options.h"

#include <cmath>

#include "common/framing/frame_codec.h"

namespace rover {

Status ValidateServerOptions(const proto::ServerOptions& o) {
  auto positive = [](double v) { return std::isfinite(v) && v > 0.0; };
  if (!positive(o.heartbeat_period_s()) || o.heartbeat_period_s() > 60.0) {
    return Status::Error("server.heartbeat_period_s must be in (0, 60] (protocol: 1)");
  }
  if (o.heartbeats_until_lost() < 2) return Status::Error("server.heartbeats_until_lost must be >= 2");
  if (o.max_frame_bytes() < 1024 || o.max_frame_bytes() > kAbsoluteMaxFrameBytes) {
    return Status::Error("server.max_frame_bytes must be in [1024, " +
                         std::to_string(kAbsoluteMaxFrameBytes) + "]");
  }
  if (!positive(o.telemetry_period_s())) return Status::Error("server.telemetry_period_s must be > 0");
  if (o.max_pending_reliable() < 16) return Status::Error("server.max_pending_reliable must be >= 16");
  if (o.max_queued_commands() < 1) return Status::Error("server.max_queued_commands must be >= 1");
  if (!positive(o.hello_timeout_s())) return Status::Error("server.hello_timeout_s must be > 0");
  if (o.max_sessions() < 1) return Status::Error("server.max_sessions must be >= 1");
  if (o.max_pending_reliable_bytes() < o.max_frame_bytes()) {
    return Status::Error("server.max_pending_reliable_bytes must be >= server.max_frame_bytes (one largest frame must fit)");
  }
  if (!positive(o.write_timeout_s())) return Status::Error("server.write_timeout_s must be > 0");
  if (o.max_hello_frame_bytes() < 256 || o.max_hello_frame_bytes() > o.max_frame_bytes()) {
    return Status::Error("server.max_hello_frame_bytes must be in [256, server.max_frame_bytes]");
  }
  if (!std::isfinite(o.commands_per_s()) || o.commands_per_s() < 0) {
    return Status::Error("server.commands_per_s must be >= 0 (0: no limit)");
  }
  if (o.commands_per_s() > 0 && o.command_burst() < 1) {
    return Status::Error("server.command_burst must be >= 1 when commands_per_s is set");
  }
  if (!std::isfinite(o.keepalive_idle_s()) || o.keepalive_idle_s() < 0) {
    return Status::Error("server.keepalive_idle_s must be >= 0 (0: off)");
  }
  if (!positive(o.handshake_timeout_s())) return Status::Error("server.handshake_timeout_s must be > 0");
  if (!std::isfinite(o.stream_stereo_period_s()) || o.stream_stereo_period_s() < 0) {
    return Status::Error("server.stream_stereo_period_s must be >= 0 (0: off)");
  }
  if (o.bulk_write_slots() > 1024) return Status::Error("server.bulk_write_slots must be <= 1024 (0: no limit)");
  if (!std::isfinite(o.bulk_slot_s()) || o.bulk_slot_s() < 0 || o.bulk_slot_s() > 10) {
    return Status::Error("server.bulk_slot_s must be in [0, 10] (0: held until the write ends)");
  }
  const proto::TlsOptions& tls = o.tls();
  const int given = !tls.ca_file().empty() + !tls.cert_file().empty() + !tls.key_file().empty();
  if (given != 0 && given != 3) {
    return Status::Error("server.tls needs ca_file, cert_file and key_file together");
  }
  if (tls.plain_tcp() && given != 0) {
    return Status::Error("server.tls.plain_tcp and certificate files exclude each other");
  }
  if (o.autonomous_link_loss_policy() != proto::LINK_LOSS_POLICY_UNSPECIFIED &&
      o.autonomous_link_loss_policy() != proto::LINK_LOSS_CARRY_ON && o.autonomous_link_loss_policy() != proto::LINK_LOSS_STOP) {
    return Status::Error("server.autonomous_link_loss_policy must be LINK_LOSS_CARRY_ON or LINK_LOSS_STOP");
  }
  return Status::Ok();
}

}  // namespace rover
