// Force-adaptive soil trenching (thesis 3.6): the scoop is pulled along the trench in passes, and
// the depth of each pass (the bite) follows the strain the soil raised on the links, so soft soil
// is dug in a few deep passes and hard soil in many shallow ones, the links' strain staying under
// their limit either way. The fixed pattern (adaptive = false) takes the same bite every pass.
#include <algorithm>
#include <cmath>
#include <vector>

#include "common/geometry/pose2.h"
#include "rover_server/manipulation/routine_common.h"
#include "rover_server/manipulation/routines.h"

namespace rover {
namespace {

using namespace routine_internal;
constexpr ArmTool kScoop = ArmTool::kGripperScoop;

struct TrenchLine {
  Eigen::Vector3d start = Eigen::Vector3d::Zero();  // on the rover's ground plane
  Eigen::Vector3d direction = Eigen::Vector3d::UnitX();  // horizontal, towards the arm's base
};

// The trench runs along the arm's plane through its start, so the base joint stays still while the
// scoop is pulled in: the stroke is the planar arm's own motion.
StatusOr<TrenchLine> LineFor(const ArmController& arm, const TrenchRequest& r) {
  TrenchLine line;
  line.start = {r.x_m, r.y_m, 0.0};
  StatusOr<MicroArmJoints> q = arm.Solve(kScoop, line.start, kDown, 0.0);
  if (!q.ok()) return q.status();
  const Eigen::Vector3d x1_arm0(std::cos((*q)[0]), std::sin((*q)[0]), 0.0);
  line.direction = -(arm.T_rover_arm0().linear() * x1_arm0);
  line.direction.z() = 0.0;
  line.direction.normalize();
  return line;
}

double MaxAbs(const std::array<double, 2>& s) { return std::max(std::abs(s[0]), std::abs(s[1])); }

}  // namespace

ArmStatus CheckTrench(const ArmController& arm, const TrenchRequest& r) {
  const auto& o = arm.options().trench();
  if (!std::isfinite(r.length_m) || r.length_m <= 0.0 || r.length_m > o.max_length_m()) {
    return ArmStatus::Error(ArmErrorKind::kRefused, Format("trench length %.3f m must be in (0, %.2f] m", r.length_m, o.max_length_m()));
  }
  if (!std::isfinite(r.depth_m) || r.depth_m <= 0.0 || r.depth_m > o.max_depth_m()) {
    return ArmStatus::Error(ArmErrorKind::kRefused, Format("trench depth %.3f m must be in (0, %.2f] m", r.depth_m, o.max_depth_m()));
  }
  if (ArmStatus s = CheckPoint(arm, {r.x_m, r.y_m, 0.0}, "the trench's start"); !s.ok()) return s;
  StatusOr<TrenchLine> line = LineFor(arm, r);
  if (!line.ok()) return ArmStatus::Error(ArmErrorKind::kUnreachable, "cannot reach the trench's start: " + line.status().message());
  const Eigen::Vector3d end = line->start + r.length_m * line->direction;
  if (ArmStatus s = CheckPoint(arm, end, "the trench's end"); !s.ok()) return s;
  // Both ends, from above the surface to below the floor (the surface is found by touch).
  for (const Eigen::Vector3d& p : {line->start, end}) {
    for (double dz : {o.approach_height_m() + 0.03, -r.depth_m - 0.03}) {
      if (StatusOr<MicroArmJoints> q = arm.Solve(kScoop, p + Eigen::Vector3d(0, 0, dz), kDown, 0.0); !q.ok()) {
        return ArmStatus::Error(ArmErrorKind::kUnreachable, "the trench leaves the scoop's reach: " + q.status().message());
      }
    }
  }
  return ArmStatus::Ok();
}

RoutineOutcome DigTrench(ArmController& arm, const TrenchRequest& r, const RoutineControl& control) {
  RoutineScope scope(arm, "trench", control);
  proto::ArmRoutineResult result;
  *result.mutable_target_rover_m() = ToPoint({r.x_m, r.y_m, 0.0});
  auto fail = [&](ArmStatus status) { return scope.Finish(std::move(status), result, kScoop); };
  if (ArmStatus s = EnsureHomed(arm, control); !s.ok()) return fail(s);
  if (ArmStatus s = CheckTrench(arm, r); !s.ok()) return fail(s);
  const auto& o = arm.options().trench();
  const double limit = arm.options().strain().limit_microstrain();
  const double target_strain = o.strain_target_fraction() * limit;
  StatusOr<TrenchLine> line = LineFor(arm, r);
  if (!line.ok()) return fail(ArmStatus::Error(ArmErrorKind::kUnreachable, line.status().message()));
  const Eigen::Vector3d dir = line->direction;
  arm.SetTool(kScoop);
  if (Status s = arm.devices().arm->SetGripperOpen(false); !s.ok()) return fail(ArmStatus::Error(ArmErrorKind::kHardware, s.message()));

  // 1. Find the surface at both ends by feel: lower the closed scoop until the gauges rise.
  auto touch = [&](const Eigen::Vector3d& p, double* surface_z) -> ArmStatus {
    const Eigen::Vector3d high = p + Eigen::Vector3d(0, 0, o.approach_height_m() + 0.03);
    StatusOr<MicroArmJoints> q = arm.Solve(kScoop, high, kDown, 0.0);
    if (!q.ok()) return ArmStatus::Error(ArmErrorKind::kUnreachable, q.status().message());
    if (ArmStatus s = arm.Transit(*q, 0.02, control); !s.ok()) return s;
    double baseline = 0.0;
    for (int i = 0; i < 4; ++i) baseline += MaxAbs(arm.ReadMicrostrain()) / 4;
    bool felt = false;
    const Eigen::Vector3d low = p - Eigen::Vector3d(0, 0, r.depth_m + 0.03);
    ArmStatus s = arm.MoveToolLinear(kScoop, low, kDown, 0.0, 0.003, control,
                                     [&] { return MaxAbs(arm.ReadMicrostrain()) > baseline + o.touch_microstrain(); }, &felt);
    if (!s.ok()) return s;
    if (!felt) return ArmStatus::Error(ArmErrorKind::kFailed, "no soil under the scoop where the trench should start");
    *surface_z = arm.ToolInRover(kScoop).position_m.z();
    const Eigen::Vector3d up = arm.ToolInRover(kScoop).position_m + Eigen::Vector3d(0, 0, o.approach_height_m());
    return arm.MoveToolLinear(kScoop, up, kDown, 0.0, 0.02, control);
  };
  const Eigen::Vector3d end = line->start + r.length_m * dir;
  double z_start = 0.0, z_end = 0.0;
  scope.Phase("finding the surface", 0.02);
  if (ArmStatus s = touch(line->start, &z_start); !s.ok()) return fail(s);
  if (ArmStatus s = touch(end, &z_end); !s.ok()) return fail(s);

  // 2. Passes. Stations every stroke step along the trench remember how deep each got.
  const int stations = std::max(2, static_cast<int>(std::ceil(r.length_m / o.stroke_step_m())) + 1);
  std::vector<double> dug(stations, 0.0);  // depth below the surface reached at each station
  auto surface_at = [&](int i) { return z_start + (z_end - z_start) * i / (stations - 1); };
  auto point_at = [&](int i, double depth) {
    Eigen::Vector3d p = line->start + r.length_m * dir * (static_cast<double>(i) / (stations - 1));
    p.z() = surface_at(i) - depth;
    return p;
  };
  double bite = r.adaptive ? o.first_bite_m() : o.fixed_bite_m();
  const double goal = r.depth_m;
  int passes = 0;
  double volume = 0.0;
  while (passes < static_cast<int>(o.max_passes())) {
    const double shallowest = *std::min_element(dug.begin(), dug.end());
    if (shallowest >= goal - o.depth_tolerance_m()) break;
    ++passes;
    scope.Phase("pass " + std::to_string(passes), std::min(0.95, 0.1 + 0.85 * shallowest / goal));
    // Above the start, then down to this pass's floor at the first station.
    // Back along the trench above the surface (a joint-space move could dip into it).
    if (ArmStatus s = arm.MoveToolLinear(kScoop, point_at(0, -o.approach_height_m()), kDown, 0.0, 0.03, control); !s.ok()) {
      return fail(s);
    }
    double lift = 0.0;  // raised mid-stroke when the soil pushes back harder than planned
    double peak = 0.0;
    for (int i = 0; i < stations; ++i) {
      const double depth = std::clamp(std::min(goal, dug[i] + bite) - lift, dug[i], goal);
      const Eigen::Vector3d p = point_at(i, depth);
      ArmStatus s = i == 0 ? arm.MoveToolLinear(kScoop, p, kDown, 0.0, 0.01, control) : arm.MoveTool(kScoop, p, kDown, 0.0, control);
      if (!s.ok()) {
        // Over the limit or stalled: this is the stop the issue asks for; the scope lifts clear.
        result.set_passes(passes);
        result.set_trench_depth_m(*std::min_element(dug.begin(), dug.end()));
        result.set_trench_volume_m3(volume);
        return fail(s);
      }
      const double strain = MaxAbs(arm.ReadMicrostrain());
      peak = std::max(peak, strain);
      volume += std::max(0.0, depth - dug[i]) * o.scoop_width_m() * (r.length_m / (stations - 1));
      dug[i] = std::max(dug[i], depth);
      if (r.adaptive && strain > 1.1 * target_strain) {
        // Harder soil than the bite was planned for: ride up by the excess for the rest of the stroke.
        lift += bite * std::min(1.0, (strain - target_strain) / std::max(strain, 1e-9));
      }
    }
    // Out at the end, back above the start for the next pass.
    const Eigen::Vector3d out = point_at(stations - 1, -o.approach_height_m());
    if (ArmStatus s = arm.MoveToolLinear(kScoop, out, kDown, 0.0, 0.02, control); !s.ok()) return fail(s);
    if (r.adaptive) {
      // Next bite: scale to land the peak on the target (strain ~ cut depth), at most doubling.
      const double scale = peak > 1.0 ? target_strain / peak : 2.0;
      bite = std::clamp(bite * std::clamp(scale, 0.5, 2.0), o.min_bite_m(), o.max_bite_m());
    }
  }
  result.set_passes(passes);
  result.set_trench_depth_m(*std::min_element(dug.begin(), dug.end()));
  result.set_trench_volume_m3(volume);
  const double reached = *std::min_element(dug.begin(), dug.end());
  scope.Phase("stowing", 0.97);
  if (ArmStatus s = arm.Stow(control); !s.ok()) return fail(s);
  if (reached < goal - o.depth_tolerance_m()) {
    return fail(ArmStatus::Error(ArmErrorKind::kFailed, Format("reached %.1f of %.1f cm in %.0f passes", reached * 100, goal * 100,
                                                               passes)));
  }
  return scope.Finish(ArmStatus::Ok(), result, kScoop);
}

}  // namespace rover
