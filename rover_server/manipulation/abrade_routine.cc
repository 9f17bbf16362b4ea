// Sample abrasion with the end effector's rotary tool (thesis 3.6, 4.7), held in a force band
// measured through the links' strain gauges (2.2.2).
#include <algorithm>
#include <cmath>
#include <vector>

#include "rover_server/manipulation/routine_common.h"
#include "rover_server/manipulation/routines.h"

namespace rover {
namespace {

using namespace routine_internal;

// The push back on the abrader's face (against its working direction n), from the gauges; 0 when
// the pose cannot resolve it.
double PushN(const ArmController& arm, const Eigen::Vector3d& n) {
  const TipForceEstimate f = arm.TipForceRover(ArmTool::kAbrader);
  return f.ok ? -f.force_arm0_n.dot(n) : 0.0;
}

}  // namespace

ArmStatus CheckAbrade(const ArmController& arm, const RoutineTarget& target) {
  if (ArmStatus s = CheckPoint(arm, target.p_rover_m, "the sample"); !s.ok()) return s;
  const auto& o = arm.options().abrade();
  const Eigen::Vector3d c = CentreEstimate(arm, target);
  const double z = target.p_rover_m.z();
  StatusOr<Eigen::Vector3d> n = arm.DownwardPointing(
      ArmTool::kAbrader, {{c.x(), c.y(), z + o.approach_height_m()}, {c.x(), c.y(), z - o.max_below_m()}}, 0.0);
  if (!n.ok()) return ArmStatus::Error(ArmErrorKind::kUnreachable, "cannot bring the abrader onto the sample: " + n.status().message());
  // The close-up camera looks for the rock's middle first, with room to look about.
  const Eigen::Vector3d lens(c.x(), c.y(), z + arm.options().image().standoff_m());
  std::vector<Eigen::Vector3d> views = {lens};
  for (const Eigen::Vector3d& d : {Eigen::Vector3d(0.02, 0, 0), Eigen::Vector3d(-0.02, 0, 0), Eigen::Vector3d(0, 0.02, 0),
                                  Eigen::Vector3d(0, -0.02, 0)}) {
    views.push_back(lens + d);
  }
  StatusOr<Eigen::Vector3d> cam = arm.DownwardPointing(ArmTool::kMicroCamera, views, 0.0);
  if (!cam.ok()) return ArmStatus::Error(ArmErrorKind::kUnreachable, "cannot look at the sample before abrading: " + cam.status().message());
  return ArmStatus::Ok();
}

RoutineOutcome AbradeSample(ArmController& arm, const RoutineTarget& target, const RoutineControl& control) {
  RoutineScope scope(arm, "abrade", control);
  constexpr ArmTool kAbrader = ArmTool::kAbrader;
  proto::ArmRoutineResult result;
  result.set_sample_id(target.sample_id);
  *result.mutable_target_rover_m() = ToPoint(target.p_rover_m);
  ArmInterface* hw = arm.devices().arm;
  auto fail = [&](ArmStatus status) {
    (void)hw->SetAbraderOn(false);
    return scope.Finish(std::move(status), result, kAbrader);
  };
  if (ArmStatus s = EnsureHomed(arm, control); !s.ok()) return fail(s);
  if (ArmStatus s = CheckAbrade(arm, target); !s.ok()) return fail(s);
  const auto& o = arm.options().abrade();
  const double z_located = target.p_rover_m.z();
  const Eigen::Vector3d centre = CentreEstimate(arm, target);
  Eigen::Vector3d sight = centre - target.p_rover_m;
  sight.z() = 0.0;
  sight = sight.norm() > 1e-9 ? Eigen::Vector3d(sight.normalized()) : Eigen::Vector3d::UnitX();
  const double step = o.step_m();
  const int attempts = static_cast<int>(o.attempts());
  std::string last_miss;
  for (int attempt = 0; attempt < attempts; ++attempt) {
    result.set_attempts(attempt + 1);
    // A miss lands beside the rock: try further along the line of sight, then nearer.
    const int k = (attempt + 1) / 2;
    const double offset = (attempt % 2 == 1 ? 1.0 : -1.0) * k * arm.options().acquire().retry_step_m();
    Eigen::Vector3d c = centre + offset * sight;
    // The close-up camera finds the rock's middle first: the rotary tool must land on its top,
    // which is narrower than the stereo fix is sure.
    scope.Phase("looking for the rock", 0.05 + 0.2 * attempt / attempts);
    StatusOr<RockSighting> sighting =
        CentreOnRock(arm, c, z_located, arm.options().image().standoff_m(), 3, control);
    if (control.Cancelled()) return fail(ArmStatus::Error(ArmErrorKind::kStopped, "stopped"));
    if (sighting.ok()) c.head<2>() = sighting->centre.head<2>();
    const Eigen::Vector3d top(c.x(), c.y(), z_located + o.approach_height_m());
    const Eigen::Vector3d bottom(c.x(), c.y(), z_located - o.max_below_m());
    // The whole descent, not only its ends: near the wrist's stops theta4 can leave its range
    // between two reachable ends, and the straight-line move would fail halfway down.
    std::vector<Eigen::Vector3d> descent;
    for (int k = 0; k <= 8; ++k) descent.push_back(top + (bottom - top) * (k / 8.0));
    StatusOr<Eigen::Vector3d> pointing = arm.DownwardPointing(kAbrader, descent, 0.0);
    if (!pointing.ok()) return fail(ArmStatus::Error(ArmErrorKind::kUnreachable, pointing.status().message()));
    const Eigen::Vector3d n = *pointing;
    StatusOr<MicroArmJoints> start = arm.Solve(kAbrader, top, n, 0.0);
    if (!start.ok()) return fail(ArmStatus::Error(ArmErrorKind::kUnreachable, start.status().message()));
    arm.SetTool(kAbrader);
    scope.Phase("over the sample", 0.1 + 0.2 * attempt / attempts);
    // Clear of the rock's top while the wrist turns the abrader face down.
    if (ArmStatus s = arm.Transit(*start, z_located + 0.04, control); !s.ok()) return fail(s);
    scope.Phase("feeling for the rock", 0.2 + 0.2 * attempt / attempts);
    bool touched = false;
    ArmStatus down = arm.MoveToolLinear(kAbrader, bottom, n, 0.0, step, control,
                                        [&] { return PushN(arm, n) >= o.force_min_n(); }, &touched);
    if (!down.ok()) return fail(down);
    if (!touched) {
      last_miss = Format("nothing under the abrader down to %.1f cm below the sample's located point", o.max_below_m() * 100);
      continue;
    }
    // Where the face met the surface: the arm's face point plus the spring's compression.
    const double contact_z = arm.ToolInRover(kAbrader).position_m.z() + PushN(arm, n) / o.spring_n_per_m();
    if (contact_z < z_located - o.ground_below_m()) {
      last_miss = Format("the abrader met the ground %.1f cm below the sample's located point, beside the rock",
                         (z_located - contact_z) * 100);
      scope.Phase("missed the rock; lifting", 0.3 + 0.2 * attempt / attempts);
      if (ArmStatus s = arm.MoveJoints(*start, control); !s.ok()) return fail(s);
      continue;
    }
    // Into the band: one spring step at a time.
    auto settle = [&]() -> ArmStatus {
      for (int i = 0; i < 20; ++i) {
        const double f = PushN(arm, n);
        if (f >= o.force_min_n() && f <= o.force_max_n()) return ArmStatus::Ok();
        const Eigen::Vector3d face = arm.ToolInRover(kAbrader).position_m;
        const double dz = f > o.force_max_n() ? step : -step;
        if (ArmStatus s = arm.MoveToolLinear(kAbrader, face + Eigen::Vector3d(0, 0, dz), n, 0.0, step, control); !s.ok()) {
          return s;
        }
      }
      return ArmStatus::Error(ArmErrorKind::kFailed, Format("could not hold the abrader between %.1f and %.1f N", o.force_min_n(),
                                                             o.force_max_n()));
    };
    if (ArmStatus s = settle(); !s.ok()) return fail(s);
    scope.Phase("abrading", 0.5);
    if (Status s = hw->SetAbraderOn(true); !s.ok()) return fail(ArmStatus::Error(ArmErrorKind::kHardware, s.message()));
    double force_sum = 0.0;
    int samples = 0;
    constexpr double kSliceS = 0.5;
    for (double held = 0.0; held < o.hold_s() - 1e-9; held += kSliceS) {
      if (control.Cancelled()) return fail(ArmStatus::Error(ArmErrorKind::kStopped, "stopped"));
      arm.devices().clock->SleepS(std::min(kSliceS, o.hold_s() - held));
      if (ArmStatus s = settle(); !s.ok()) return fail(s);
      force_sum += PushN(arm, n);
      ++samples;
      scope.Phase("abrading", 0.5 + 0.35 * held / std::max(o.hold_s(), 1e-9));
    }
    if (samples == 0) {
      force_sum = PushN(arm, n);
      samples = 1;
    }
    if (Status s = hw->SetAbraderOn(false); !s.ok()) return fail(ArmStatus::Error(ArmErrorKind::kHardware, s.message()));
    result.set_force_n(force_sum / samples);
    scope.Phase("stowing", 0.9);
    const Eigen::Vector3d face = arm.ToolInRover(kAbrader).position_m;
    if (ArmStatus s = arm.MoveToolLinear(kAbrader, face + Eigen::Vector3d(0, 0, o.approach_height_m()), n, 0.0, 0.02, control);
        !s.ok() && s.kind != ArmErrorKind::kStrain) {
      return fail(s);
    }
    if (ArmStatus s = arm.Stow(control); !s.ok()) return fail(s);
    return scope.Finish(ArmStatus::Ok(), result, kAbrader);
  }
  return fail(ArmStatus::Error(ArmErrorKind::kFailed, Format("no rock to abrade after %.0f attempts: ", attempts) + last_miss));
}

}  // namespace rover
