#include "rover_server/manipulation/routine_common.h"

#include <cmath>
#include <cstdio>

namespace rover::routine_internal {

std::string Format(const char* format, double a, double b, double c, double d) {
  char text[320];
  std::snprintf(text, sizeof(text), format, a, b, c, d);
  return text;
}

proto::Point3 ToPoint(const Eigen::Vector3d& p) {
  proto::Point3 out;
  out.set_x_m(p.x());
  out.set_y_m(p.y());
  out.set_z_m(p.z());
  return out;
}

ArmStatus CheckPoint(const ArmController& arm, const Eigen::Vector3d& p, const char* what) {
  if (!p.allFinite()) return ArmStatus::Error(ArmErrorKind::kRefused, std::string(what) + " is not a finite point");
  if (std::abs(p.x()) > 3.0 || std::abs(p.y()) > 3.0 || p.z() < -0.5 || p.z() > 1.0) {
    return ArmStatus::Error(ArmErrorKind::kRefused,
                            std::string(what) + Format(" (%.3f, %.3f, %.3f) m is outside the rover's surroundings", p.x(), p.y(), p.z()));
  }
  const auto& b = arm.options().body();
  if (p.x() < b.front_x_m() + b.margin_m() && std::abs(p.y()) < b.half_width_m() + b.margin_m() && p.x() > -1.0) {
    return ArmStatus::Error(ArmErrorKind::kRefused,
                            std::string(what) + Format(" (%.3f, %.3f, %.3f) m is under the rover's body (its front is at x = %.3f m)",
                                                       p.x(), p.y(), p.z(), b.front_x_m()));
  }
  return ArmStatus::Ok();
}

double DiameterOrNominal(const ArmController& arm, const RoutineTarget& target) {
  return target.size_m > 0.0 ? target.size_m : arm.options().acquire().nominal_sample_diameter_m();
}

Eigen::Vector3d CentreEstimate(const ArmController& arm, const RoutineTarget& target) {
  // The cameras sit at the front of the body on its centre line.
  const Eigen::Vector2d camera(arm.options().body().front_x_m(), 0.0);
  Eigen::Vector2d sight = target.p_rover_m.head<2>() - camera;
  if (sight.norm() < 1e-6) return target.p_rover_m;
  sight.normalize();
  const double shift = 0.7 * 0.5 * DiameterOrNominal(arm, target);
  Eigen::Vector3d c = target.p_rover_m;
  c.head<2>() += shift * sight;
  return c;
}

RoutineScope::RoutineScope(ArmController& arm, const std::string& name, const RoutineControl& control)
    : arm_(arm), name_(name), control_(control), start_s_(arm.devices().clock->NowS()) {
  arm_.ResetPeakStrain();
  arm_.SetActivity(name_, "starting");
  control_.Progress(0.0);
}

RoutineScope::~RoutineScope() { arm_.SetActivity("", ""); }

void RoutineScope::Phase(const std::string& phase, double progress) {
  arm_.SetActivity(name_, phase);
  control_.Progress(progress);
}

RoutineOutcome RoutineScope::Finish(ArmStatus status, proto::ArmRoutineResult result, ArmTool tool) {
  if (!status.ok() && status.kind != ArmErrorKind::kStopped && status.kind != ArmErrorKind::kRefused &&
      status.kind != ArmErrorKind::kUnreachable && arm_.homed()) {
    arm_.SetActivity(name_, "retreating");
    Retreat(arm_, tool, 0.05);
  }
  RoutineOutcome out;
  out.status = std::move(status);
  out.result = std::move(result);
  out.result.set_routine(name_);
  out.result.set_duration_s(arm_.devices().clock->NowS() - start_s_);
  out.result.set_peak_microstrain(arm_.peak_microstrain());
  return out;
}

void Retreat(ArmController& arm, ArmTool tool, double height_m) {
  const RoutineControl none;
  const ToolPose now = arm.ToolInRover(tool);
  const MicroArmJoints q = arm.JointsRad();
  for (double h = height_m; h > 0.004; h *= 0.5) {
    StatusOr<MicroArmJoints> up = arm.Solve(tool, now.position_m + Eigen::Vector3d(0, 0, h), now.pointing, q[4]);
    if (!up.ok()) continue;
    const ArmStatus s = arm.MoveJoints(*up, none);
    if (s.ok() || s.kind == ArmErrorKind::kStrain) break;
  }
  (void)arm.Stow(none);
}

ArmStatus EnsureHomed(ArmController& arm, const RoutineControl& control) {
  if (arm.homed()) return ArmStatus::Ok();
  RoutineControl quiet;
  quiet.cancelled = control.cancelled;
  return arm.Home(quiet);
}

}  // namespace rover::routine_internal
