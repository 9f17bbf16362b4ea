#pragma once

#include <functional>
#include <string>

#include "proto/autonomy.pb.h"
#include "proto/commands.pb.h"
#include "proto/safety.pb.h"
#include "rover_server/behaviors/publisher.h"
#include "rover_server/behaviors/rover_state.h"
#include "rover_server/hardware/rover_hardware.h"

namespace rover {

// How a behavior ended: COMPLETED, FAILED or CANCELLED, with the reason and a sentence.
struct Outcome {
  proto::AckState state = proto::ACK_COMPLETED;
  proto::Reason reason = proto::REASON_NONE;
  std::string message;
  // An arm routine's result, carried in the final ack (the micro-camera's close-up among it).
  bool has_arm_result = false;
  proto::ArmRoutineResult arm_result;
  // segment's result (blobs, 3-D locations, interest, stage images), carried in the final ack.
  bool has_segment_result = false;
  proto::SegmentResult segment_result;
  // goto's and roam's result (steps, turns, the track), carried in the final ack.
  bool has_navigation_result = false;
  proto::NavigationResult navigation_result;
  // The executive's status (autonomy_start), carried in the final ack.
  bool has_autonomy_status = false;
  proto::AutonomyStatus autonomy_status;

  static Outcome Completed(std::string message) { return Make(proto::ACK_COMPLETED, proto::REASON_NONE, std::move(message)); }
  static Outcome Failed(proto::Reason reason, std::string message) {
    return Make(proto::ACK_FAILED, reason, std::move(message));
  }
  static Outcome Cancelled(std::string message) { return Make(proto::ACK_CANCELLED, proto::REASON_STOPPED, std::move(message)); }
  static Outcome Make(proto::AckState state, proto::Reason reason, std::string message) {
    Outcome out;
    out.state = state;
    out.reason = reason;
    out.message = std::move(message);
    return out;
  }
};

// What a running behavior may touch. Behaviors poll `cancelled` between steps and report progress
// as a fraction in [0, 1]; the executor turns both into acks.
class PerceptionService;

struct BehaviorContext {
  RoverHardware* hardware = nullptr;
  RoverStateStore* state = nullptr;
  PerceptionService* perception = nullptr;  // null when the rover has no calibrated cameras
  PublisherInterface* publisher = nullptr;   // null when nobody listens (tools, tests)
  // The safety monitor's options (safety_monitor.h); null or disabled: motions run unmonitored.
  const proto::SafetyOptions* safety = nullptr;
  std::function<void(double fraction)> report_progress;
  std::function<bool()> cancelled;
  // Why the behavior was cancelled, once `cancelled` says so (may be empty or unset).
  std::function<std::string()> cancel_reason;
};

// One long-running action on the rover (drive, rotate, later: navigate, acquire, trench...).
class Behavior {
 public:
  virtual ~Behavior() = default;
  virtual std::string Name() const = 0;
  virtual Outcome Run(BehaviorContext& context) = 0;
  // A routine the rover carries out on its own (goto, roam, the executive) rather than a manual
  // motion the operator watches step by step. On the commander's link loss a manual motion stops
  // (ServerOptions.stop_on_commander_link_loss); an autonomous one follows the server's
  // autonomous_link_loss_policy.
  virtual bool Autonomous() const { return false; }
};

}  // namespace rover
