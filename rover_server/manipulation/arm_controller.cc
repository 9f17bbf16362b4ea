#include "rover_server/manipulation/arm_controller.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "common/geometry/pose2.h"
#include "rover_server/manipulation/manipulation_options.h"

namespace rover {
namespace {

std::string Fmt(const char* format, double a = 0, double b = 0, double c = 0) {
  char text[240];
  std::snprintf(text, sizeof(text), format, a, b, c);
  return text;
}

}  // namespace

proto::Point3 ToPoint(const Eigen::Vector3d& p) {
  proto::Point3 out;
  out.set_x_m(p.x());
  out.set_y_m(p.y());
  out.set_z_m(p.z());
  return out;
}

ArmController::ArmController(const ArmDevices& devices, const proto::ManipulationOptions& options)
    : devices_(devices),
      options_(options),
      ik_(kinematics_, IkLimitsFrom(options), DegToRad(options.pointing_tolerance_deg())),
      cache_(options.cache()),
      T_rover_arm0_(ToIsometry(options.hand_eye().t_rover_arm0())) {}

MicroArmJoints ArmController::EncoderOffsetsRad() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return offset_rad_;
}

Eigen::Isometry3d ArmController::T_rover_arm0() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return T_rover_arm0_;
}

void ArmController::SetHandEye(const Eigen::Isometry3d& T_rover_arm0) {
  std::lock_guard<std::mutex> lock(mutex_);
  T_rover_arm0_ = T_rover_arm0;
}

MicroArmJoints ArmController::JointsRad() const {
  const JointAngles e = devices_.arm->ReadJoints();
  std::lock_guard<std::mutex> lock(mutex_);
  MicroArmJoints q;
  for (int i = 0; i < kArmJoints; ++i) q[i] = e[i] - offset_rad_[i];
  return q;
}

ToolPose ArmController::ToolInRover(ArmTool tool) const { return ToolInRover(tool, JointsRad()); }

ToolPose ArmController::ToolInRover(ArmTool tool, const MicroArmJoints& q) const {
  const Eigen::Isometry3d t = T_rover_arm0();
  const ToolPose local = kinematics_.Tool(tool, q);
  return {t * local.position_m, t.linear() * local.pointing};
}

std::array<double, 2> ArmController::ReadMicrostrain() const { return devices_.strain->ReadMicrostrain(); }

TipForceEstimate ArmController::TipForceRover(ArmTool tool) const {
  const auto& s = options_.strain();
  TipForceEstimate f = EstimateTipForce(kinematics_, tool, JointsRad(), ReadMicrostrain(),
                                        {s.link2_microstrain_per_n_m(), s.link3_microstrain_per_n_m()},
                                        s.min_conditioning());
  f.force_arm0_n = T_rover_arm0().linear() * f.force_arm0_n;  // now in the rover frame
  return f;
}

StatusOr<MicroArmJoints> ArmController::Solve(ArmTool tool, const Eigen::Vector3d& p_rover,
                                              const Eigen::Vector3d& pointing_rover, double theta5) const {
  const Eigen::Isometry3d T_arm0_rover = T_rover_arm0().inverse();
  IkRequest request;
  request.tool = tool;
  request.position_m = T_arm0_rover * p_rover;
  request.pointing = T_arm0_rover.linear() * pointing_rover;
  request.theta5_rad = theta5;
  const IkResult result = ik_.Solve(request);
  if (!result.ok()) {
    return Status::Error(Fmt("rover-frame target (%.3f, %.3f, %.3f) m: ", p_rover.x(), p_rover.y(), p_rover.z()) +
                         ik_.Explain(request, result.failure));
  }
  return result.q_rad;
}

StatusOr<Eigen::Vector3d> ArmController::DownwardPointing(ArmTool tool, const std::vector<Eigen::Vector3d>& points,
                                                          double theta5, double along_m) const {
  if (points.empty()) return Status::Error("no points to reach");
  const Eigen::Vector3d down(0.0, 0.0, -1.0);
  // The arm's plane at the first point: theta1 does not depend on the pointing (A.4).
  const Eigen::Isometry3d T_arm0_rover = T_rover_arm0().inverse();
  const Eigen::Vector3d p0 = T_arm0_rover * points.front();
  const auto& c = kinematics_.constants();
  const double offset = c.d2_m + c.d3_m + c.d4_m;
  const double ex1 = std::sqrt(std::max(0.0, p0.x() * p0.x() + p0.y() * p0.y() - offset * offset));
  const double theta1 = std::atan2(p0.y(), p0.x()) - std::atan2(offset, ex1);
  const Eigen::Vector3d x1 = T_rover_arm0().linear() * Eigen::Vector3d(std::cos(theta1), std::sin(theta1), 0.0);
  const double max_tilt = DegToRad(options_.max_tilt_deg());
  std::string first_reason;
  for (double tilt = 0.0; tilt <= max_tilt + 1e-9; tilt += DegToRad(2.5)) {
    for (double sign : {-1.0, 1.0}) {
      if (tilt == 0.0 && sign > 0) continue;
      const Eigen::Vector3d n = std::cos(tilt) * down + sign * std::sin(tilt) * x1;
      bool all = true;
      for (const Eigen::Vector3d& p : points) {
        StatusOr<MicroArmJoints> q = Solve(tool, p + along_m * n, n, theta5);
        if (!q.ok()) {
          if (first_reason.empty()) first_reason = q.status().message();
          all = false;
          break;
        }
      }
      if (all) return n;
    }
  }
  return Status::Error(first_reason + Fmt(" (and at every tilt up to %.0f deg)", options_.max_tilt_deg()));
}

ArmStatus ArmController::CheckStrain() {
  const std::array<double, 2> s = ReadMicrostrain();
  const double limit = options_.strain().limit_microstrain();
  {
    std::lock_guard<std::mutex> lock(mutex_);
    peak_microstrain_ = std::max({peak_microstrain_, std::abs(s[0]), std::abs(s[1])});
  }
  for (int k = 0; k < 2; ++k) {
    if (std::abs(s[k]) > limit) {
      return ArmStatus::Error(ArmErrorKind::kStrain,
                              Fmt("link %.0f strain %.0f microstrain is over its %.0f microstrain limit", k + 2, s[k], limit));
    }
  }
  return ArmStatus::Ok();
}

ArmStatus ArmController::MoveEncoders(const JointAngles& target, const RoutineControl& control) {
  if (control.Cancelled()) return ArmStatus::Error(ArmErrorKind::kStopped, "stopped");
  const ArmMotionResult r = devices_.arm->MoveTo(target);
  if (r.stopped) return ArmStatus::Error(ArmErrorKind::kStopped, "stopped");
  if (!r.fault.empty()) {
    // A stall leaves the preload on the links: the gauges tell how bad it is.
    (void)CheckStrain();
    return ArmStatus::Error(ArmErrorKind::kHardware, r.fault);
  }
  return CheckStrain();
}

ArmStatus ArmController::MoveJoints(const MicroArmJoints& q, const RoutineControl& control) {
  if (!homed()) return ArmStatus::Error(ArmErrorKind::kNotHomed, "the arm is not homed");
  for (int i = 0; i < kArmJoints; ++i) {
    const auto& j = options_.joints(i);
    if (!std::isfinite(q[i]) || q[i] < DegToRad(j.min_deg()) - 1e-9 || q[i] > DegToRad(j.max_deg()) + 1e-9) {
      return ArmStatus::Error(ArmErrorKind::kUnreachable,
                              Fmt("theta%.0f = %.1f deg is outside [%.1f, ", i + 1, RadToDeg(q[i]), j.min_deg()) +
                                  Fmt("%.1f] deg", j.max_deg()));
    }
  }
  JointAngles target;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    for (int i = 0; i < kArmJoints; ++i) target[i] = q[i] + offset_rad_[i];
  }
  return MoveEncoders(target, control);
}

ArmStatus ArmController::MoveTool(ArmTool tool, const Eigen::Vector3d& p, const Eigen::Vector3d& n, double theta5,
                                  const RoutineControl& control) {
  StatusOr<MicroArmJoints> q = Solve(tool, p, n, theta5);
  if (!q.ok()) return ArmStatus::Error(ArmErrorKind::kUnreachable, q.status().message());
  SetTool(tool);
  return MoveJoints(*q, control);
}

ArmStatus ArmController::MoveToolLinear(ArmTool tool, const Eigen::Vector3d& to, const Eigen::Vector3d& n,
                                        double theta5, double step_m, const RoutineControl& control,
                                        const std::function<bool()>& stop_when, bool* stopped_early) {
  if (stopped_early) *stopped_early = false;
  if (!homed()) return ArmStatus::Error(ArmErrorKind::kNotHomed, "the arm is not homed");
  const Eigen::Vector3d from = ToolInRover(tool).position_m;
  const double length = (to - from).norm();
  const int steps = std::max(1, static_cast<int>(std::ceil(length / std::max(step_m, 1e-4))));
  std::vector<MicroArmJoints> path;
  path.reserve(steps);
  for (int k = 1; k <= steps; ++k) {
    StatusOr<MicroArmJoints> q = Solve(tool, from + (to - from) * (static_cast<double>(k) / steps), n, theta5);
    if (!q.ok()) return ArmStatus::Error(ArmErrorKind::kUnreachable, q.status().message());
    path.push_back(*q);
  }
  SetTool(tool);
  for (const MicroArmJoints& q : path) {
    if (ArmStatus s = MoveJoints(q, control); !s.ok()) return s;
    if (stop_when && stop_when()) {
      if (stopped_early) *stopped_early = true;
      return ArmStatus::Ok();
    }
  }
  return ArmStatus::Ok();
}

double ArmController::MinClearanceOnPath(const MicroArmJoints& from, const MicroArmJoints& to) const {
  const Eigen::Isometry3d t = T_rover_arm0();
  double lowest = 1e9;
  constexpr int kSamples = 24;
  for (int k = 0; k <= kSamples; ++k) {
    MicroArmJoints q;
    for (int i = 0; i < kArmJoints; ++i) q[i] = from[i] + (to[i] - from[i]) * k / kSamples;
    const auto frames = kinematics_.FrameTransforms(q);
    lowest = std::min(lowest, (t * frames[4].translation()).z());
    for (ArmTool tool : {ArmTool::kGripperScoop, ArmTool::kAbrader, ArmTool::kMicroCamera}) {
      lowest = std::min(lowest, (t * kinematics_.Tool(tool, q).position_m).z());
    }
  }
  return lowest;
}

ArmStatus ArmController::Transit(const MicroArmJoints& q, double clearance_m, const RoutineControl& control) {
  const MicroArmJoints now = JointsRad();
  if (MinClearanceOnPath(now, q) >= clearance_m) return MoveJoints(q, control);
  // Fold up first (the stow's shoulder, elbow and wrist with the base where it is), turn, unfold.
  const MicroArmJoints stow = StowJoints();
  MicroArmJoints folded_here = stow, folded_there = stow;
  folded_here[0] = now[0];
  folded_here[4] = now[4];
  folded_there[0] = q[0];
  folded_there[4] = q[4];
  for (const MicroArmJoints& leg : {folded_here, folded_there, q}) {
    if (ArmStatus s = MoveJoints(leg, control); !s.ok()) return s;
  }
  return ArmStatus::Ok();
}

MicroArmJoints ArmController::StowJoints() const {
  MicroArmJoints q;
  for (int i = 0; i < kArmJoints; ++i) q[i] = DegToRad(options_.joints(i).stow_deg());
  return q;
}

ArmStatus ArmController::Stow(const RoutineControl& control) {
  // Lift clear of the ground before folding: the fold sweeps the tools down past the wrist.
  const ToolPose scoop = ToolInRover(ArmTool::kGripperScoop);
  MicroArmJoints target = StowJoints();
  target[4] = JointsRad()[4];  // the jaw as it is: it may hold a sample
  if (scoop.position_m.z() < 0.15) {
    const MicroArmJoints now = JointsRad();
    const Eigen::Vector3d up = ToolInRover(ArmTool::kGripperScoop, now).position_m + Eigen::Vector3d(0, 0, 0.05);
    StatusOr<MicroArmJoints> lifted = Solve(ArmTool::kGripperScoop, up, ToolInRover(ArmTool::kGripperScoop, now).pointing, now[4]);
    if (lifted.ok()) {
      if (ArmStatus s = MoveJoints(*lifted, control); !s.ok()) return s;
    }
  }
  return Transit(target, 0.03, control);
}

ArmStatus ArmController::HomeJoint(int j, const RoutineControl& control) {
  const double step = DegToRad(options_.homing().step_deg());
  const double coarse = std::max(step, DegToRad(0.5));
  const double search = DegToRad(options_.homing().search_deg());
  auto sensor = [&] { return devices_.home->ReadHomeSensors()[j]; };
  auto reading = [&] { return devices_.arm->ReadJoints()[j]; };
  // A step of joint j alone, from where every joint reads now. A limit ends a sweep, not homing.
  auto step_to = [&](double e_j, bool* at_limit) -> ArmStatus {
    JointAngles target = devices_.arm->ReadJoints();
    target[j] = e_j;
    if (control.Cancelled()) return ArmStatus::Error(ArmErrorKind::kStopped, "stopped");
    const ArmMotionResult r = devices_.arm->MoveTo(target);
    if (r.stopped) return ArmStatus::Error(ArmErrorKind::kStopped, "stopped");
    *at_limit = !r.fault.empty();
    return ArmStatus::Ok();
  };
  const double start = reading();
  bool at_limit = false;
  // 1. Find the window: down from the start, then up.
  if (!sensor()) {
    bool found = false;
    for (double dir : {-1.0, 1.0}) {
      if (ArmStatus s = step_to(start, &at_limit); !s.ok()) return s;
      for (double d = coarse; d <= search + 1e-12 && !found; d += coarse) {
        if (ArmStatus s = step_to(start + dir * d, &at_limit); !s.ok()) return s;
        found = sensor();
        if (at_limit) break;
      }
      if (found) break;
    }
    if (!found) {
      return ArmStatus::Error(ArmErrorKind::kHardware,
                              Fmt("joint %.0f: home sensor not found within +-%.0f deg of where the arm stood", j + 1,
                                  options_.homing().search_deg()));
    }
  }
  // 2. Out of the window downwards, finely: the lower edge.
  double e = reading();
  for (double travelled = 0.0; sensor(); travelled += step) {
    if (travelled > 2.0 * search) return ArmStatus::Error(ArmErrorKind::kHardware, Fmt("joint %.0f: home window never ends", j + 1));
    e -= step;
    if (ArmStatus s = step_to(e, &at_limit); !s.ok()) return s;
    if (at_limit) return ArmStatus::Error(ArmErrorKind::kHardware, Fmt("joint %.0f: reached a stop inside its home window", j + 1));
  }
  const double lower = e + 0.5 * step;
  // 3. Back up through the window: the upper edge.
  bool entered = false;
  double upper = NAN;
  for (double travelled = 0.0; travelled <= 2.0 * search; travelled += step) {
    e += step;
    if (ArmStatus s = step_to(e, &at_limit); !s.ok()) return s;
    const bool on = sensor();
    if (on) entered = true;
    if (entered && !on) {
      upper = e - 0.5 * step;
      break;
    }
    if (at_limit) break;
  }
  if (!std::isfinite(upper)) return ArmStatus::Error(ArmErrorKind::kHardware, Fmt("joint %.0f: no upper edge to its home window", j + 1));
  const double centre = 0.5 * (lower + upper);
  {
    std::lock_guard<std::mutex> lock(mutex_);
    offset_rad_[j] = centre - DegToRad(options_.joints(j).home_deg());
  }
  return step_to(centre, &at_limit);
}

ArmStatus ArmController::Home(const RoutineControl& control) {
  SetActivity("home_arm", "homing");
  if (homed()) {
    // Known well enough to go to the windows first.
    MicroArmJoints home;
    for (int i = 0; i < kArmJoints; ++i) home[i] = DegToRad(options_.joints(i).home_deg());
    if (ArmStatus s = Stow(control); !s.ok() && s.kind == ArmErrorKind::kStopped) return s;
    if (ArmStatus s = MoveJoints(home, control); !s.ok()) return s;
  }
  homed_ = false;
  // The jaw and wrist first: they swing the least mass and stay clear of everything.
  const int order[kArmJoints] = {4, 3, 2, 1, 0};
  for (int k = 0; k < kArmJoints; ++k) {
    SetActivity("home_arm", "homing joint " + std::to_string(order[k] + 1));
    if (ArmStatus s = HomeJoint(order[k], control); !s.ok()) return s;
    control.Progress(0.9 * (k + 1) / kArmJoints);
  }
  homed_ = true;
  SetActivity("home_arm", "stowing");
  ArmStatus s = MoveJoints(StowJoints(), control);
  SetActivity("", "");
  return s;
}

void ArmController::RestoreHoming(const MicroArmJoints& offsets_rad) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    for (int i = 0; i < kArmJoints; ++i) offset_rad_[i] = offsets_rad[i];
  }
  homed_ = true;
}

double ArmController::peak_microstrain() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return peak_microstrain_;
}

void ArmController::ResetPeakStrain() {
  std::lock_guard<std::mutex> lock(mutex_);
  peak_microstrain_ = 0.0;
}

void ArmController::SetActivity(const std::string& routine, const std::string& phase) {
  std::lock_guard<std::mutex> lock(mutex_);
  routine_ = routine;
  phase_ = phase;
}

void ArmController::SetTool(ArmTool tool) {
  std::lock_guard<std::mutex> lock(mutex_);
  tool_ = tool;
}

proto::ArmTelemetry ArmController::Telemetry() const {
  proto::ArmTelemetry t;
  const MicroArmJoints q = JointsRad();
  for (double v : q) t.add_joints_rad(v);
  t.set_homed(homed());
  const Eigen::Isometry3d T = T_rover_arm0();
  const auto frames = kinematics_.FrameTransforms(q);
  for (const auto& f : frames) *t.add_frames_rover_m() = ToPoint(T * f.translation());
  ArmTool tool;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    tool = tool_;
    t.set_routine(routine_);
    t.set_phase(phase_);
  }
  t.set_tool(ArmToolName(tool));
  *t.mutable_tool_rover_m() = ToPoint(T * kinematics_.Tool(tool, q).position_m);
  const std::array<double, 2> s = ReadMicrostrain();
  t.add_microstrain(s[0]);
  t.add_microstrain(s[1]);
  const auto& g = options_.strain();
  const TipForceEstimate f = EstimateTipForce(kinematics_, tool, q, s, {g.link2_microstrain_per_n_m(), g.link3_microstrain_per_n_m()},
                                              g.min_conditioning());
  if (f.ok) *t.mutable_tip_force_rover_n() = ToPoint(T.linear() * f.force_arm0_n);
  t.set_cache_fill_fraction(cache_.fraction_full());
  for (std::uint32_t id : cache_.sample_ids()) t.add_cached_sample_ids(id);
  if (devices_.tray) t.set_tray_angle_rad(devices_.tray->AngleRad());
  return t;
}

}  // namespace rover
