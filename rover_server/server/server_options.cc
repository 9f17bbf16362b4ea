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
  if (o.autonomous_link_loss_policy() != proto::LINK_LOSS_POLICY_UNSPECIFIED &&
      o.autonomous_link_loss_policy() != proto::LINK_LOSS_CARRY_ON && o.autonomous_link_loss_policy() != proto::LINK_LOSS_STOP) {
    return Status::Error("server.autonomous_link_loss_policy must be LINK_LOSS_CARRY_ON or LINK_LOSS_STOP");
  }
  return Status::Ok();
}

}  // namespace rover
