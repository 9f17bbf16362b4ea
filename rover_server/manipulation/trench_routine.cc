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
  const auto& g = arm.options().strain();
  // The soil's push on the scoop against the pull (the gauges through the Jacobian, thesis 2.2.2).
  auto resisting_n = [&]() {
    const TipForceEstimate f = arm.TipForceRover(kScoop);
    return f.ok ? std::max(0.0, -f.force_arm0_n.dot(dir)) : 0.0;
  };
  // The push the links take at a station's pose before either gauge reaches the target strain:
  // strain_k = gain_k (J_k . u) f for a force f along u = -dir (the pull's resistance).
  auto allowed_n = [&](int i, double depth) {
    StatusOr<MicroArmJoints> q = arm.Solve(kScoop, point_at(i, depth), kDown, 0.0);
    if (!q.ok()) return 0.0;
    const Eigen::Matrix<double, 3, 5> J = arm.kinematics().PositionJacobian(kScoop, *q);
    const Eigen::Vector3d u = arm.T_rover_arm0().linear().transpose() * (-dir);
    const double per_n = std::max(std::abs(g.link2_microstrain_per_n_m() * J.col(1).dot(u)),
                                  std::abs(g.link3_microstrain_per_n_m() * J.col(2).dot(u)));
    return per_n > 1e-9 ? target_strain / per_n : 0.0;
  };
  // Adaptive: how hard the soil resists per metre of bite, learned from level pulls. It starts
  // from a scratch test at the trench's start (one station pulled 1 cm deep), so the first pass
  // already takes the bite this soil allows. The fixed pattern never asks.
  double resistance_n_per_m = 0.0;
  const double goal = r.depth_m;
  const double finished = goal - o.depth_tolerance_m();
  int passes = 0;
  double volume = 0.0;
  auto bite_for = [&](int i) {
    if (!r.adaptive || resistance_n_per_m <= 0.0) return r.adaptive ? o.first_bite_m() : o.fixed_bite_m();
    const double planned = std::min(goal, dug[i] + o.max_bite_m());
    return std::clamp(allowed_n(i, planned) / resistance_n_per_m, o.min_bite_m(), o.max_bite_m());
  };
  const double digging_start_s = arm.devices().clock->NowS();
  if (r.adaptive) {
    scope.Phase("feeling the soil", 0.05);
    constexpr double kScratchM = 0.01;
    ArmStatus s = arm.MoveToolLinear(kScoop, point_at(0, -o.approach_height_m()), kDown, 0.0, 0.03, control);
    if (s.ok()) s = arm.MoveToolLinear(kScoop, point_at(0, kScratchM), kDown, 0.0, 0.01, control);
    if (s.ok()) s = arm.MoveTool(kScoop, point_at(1, kScratchM), kDown, 0.0, control);
    if (!s.ok()) return fail(s);
    resistance_n_per_m = resisting_n() / kScratchM;
    // The scratch's 1 cm is not counted as dug: the first pass's face there is its whole depth.
    if (ArmStatus up = arm.MoveToolLinear(kScoop, point_at(1, -o.approach_height_m()), kDown, 0.0, 0.02, control); !up.ok()) {
      return fail(up);
    }
  }
  while (passes < static_cast<int>(o.max_passes())) {
    // The stations still short of the depth. The adaptive pattern strokes over just those; the
    // fixed pattern always the whole trench.
    int first = -1, last = -1;
    for (int i = 0; i < stations; ++i) {
      if (dug[i] < finished) {
        if (first < 0) first = i;
        last = i;
      }
    }
    if (first < 0) break;
    if (!r.adaptive) {
      first = 0;
      last = stations - 1;
    }
    ++passes;
    const double shallowest = *std::min_element(dug.begin(), dug.end());
    scope.Phase("pass " + std::to_string(passes), std::min(0.95, 0.1 + 0.85 * shallowest / goal));
    // Along the trench above the surface to the stroke's start (a joint-space move could dip in).
    if (ArmStatus s = arm.MoveToolLinear(kScoop, point_at(first, -o.approach_height_m()), kDown, 0.0, 0.03, control); !s.ok()) {
      return fail(s);
    }
    double previous_depth = -1.0;
    double cut_cap = o.max_bite_m();  // lowered for the rest of a stroke that met harder soil
    for (int i = first; i <= last; ++i) {
      double depth = std::clamp(dug[i] + std::min(bite_for(i), cut_cap), dug[i], goal);
      // A deeper bite comes in as a slope, at most 1 cm a station: a steep descent while pulling
      // meets the face and the burial at once. Changes under 2 mm are not worth making: a pull
      // that stays level is also the one whose reading says how the soil resists (a slight dip at
      // the end of a move loads the links as a plunge does).
      if (previous_depth >= 0.0) {
        depth = std::max(dug[i], std::min(depth, previous_depth + 0.01));
        if (std::abs(depth - previous_depth) < 0.002) depth = std::max(dug[i], previous_depth);
      }
      const Eigen::Vector3d p = point_at(i, depth);
      ArmStatus s;
      if (i == first) {
        s = arm.MoveToolLinear(kScoop, p, kDown, 0.0, 0.01, control);
      } else if (i == stations - 1) {
        // The trench's end: pulled there, the scoop's leading edge would shove the end wall (the
        // whole depth of uncut soil). Out of the cut, over, and straight down into it instead.
        s = arm.MoveToolLinear(kScoop, point_at(i - 1, -0.005), kDown, 0.0, 0.02, control);
        if (s.ok()) s = arm.MoveToolLinear(kScoop, point_at(i, -0.005), kDown, 0.0, 0.02, control);
        if (s.ok()) s = arm.MoveToolLinear(kScoop, p, kDown, 0.0, 0.01, control);
      } else if (r.adaptive) {
        // Felt along the way, half a centimetre at a time: soil harder than the estimate (a
        // patch, the burial near the trench's end) lifts the scoop for the rest of the stroke
        // before the links take it.
        bool harder = false;
        s = arm.MoveToolLinear(kScoop, p, kDown, 0.0, 0.005, control,
                               [&] { return MaxAbs(arm.ReadMicrostrain()) > 1.1 * target_strain; }, &harder);
        if (s.ok() && harder) {
          const double excess = target_strain / std::max(1.0, MaxAbs(arm.ReadMicrostrain()));
          cut_cap = std::max(o.min_bite_m(), 0.7 * excess * std::max(o.min_bite_m(), depth - dug[i]));
          depth = std::clamp(dug[i] + cut_cap, dug[i], goal);
          s = arm.MoveToolLinear(kScoop, point_at(i, depth), kDown, 0.0, 0.005, control);
          previous_depth = -1.0;  // not a level reading
        }
      } else {
        s = arm.MoveTool(kScoop, p, kDown, 0.0, control);
      }
      if (!s.ok()) {
        // Over the limit or stalled: the stop the limit is for; the scope lifts the scoop clear.
        result.set_passes(passes);
        result.set_trench_depth_m(*std::min_element(dug.begin(), dug.end()));
        result.set_trench_volume_m3(volume);
        return fail(s);
      }
      const double cut = std::max(0.0, depth - dug[i]);
      volume += cut * o.scoop_width_m() * (r.length_m / (stations - 1));
      dug[i] = std::max(dug[i], depth);
      // Only a level pull through a real bite tells how the soil answers one: a plunge or a
      // descent loads the links differently, and a station finishing its last millimetres reads
      // as soft soil. The estimate follows the soil along the trench (softer or harder patches)
      // and the deepening trench (the burial adds to every bite): harder at once, softer only by
      // a fifth a station, since one low reading followed by a deep bite is how links get overloaded.
      const bool level = previous_depth >= 0.0 && std::abs(depth - previous_depth) < 0.002 && i != stations - 1;
      previous_depth = depth;
      if (r.adaptive && level && cut >= 0.005) {
        const double measured = resisting_n() / cut;
        resistance_n_per_m = std::clamp(measured, 0.8 * resistance_n_per_m, 3.0 * resistance_n_per_m);
      }
    }
    // Out of the trench where the stroke ended.
    if (ArmStatus s = arm.MoveToolLinear(kScoop, point_at(last, -o.approach_height_m()), kDown, 0.0, 0.02, control); !s.ok()) {
      return fail(s);
    }
  }
  result.set_passes(passes);
  result.set_trench_depth_m(*std::min_element(dug.begin(), dug.end()));
  result.set_trench_volume_m3(volume);
  result.set_digging_s(arm.devices().clock->NowS() - digging_start_s);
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
