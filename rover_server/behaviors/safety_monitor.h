#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core/mat.hpp>

#include "common/status/status.h"
#include "proto/safety.pb.h"
#include "proto/session.pb.h"
#include "rover_server/behaviors/behavior.h"
#include "rover_server/behaviors/perception_service.h"

namespace rover {

class ArmController;

// What the monitor makes of a step: carry on, recover (stuck or slipping: back off, another
// heading), or stop with the reason.
struct SafetyVerdict {
  enum class Action { kContinue, kRecover, kStop };
  Action action = Action::kContinue;
  proto::Reason reason = proto::REASON_NONE;
  std::string message;  // a sentence for the operators: what was seen

  bool ok() const { return action == Action::kContinue; }
  static SafetyVerdict Continue() { return {}; }
  static SafetyVerdict Recover(std::string message) { return {Action::kRecover, proto::REASON_STUCK, std::move(message)}; }
  static SafetyVerdict Stop(proto::Reason reason, std::string message) {
    return {Action::kStop, reason, std::move(message)};
  }
};

// One drive step as commanded: a straight move (signed metres) or a turn in place (signed
// radians, counter-clockwise positive), and the time the drive was asked to run.
struct SafetyStep {
  bool turn = false;
  double amount = 0.0;
  double duration_s = 0.0;
};

// The safety monitor of thesis 5.5, per drive step, for any behavior that moves the rover
// (drive_forward and rotate now; goto, roam and the executive call it the same way):
//
//   BeforeStep  the estimate is a number; a forward step has no hazard in the corridor ahead of
//               the latest terrain map (never motion into a hazard).
//   CheckDrive  the drive's own report: a step that ran less than min_progress_fraction of its
//               time stalled (a wheel held): recover.
//   CheckLook   the look after the step: no image or a useless one (camera fault: stop); the
//               registration's measured motion against the odometry (thesis 5.5.1's slipping
//               and snagged wheels: recover); registrations refused several steps running (stop);
//               the estimate a number (stop). After a recovery a step the registration cannot
//               confirm (refused) is taken as stuck again.
//   Recover     backs off, turns to the next heading of +1, -1, +2, -2 x retry_turn_deg (a turn
//               in place only backs off), and gives up with REASON_STUCK after max_recoveries.
//
// Every verdict that is not kContinue is published as an event. Not thread-safe: one per
// running behavior, on the command thread.
class SafetyMonitor {
 public:
  // `options` must have passed ValidateSafetyOptions(); `context` must outlive the monitor.
  // `autonomous` (Behavior::Autonomous): registrations refused max_refused_registrations steps
  // running stop an autonomous routine; a manual motion, which the operator watches and which
  // carries on by dead reckoning on a featureless plain (thesis 5.3.5), is warned once instead.
  SafetyMonitor(const proto::SafetyOptions& options, BehaviorContext* context, bool autonomous = false);

  // True when the monitor takes a stereo pair around each step (perception wired, looks after
  // motions asked for, look_every_increment set).
  bool looks() const { return looks_; }

  SafetyVerdict BeforeStep(const SafetyStep& step);
  SafetyVerdict CheckDrive(const SafetyStep& step, const DriveResult& reported) const;
  // `step` is the motion since the previous look (null: none, e.g. the look before the first).
  SafetyVerdict CheckLook(const SafetyStep* step, const StatusOr<PerceptionService::LookResult>& look);
  // CheckDrive, then (when looks()) a look and CheckLook.
  SafetyVerdict AfterStep(const SafetyStep& step, const DriveResult& reported);
  // A look and CheckLook without a motion before it (the look before a forward motion's first step).
  SafetyVerdict Look();
  // `turn` tells a turn in place (back off only) from a straight motion (back off, then turn to
  // the next heading). `heading_change_rad` receives the turn made.
  SafetyVerdict Recover(bool turn, const std::string& why, double* heading_change_rad = nullptr);

  // Registrations that could not run for want of terrain-map points, or whose maps do not
  // constrain the motion (a featureless plain, degenerate pairs), are not refusals of a measured
  // correction: with this set, an autonomous routine carries on by dead reckoning there (thesis
  // 5.3.5), warned once, instead of counting them towards max_refused_registrations. Refusals that
  // speak against the odometry (residual, a correction too large, too few pairs within reach) still
  // count.
  void set_dead_reckon_when_featureless(bool on) { dead_reckon_when_featureless_ = on; }

  int recoveries() const { return recoveries_; }
  // Publishes `verdict` as an event (WARNING_HI for a stop, WARNING_LO for a recovery).
  void Report(const SafetyVerdict& verdict) const;

 private:
  SafetyVerdict CheckEstimate() const;
  SafetyVerdict CheckHazard() const;

  proto::SafetyOptions options_;
  BehaviorContext* context_;
  bool looks_ = false;
  bool autonomous_ = false;
  bool warned_refusals_ = false;
  bool dead_reckon_when_featureless_ = false;
  bool warned_featureless_ = false;
  int recoveries_ = 0;
  bool confirmed_since_recovery_ = true;  // a registration has confirmed a step since the last recovery
  int refused_running_ = 0;
  bool have_map_ = false;
  std::vector<Eigen::Vector3f> map_rover_m_;  // the latest look's terrain map, rover frame
};

// Immerkaer's fast noise estimate of a grey image (grey levels, 1 sigma): the mean absolute
// response of the Laplacian difference kernel, which cancels smooth structure. 0 for an empty image.
double EstimateImageNoiseSigma(const cv::Mat& gray);

// A homed arm's encoders against its IR home sensors (thesis 2.2.3; stow is the home pose): a
// joint whose encoder says it is home while its sensor does not see it, or whose sensor sees it
// home while its encoder is more than 3 deg away, has an encoder fault (stop, REASON_ARM_FAULT).
SafetyVerdict CheckArmEncoders(const ArmController& arm);

}  // namespace rover
