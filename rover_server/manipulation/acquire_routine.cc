// Sample acquisition and caching (thesis 3.5.4, 4.6, 4.7).
#include <cmath>

#include "common/geometry/pose2.h"
#include "rover_server/manipulation/routine_common.h"
#include "rover_server/manipulation/routines.h"

namespace rover {
namespace {

using namespace routine_internal;

// The scoop's jaw tip for the joints that put the *closed* jaw's tip at `closed_tip_rover` (scoop
// down), with the jaw opened to `jaw_rad`: the joint angles are those of the closed solve, so the
// mouth line (end effector's centre to the closed tip) is where the routine wants it.
StatusOr<Eigen::Vector3d> OpenTipFor(const ArmController& arm, const Eigen::Vector3d& closed_tip_rover, double jaw_rad) {
  StatusOr<MicroArmJoints> q = arm.Solve(ArmTool::kGripperScoop, closed_tip_rover, kDown, 0.0);
  if (!q.ok()) return q.status();
  MicroArmJoints open = *q;
  open[4] = jaw_rad;
  return arm.ToolInRover(ArmTool::kGripperScoop, open).position_m;
}

StatusOr<MicroArmJoints> MouthAt(const ArmController& arm, const Eigen::Vector3d& closed_tip_rover, double jaw_rad) {
  StatusOr<MicroArmJoints> q = arm.Solve(ArmTool::kGripperScoop, closed_tip_rover, kDown, 0.0);
  if (!q.ok()) return q.status();
  MicroArmJoints out = *q;
  out[4] = jaw_rad;
  return out;
}

// The deposit: the mouth's middle (half a jaw back from the closed tip) at the deposit height over
// the cache's opening, the scoop as near to pointing down as the joint limits let it (the cache
// sits close to the arm's base, where the shoulder cannot lean back far enough for vertical).
StatusOr<MicroArmJoints> CachePose(const ArmController& arm, double jaw_rad) {
  const auto& c = arm.options().cache();
  const Eigen::Vector3d mouth(c.x_m(), c.y_m(), c.z_m() + c.deposit_height_m());
  const double half_jaw = 0.5 * arm.kinematics().constants().l5_m;
  StatusOr<Eigen::Vector3d> n = arm.DownwardPointing(ArmTool::kGripperScoop, {mouth}, 0.0, half_jaw);
  if (!n.ok()) return n.status();
  StatusOr<MicroArmJoints> q = arm.Solve(ArmTool::kGripperScoop, mouth + half_jaw * *n, *n, 0.0);
  if (!q.ok()) return q.status();
  MicroArmJoints out = *q;
  out[4] = jaw_rad;
  return out;
}

Eigen::Vector3d GraspTip(const ArmController& arm, const Eigen::Vector3d& centre, const RoutineTarget& target) {
  return {centre.x(), centre.y(), target.p_rover_m.z() - arm.options().acquire().mouth_below_m()};
}

}  // namespace

ArmStatus CheckAcquire(const ArmController& arm, const RoutineTarget& target) {
  if (ArmStatus s = CheckPoint(arm, target.p_rover_m, "the sample"); !s.ok()) return s;
  const auto& o = arm.options().acquire();
  const Eigen::Vector3d grasp = GraspTip(arm, CentreEstimate(arm, target), target);
  for (const Eigen::Vector3d& p : {grasp, Eigen::Vector3d(grasp + Eigen::Vector3d(0, 0, o.approach_height_m()))}) {
    StatusOr<MicroArmJoints> q = arm.Solve(ArmTool::kGripperScoop, p, kDown, 0.0);
    if (!q.ok()) return ArmStatus::Error(ArmErrorKind::kUnreachable, "cannot reach the sample with the scoop: " + q.status().message());
  }
  if (StatusOr<MicroArmJoints> q = CachePose(arm, 0.0); !q.ok()) {
    return ArmStatus::Error(ArmErrorKind::kUnreachable, "cannot reach the sample cache: " + q.status().message());
  }
  // Unknown sizes are measured by the grasp; the smallest sample must fit at least.
  const double diameter = target.size_m > 0.0 ? target.size_m : 0.02;
  if (Status room = arm.cache().CheckRoom(diameter); !room.ok()) return ArmStatus::Error(ArmErrorKind::kRefused, room.message());
  return ArmStatus::Ok();
}

RoutineOutcome AcquireAndCache(ArmController& arm, const RoutineTarget& target, const RoutineControl& control) {
  RoutineScope scope(arm, "acquire", control);
  constexpr ArmTool kScoop = ArmTool::kGripperScoop;
  proto::ArmRoutineResult result;
  result.set_sample_id(target.sample_id);
  *result.mutable_target_rover_m() = ToPoint(target.p_rover_m);
  auto fail = [&](ArmStatus status, ArmTool tool) { return scope.Finish(std::move(status), result, tool); };
  if (ArmStatus s = EnsureHomed(arm, control); !s.ok()) return fail(s, kScoop);
  if (ArmStatus s = CheckAcquire(arm, target); !s.ok()) return fail(s, kScoop);
  const auto& o = arm.options().acquire();
  ArmInterface* hw = arm.devices().arm;
  const double jaw_open = DegToRad(o.jaw_open_deg());
  const double l5 = arm.kinematics().constants().l5_m;
  const Eigen::Vector3d centre = CentreEstimate(arm, target);
  // Retries step along the line of sight, where the located point is least certain.
  Eigen::Vector3d sight = centre - target.p_rover_m;
  sight.z() = 0.0;
  sight = sight.norm() > 1e-9 ? Eigen::Vector3d(sight.normalized()) : Eigen::Vector3d::UnitX();

  scope.Phase("opening the jaw", 0.05);
  if (Status s = hw->SetGripperOpen(true); !s.ok()) return fail(ArmStatus::Error(ArmErrorKind::kHardware, s.message()), kScoop);
  bool held = false;
  double jaw_held = 0.0;
  Eigen::Vector3d grasp_tip;
  const int attempts = static_cast<int>(o.attempts());
  for (int attempt = 0; attempt < attempts && !held; ++attempt) {
    result.set_attempts(attempt + 1);
    // 0, +1, -1, +2, ... retry steps.
    const int k = (attempt + 1) / 2;
    const double offset = (attempt % 2 == 1 ? 1.0 : -1.0) * k * o.retry_step_m();
    grasp_tip = GraspTip(arm, centre + offset * sight, target);
    const Eigen::Vector3d above_tip = grasp_tip + Eigen::Vector3d(0, 0, o.approach_height_m());
    StatusOr<MicroArmJoints> above = MouthAt(arm, above_tip, jaw_open);
    StatusOr<Eigen::Vector3d> down = OpenTipFor(arm, grasp_tip, jaw_open);
    if (!above.ok() || !down.ok()) {
      return fail(ArmStatus::Error(ArmErrorKind::kUnreachable, (!above.ok() ? above : StatusOr<MicroArmJoints>(down.status())).status().message()), kScoop);
    }
    scope.Phase("over the sample", 0.1 + 0.3 * attempt / attempts);
    if (ArmStatus s = arm.Transit(*above, 0.03, control); !s.ok()) return fail(s, kScoop);
    scope.Phase("lowering the scoop", 0.15 + 0.3 * attempt / attempts);
    ArmStatus lowered = arm.MoveToolLinear(kScoop, *down, kDown, jaw_open, arm.options().linear_step_m(), control);
    // Meeting the rock or firm soil on the way down is where the jaw closes: the sample may be in
    // the mouth already. Anything else is a failure.
    if (!lowered.ok() && lowered.kind != ArmErrorKind::kHardware) return fail(lowered, kScoop);
    scope.Phase("closing the jaw", 0.2 + 0.3 * attempt / attempts);
    const Status closed = hw->SetGripperOpen(false);
    if (control.Cancelled()) return fail(ArmStatus::Error(ArmErrorKind::kStopped, "stopped"), kScoop);
    jaw_held = arm.JointsRad()[4];
    held = jaw_held > DegToRad(o.grasp_min_jaw_deg());
    if (!held && !closed.ok() && closed.message().find("stalled") == std::string::npos) {
      return fail(ArmStatus::Error(ArmErrorKind::kHardware, closed.message()), kScoop);
    }
    if (!held) {
      scope.Phase("missed; trying again", 0.25 + 0.3 * attempt / attempts);
      if (Status s = hw->SetGripperOpen(true); !s.ok()) return fail(ArmStatus::Error(ArmErrorKind::kHardware, s.message()), kScoop);
      if (ArmStatus s = arm.MoveJoints(*above, control); !s.ok()) return fail(s, kScoop);
    }
  }
  if (!held) {
    return fail(ArmStatus::Error(ArmErrorKind::kFailed, Format("no sample in the jaw after %.0f attempts", attempts)), kScoop);
  }
  // The jaw stopped on the rock: its gap is the sample's size.
  const double diameter = l5 * std::sin(jaw_held);
  if (Status room = arm.cache().CheckRoom(diameter); !room.ok()) {
    scope.Phase("putting it back", 0.6);
    (void)hw->SetGripperOpen(true);
    return fail(ArmStatus::Error(ArmErrorKind::kRefused, room.message() + "; the sample was put back"), kScoop);
  }
  scope.Phase("lifting", 0.6);
  // Straight up to the carry height, or as near it as the arm reaches out here.
  const Eigen::Vector3d tip = arm.ToolInRover(kScoop).position_m;
  Eigen::Vector3d lifted = tip;
  for (double z = std::max(tip.z(), o.carry_height_m()); z > tip.z() + 0.02; z -= 0.02) {
    lifted.z() = z;
    if (arm.Solve(kScoop, lifted, kDown, jaw_held).ok()) break;
  }
  if (ArmStatus s = arm.MoveToolLinear(kScoop, lifted, kDown, jaw_held, 0.05, control); !s.ok()) return fail(s, kScoop);
  scope.Phase("carrying to the cache", 0.7);
  StatusOr<MicroArmJoints> at_cache = CachePose(arm, jaw_held);
  if (!at_cache.ok()) return fail(ArmStatus::Error(ArmErrorKind::kUnreachable, at_cache.status().message()), kScoop);
  if (ArmStatus s = arm.Transit(*at_cache, 0.05, control); !s.ok()) return fail(s, kScoop);
  scope.Phase("depositing", 0.85);
  if (Status s = hw->SetGripperOpen(true); !s.ok()) {
    return fail(ArmStatus::Error(ArmErrorKind::kFailed, "deposit refused: " + s.message()), kScoop);
  }
  // The sample is in the cache whatever the record file says; a failed write is told, not fatal.
  if (Status recorded = arm.cache().Deposit(target.sample_id, diameter); !recorded.ok()) {
    result.set_note("cached, but the cache record was not saved: " + recorded.message());
  }
  result.set_cache_fill_fraction(arm.cache().fraction_full());
  scope.Phase("stowing", 0.9);
  if (Status s = hw->SetGripperOpen(false); !s.ok()) return fail(ArmStatus::Error(ArmErrorKind::kHardware, s.message()), kScoop);
  if (ArmStatus s = arm.Stow(control); !s.ok()) return fail(s, kScoop);
  return scope.Finish(ArmStatus::Ok(), result, kScoop);
}

}  // namespace rover
