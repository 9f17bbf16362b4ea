#include "rover_server/behaviors/drive_behaviors.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <optional>

#include "common/geometry/pose2.h"
#include "rover_server/behaviors/look_behavior.h"
#include "rover_server/behaviors/safety_monitor.h"

namespace rover {
namespace {

std::string Format(const char* format, double a, double b = 0.0) {
  char text[160];
  std::snprintf(text, sizeof(text), format, a, b);
  return text;
}

// What one motion is measured in: `rate` is the drive's nominal rate in the motion's own unit
// (m or rad) per second; messages show amounts times `display_scale` (negative for a backward or
// clockwise motion, so messages carry the command's sign) in `display_unit`.
struct MotionUnits {
  const char* done_verb;  // "moved", "turned"
  double rate;
  double display_scale;
  const char* display_unit;
};

// Shared loop for both motions: `total` and `step` are in the motion's own unit, `move` runs one
// increment for a duration and returns what the drive did. With the safety monitor each
// increment is checked before (estimate, hazard ahead) and after (the drive's report, the look's
// camera and registration); a stuck or slipping step is recovered from (back off, another
// heading) until the monitor gives up, and any stop ends the motion with the monitor's reason.
template <typename MoveFn>
Outcome RunIncrements(BehaviorContext& context, double total, double step, MotionUnits units, bool turn,
                      double sign, MoveFn move, bool* looked) {
  const double rate = units.rate;
  const double k = units.display_scale;
  const std::string unit = std::string(" ") + units.display_unit;
  std::optional<SafetyMonitor> monitor;
  if (context.safety && context.safety->enabled()) monitor.emplace(*context.safety, &context);
  *looked = monitor && monitor->looks();
  double done = 0.0;
  std::string notes;
  auto failed = [&](const SafetyVerdict& v) {
    monitor->Report(v);
    return Outcome::Failed(v.reason, v.message + Format("; stopped after %.3f of %.3f", done * k, total * k) + unit);
  };
  context.report_progress(0.0);
  // The look before the first forward step: the hazard check needs the terrain ahead.
  if (monitor && !turn && sign > 0.0) {
    if (SafetyVerdict v = monitor->Look(); !v.ok()) return failed(v);
  }
  while (total - done > 1e-9) {
    if (context.cancelled()) {
      return Outcome::Cancelled(Format("stopped after %.3f of %.3f", done * k, total * k) + unit);
    }
    const double increment = std::min(step, total - done);
    const SafetyStep safety_step{turn, sign * increment, increment / rate};
    if (monitor) {
      if (SafetyVerdict v = monitor->BeforeStep(safety_step); !v.ok()) return failed(v);
    }
    const DriveResult result = move(increment / rate);
    context.state->ApplyOdometry(result);
    if (!result.fault.empty()) {
      return Outcome::Failed(proto::REASON_HARDWARE_FAULT, "drive fault: " + result.fault);
    }
    const double moved = result.duration_s * rate;
    done += moved;
    context.report_progress(std::clamp(done / total, 0.0, 1.0));
    if (result.collided) {
      return Outcome::Failed(proto::REASON_COLLISION,
                             Format("collision after %.3f of %.3f", done * k, total * k) + unit);
    }
    if (result.stopped || context.cancelled()) {
      return Outcome::Cancelled(Format("stopped after %.3f of %.3f", done * k, total * k) + unit);
    }
    if (monitor) {
      SafetyVerdict v = monitor->AfterStep(safety_step, result);
      if (v.action == SafetyVerdict::Action::kStop) return failed(v);
      if (v.action == SafetyVerdict::Action::kRecover) {
        monitor->Report(v);
        double heading_change = 0.0;
        if (SafetyVerdict r = monitor->Recover(turn, v.message, &heading_change); !r.ok()) return failed(r);
        if (heading_change != 0.0) notes += Format("; recovered on a heading %+.0f deg off", RadToDeg(heading_change));
        continue;
      }
    } else if (moved <= 0.0) {
      return Outcome::Failed(proto::REASON_HARDWARE_FAULT, "the drive did not move");
    }
  }
  return Outcome::Completed(std::string(units.done_verb) + Format(" %.3f", done * k) + unit + notes);
}

}  // namespace

Outcome DriveDistanceBehavior::Run(BehaviorContext& context) {
  DriveInterface* drive = context.hardware->drive;
  const bool forward = distance_m_ >= 0.0;
  bool looked = false;
  Outcome outcome = RunIncrements(
      context, std::abs(distance_m_), increment_m_, {"moved", drive->NominalSpeedMPerS(), forward ? 1.0 : -1.0, "m"},
      false, forward ? 1.0 : -1.0,
      [&](double duration_s) { return forward ? drive->Forward(duration_s) : drive->Backward(duration_s); }, &looked);
  if (!looked) outcome.message += LookAfterMotion(context);
  return outcome;
}

Outcome RotateBehavior::Run(BehaviorContext& context) {
  DriveInterface* drive = context.hardware->drive;
  const TurnDirection direction = angle_deg_ >= 0.0 ? TurnDirection::kLeft : TurnDirection::kRight;
  bool looked = false;
  Outcome outcome = RunIncrements(
      context, DegToRad(std::abs(angle_deg_)), DegToRad(increment_deg_),
      {"turned", drive->NominalTurnRateRadPerS(), std::copysign(RadToDeg(1.0), angle_deg_), "deg"}, true,
      angle_deg_ >= 0.0 ? 1.0 : -1.0, [&](double duration_s) { return drive->TurnInPlace(duration_s, direction); },
      &looked);
  if (!looked) outcome.message += LookAfterMotion(context);
  return outcome;
}

}  // namespace rover
