// Science-instrument deployment (thesis 2.1.1, 3.6, 4.7): the 4-bar tray under the body swings
// its instrument down and forward, so the rover has to drive the sample under it first.
#include <algorithm>
#include <cmath>

#include "common/geometry/pose2.h"
#include "rover_server/manipulation/routine_common.h"
#include "rover_server/manipulation/routines.h"

namespace rover {
namespace {

using namespace routine_internal;

// Rover x at which the pad comes down on a surface `height_m` above the rover's ground plane.
double PadXForHeight(const proto::InstrumentTrayOptions& t, double height_m) {
  const double s = std::clamp((t.pivot_z_m() - height_m) / t.link_m(), 0.0, 1.0);
  return t.pivot_x_m() - t.link_m() * std::cos(std::asin(s));
}

double PadHeight(const proto::InstrumentTrayOptions& t, double angle_rad) {
  return t.pivot_z_m() - t.link_m() * std::sin(angle_rad);
}

}  // namespace

ArmStatus CheckDeploy(const ArmController& arm, const RoutineTarget& target) {
  if (ArmStatus s = CheckPoint(arm, target.p_rover_m, "the sample"); !s.ok()) return s;
  const auto& o = arm.options().deploy();
  const Eigen::Vector3d& p = target.p_rover_m;
  const double range = std::hypot(p.x(), p.y());
  if (range > o.max_range_m()) {
    return ArmStatus::Error(ArmErrorKind::kUnreachable,
                            Format("the sample is %.2f m away; the instrument deployment drives at most %.2f m", range, o.max_range_m()));
  }
  if (p.x() <= 0.0) {
    return ArmStatus::Error(ArmErrorKind::kUnreachable, "the sample is behind the rover; the tray deploys forward only");
  }
  if (!arm.devices().tray || !arm.devices().drive) {
    return ArmStatus::Error(ArmErrorKind::kRefused, "this rover has no instrument tray or drive");
  }
  return ArmStatus::Ok();
}

RoutineOutcome DeployInstrument(ArmController& arm, const RoutineTarget& target, TargetTracker* tracker,
                                const RoutineControl& control) {
  RoutineScope scope(arm, "deploy", control);
  constexpr ArmTool kTool = ArmTool::kGripperScoop;
  proto::ArmRoutineResult result;
  result.set_sample_id(target.sample_id);
  *result.mutable_target_rover_m() = ToPoint(target.p_rover_m);
  InstrumentTrayInterface* tray = arm.devices().tray;
  DriveInterface* drive = arm.devices().drive;
  auto fail = [&](ArmStatus status) {
    if (tray) (void)tray->MoveTo(0.0);
    return scope.Finish(std::move(status), result, kTool);
  };
  if (ArmStatus s = CheckDeploy(arm, target); !s.ok()) return fail(s);
  if (ArmStatus s = EnsureHomed(arm, control); !s.ok()) return fail(s);
  const auto& o = arm.options().deploy();
  const auto& t = arm.options().tray();
  scope.Phase("stowing the arm and tray", 0.02);
  if (ArmStatus s = arm.Stow(control); !s.ok()) return fail(s);
  if (StatusOr<bool> r = tray->MoveTo(0.0); !r.ok()) return fail(ArmStatus::Error(ArmErrorKind::kHardware, r.status().message()));

  // The sample's centre, and the x the pad will meet its top at. The located point is on the
  // sample's side, below its top by up to a radius; the pad needs only to come down within its own
  // radius of the centre.
  Eigen::Vector3d c = CentreEstimate(arm, target);
  const double height = std::max(0.0, target.p_rover_m.z());
  const double x_pad = PadXForHeight(t, height);
  double slip = o.nominal_slip();
  double turn_slip = o.nominal_slip();
  const double speed = drive->NominalSpeedMPerS();
  const double rate = drive->NominalTurnRateRadPerS();

  auto report = [&](const DriveResult& r) -> ArmStatus {
    if (control.odometry) control.odometry(r);
    if (r.stopped || control.Cancelled()) return ArmStatus::Error(ArmErrorKind::kStopped, "stopped");
    if (!r.fault.empty()) return ArmStatus::Error(ArmErrorKind::kHardware, "drive fault: " + r.fault);
    if (r.collided) return ArmStatus::Error(ArmErrorKind::kHardware, "the rover ran into something on the way to the sample");
    return ArmStatus::Ok();
  };
  // Drives a signed distance in moves of at most `chunk` (each move's slip is its own draw, so
  // short moves average it down); returns the distance the drive believes it covered.
  auto drive_by = [&](double metres, double chunk) -> ArmStatus {
    double left = std::abs(metres);
    while (left > 1e-4) {
      const double d = std::min(chunk, left);
      const DriveResult r = metres > 0 ? drive->Forward(d / speed) : drive->Backward(d / speed);
      if (ArmStatus s = report(r); !s.ok()) return s;
      left -= d;
    }
    return ArmStatus::Ok();
  };
  auto turn_by = [&](double angle) -> ArmStatus {
    const DriveResult r = drive->TurnInPlace(std::abs(angle) / rate, angle > 0 ? TurnDirection::kLeft : TurnDirection::kRight);
    return report(r);
  };
  auto relocate = [&](const Eigen::Vector3d& predicted) -> Eigen::Vector3d {
    if (!tracker) return predicted;
    StatusOr<Eigen::Vector3d> seen = tracker->Relocate(predicted);
    if (!seen.ok()) return predicted;
    // The tracker sees the same near side of the rock as the first fix did.
    RoutineTarget again = target;
    again.p_rover_m = *seen;
    return CentreEstimate(arm, again);
  };

  // Approach: turn to face it, drive to the last fix while it is still in view, then the blind leg.
  constexpr int kMaxLegs = 8;
  for (int leg = 0; leg < kMaxLegs; ++leg) {
    scope.Phase("approaching", 0.05 + 0.05 * leg);
    const double bearing = std::atan2(c.y(), c.x());
    if (std::abs(c.y()) > o.align_tolerance_m()) {
      const double commanded = bearing / (1.0 - turn_slip);
      if (ArmStatus s = turn_by(commanded); !s.ok()) return fail(s);
      const Eigen::Vector3d predicted(std::hypot(c.x(), c.y()) * std::cos(bearing - commanded * (1.0 - turn_slip)),
                                      std::hypot(c.x(), c.y()) * std::sin(bearing - commanded * (1.0 - turn_slip)), c.z());
      const Eigen::Vector3d seen = relocate(predicted);
      if (tracker) {
        const double turned = bearing - std::atan2(seen.y(), seen.x());
        if (std::abs(commanded) > DegToRad(2.0)) turn_slip = std::clamp(1.0 - turned / commanded, 0.0, 0.8);
      }
      c = seen;
      continue;
    }
    if (tracker && c.x() > o.fix_at_x_m() + 0.03) {
      const double distance = c.x() - o.fix_at_x_m();
      const double commanded = distance / (1.0 - slip);
      if (ArmStatus s = drive_by(commanded, 0.1); !s.ok()) return fail(s);
      const Eigen::Vector3d seen = relocate(c - Eigen::Vector3d(distance, 0, 0));
      const double moved = c.x() - seen.x();
      if (commanded > 0.05) slip = std::clamp(1.0 - moved / commanded, 0.0, 0.8);
      c = seen;
      continue;
    }
    break;
  }
  scope.Phase("driving over the sample", 0.5);
  const double blind = c.x() - x_pad;
  if (ArmStatus s = drive_by(blind / (1.0 - slip), 0.05); !s.ok()) return fail(s);

  // Touch down; nudge forward and back until the pad stops on the sample rather than the ground.
  const double min_height = std::max(o.min_contact_height_m(), o.contact_height_fraction() * height);
  const int tries = 1 + 2 * static_cast<int>(o.search_steps());
  double at = 0.0;  // where the rover is relative to the first touch-down, along its x
  for (int k = 0; k < tries; ++k) {
    const int n = (k + 1) / 2;
    const double want = (k % 2 == 1 ? -1.0 : 1.0) * n * o.search_step_m();  // behind first: slip leaves it short
    if (k > 0) {
      if (ArmStatus s = drive_by((want - at) / (1.0 - slip), 0.05); !s.ok()) return fail(s);
      at = want;
    }
    result.set_attempts(k + 1);
    scope.Phase("lowering the instrument", 0.6 + 0.3 * k / tries);
    StatusOr<bool> touched = tray->MoveTo(DegToRad(t.max_deg()));
    if (!touched.ok()) return fail(ArmStatus::Error(ArmErrorKind::kHardware, touched.status().message()));
    const double contact = PadHeight(t, tray->AngleRad());
    if (*touched && contact >= min_height) {
      scope.Phase("instrument on the sample", 0.95);
      *result.mutable_target_rover_m() = ToPoint({x_pad, 0.0, contact});
      if (StatusOr<bool> up = tray->MoveTo(0.0); !up.ok()) {
        return fail(ArmStatus::Error(ArmErrorKind::kHardware, up.status().message()));
      }
      return scope.Finish(ArmStatus::Ok(), result, kTool);
    }
    if (StatusOr<bool> up = tray->MoveTo(0.0); !up.ok()) return fail(ArmStatus::Error(ArmErrorKind::kHardware, up.status().message()));
    if (control.Cancelled()) return fail(ArmStatus::Error(ArmErrorKind::kStopped, "stopped"));
  }
  return fail(ArmStatus::Error(ArmErrorKind::kFailed,
                               Format("the instrument never came down on the sample (%.0f touch-downs within +-%.1f cm)", tries,
                                      o.search_steps() * o.search_step_m() * 100)));
}

}  // namespace rover
