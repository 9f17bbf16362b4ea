#include "rover_server/behaviors/safety_monitor.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include <opencv2/imgproc.hpp>

#include "common/geometry/pose2.h"
#include "rover_server/manipulation/arm_controller.h"

namespace rover {
namespace {

std::string Fmt(const char* format, double a = 0, double b = 0, double c = 0) {
  char text[240];
  std::snprintf(text, sizeof(text), format, a, b, c);
  return text;
}

// Below this the registration's measurement is too small to compare with (a few mm, a degree).
constexpr double kMinComparableM = 0.02;
constexpr double kMinComparableRad = 0.035;
// The yards' relief (a few cm over metres) raises the ground at most this much within a corridor.
constexpr float kMaxGroundRiseM = 0.03f;

}  // namespace

double EstimateImageNoiseSigma(const cv::Mat& gray) {
  if (gray.empty() || gray.rows < 3 || gray.cols < 3 || gray.type() != CV_8UC1) return 0.0;
  const cv::Mat kernel = (cv::Mat_<float>(3, 3) << 1, -2, 1, -2, 4, -2, 1, -2, 1);
  cv::Mat response;
  cv::filter2D(gray, response, CV_32F, kernel, cv::Point(-1, -1), 0, cv::BORDER_REPLICATE);
  const cv::Rect inner(1, 1, gray.cols - 2, gray.rows - 2);
  const double sum = cv::sum(cv::abs(response(inner)))[0];
  return std::sqrt(M_PI / 2.0) * sum / (6.0 * inner.area());
}

SafetyMonitor::SafetyMonitor(const proto::SafetyOptions& options, BehaviorContext* context, bool autonomous)
    : options_(options), context_(context), autonomous_(autonomous) {
  looks_ = context_->perception && context_->perception->options().look_after_motion() &&
           options_.look_every_increment();
}

void SafetyMonitor::Report(const SafetyVerdict& verdict) const {
  if (verdict.ok() || !context_->publisher) return;
  context_->publisher->PublishEvent(
      verdict.action == SafetyVerdict::Action::kStop ? proto::SEVERITY_WARNING_HI : proto::SEVERITY_WARNING_LO,
      "safety", verdict.message);
}

SafetyVerdict SafetyMonitor::CheckEstimate() const {
  const RoverStateSnapshot s = context_->state->Snapshot();
  if (!s.estimate_fault.empty()) return SafetyVerdict::Stop(proto::REASON_ESTIMATE_INVALID, "safe stop: " + s.estimate_fault);
  if (!s.T_world_rover.IsFinite()) {
    return SafetyVerdict::Stop(proto::REASON_ESTIMATE_INVALID, "safe stop: the pose estimate is not a number");
  }
  return SafetyVerdict::Continue();
}

SafetyVerdict SafetyMonitor::CheckHazard() const {
  if (!have_map_) return SafetyVerdict::Continue();
  std::vector<float> heights;
  for (const Eigen::Vector3f& p : map_rover_m_) {
    if (p.x() >= 0.0f && p.x() <= options_.hazard_lookahead_m() && std::abs(p.y()) <= options_.hazard_half_width_m()) {
      heights.push_back(p.z());
    }
  }
  if (heights.size() < options_.hazard_min_points()) return SafetyVerdict::Continue();
  std::vector<float> sorted = heights;
  const std::size_t k = sorted.size() / 5;
  std::nth_element(sorted.begin(), sorted.begin() + k, sorted.end());
  // The corridor's ground: its low points, but never more than kMaxGroundRiseM above the plane
  // the wheels stand on, so a rock that fills the corridor is not taken for rising ground.
  const float ground = std::min(sorted[k], kMaxGroundRiseM);
  std::size_t above = 0;
  float top = ground;
  for (float z : heights) {
    if (z - ground > options_.hazard_height_m()) {
      ++above;
      top = std::max(top, z);
    }
  }
  if (above < options_.hazard_min_points()) return SafetyVerdict::Continue();
  return SafetyVerdict::Stop(proto::REASON_HAZARD,
                             Fmt("safe stop: an obstacle %.0f cm high within %.2f m ahead", 100.0 * (top - ground),
                                 options_.hazard_lookahead_m()) +
                                 " (" + std::to_string(above) + " terrain-map points above half a wheel); not driving into it");
}

SafetyVerdict SafetyMonitor::BeforeStep(const SafetyStep& step) {
  if (SafetyVerdict v = CheckEstimate(); !v.ok()) return v;
  if (!step.turn && step.amount > 0.0) return CheckHazard();
  return SafetyVerdict::Continue();
}

SafetyVerdict SafetyMonitor::CheckDrive(const SafetyStep& step, const DriveResult& reported) const {
  if (reported.stopped || reported.collided || !reported.fault.empty() || !(step.duration_s > 0.0)) {
    return SafetyVerdict::Continue();  // the behavior's own business: stop, collision, fault
  }
  const double fraction = reported.duration_s / step.duration_s;
  if (fraction < options_.min_progress_fraction()) {
    return SafetyVerdict::Recover(Fmt("the drive stalled: its motors ran %.1f of %.1f s (a wheel held?)",
                                      reported.duration_s, step.duration_s));
  }
  return SafetyVerdict::Continue();
}

SafetyVerdict SafetyMonitor::CheckLook(const SafetyStep* step, const StatusOr<PerceptionService::LookResult>& look) {
  if (!look.ok()) {
    have_map_ = false;
    return SafetyVerdict::Stop(proto::REASON_CAMERA_FAULT, "safe stop: no image: " + look.status().message());
  }
  const double noise = EstimateImageNoiseSigma(look->left);
  if (noise > options_.max_image_noise_sigma()) {
    have_map_ = false;
    return SafetyVerdict::Stop(proto::REASON_CAMERA_FAULT,
                               Fmt("safe stop: the left camera's image noise is %.1f grey levels (limit %.1f): the "
                                   "cameras are failing",
                                   noise, options_.max_image_noise_sigma()));
  }
  const auto& xyz = look->data.points_xyz_m();
  map_rover_m_.clear();
  for (int i = 0; i + 2 < xyz.size(); i += 3) {
    const Eigen::Vector3f p(xyz[i], xyz[i + 1], xyz[i + 2]);
    if (p.allFinite()) map_rover_m_.push_back(p);
  }
  have_map_ = true;
  if (SafetyVerdict v = CheckEstimate(); !v.ok()) return v;

  const RegistrationReport& r = look->registration;
  if (!r.registered) return SafetyVerdict::Continue();
  if (!r.accepted && dead_reckon_when_featureless_ && (r.underdetermined || r.iterations == 0) &&
      !r.correction_too_large) {
    if (!warned_featureless_ && context_->publisher) {
      context_->publisher->PublishEvent(proto::SEVERITY_WARNING_LO, "safety",
                                        "too little terrain to register (" + r.summary +
                                            "); carrying on by dead reckoning");
    }
    warned_featureless_ = true;
    return SafetyVerdict::Continue();
  }
  if (!r.accepted) {
    ++refused_running_;
    if (step && r.correction_too_large) {
      return SafetyVerdict::Recover("the terrain maps place the rover far from where the odometry says: " + r.summary);
    }
    // After a recovery a step counts only when the maps confirm it: the rover was stuck here.
    if (step && recoveries_ > 0 && !confirmed_since_recovery_) {
      return SafetyVerdict::Recover("after a recovery the terrain maps could not confirm the step (" + r.summary + ")");
    }
    if (refused_running_ >= static_cast<int>(options_.max_refused_registrations())) {
      const std::string said = std::to_string(refused_running_) +
                               " registrations refused running; the rover no longer knows where it is (last: " +
                               r.summary + ")";
      if (autonomous_) return SafetyVerdict::Stop(proto::REASON_REGISTRATION_LOST, "safe stop: " + said);
      if (!warned_refusals_ && context_->publisher) {
        context_->publisher->PublishEvent(proto::SEVERITY_WARNING_LO, "safety",
                                          said + "; the manual motion carries on by dead reckoning");
      }
      warned_refusals_ = true;
    }
    return SafetyVerdict::Continue();
  }
  refused_running_ = 0;
  if (!step) return SafetyVerdict::Continue();
  confirmed_since_recovery_ = true;  // unless the checks below find the step short
  const Eigen::Vector3d& measured = r.measured_motion;
  const Eigen::Vector3d& odometry = r.odometry_motion;
  if (!step->turn) {
    if (std::abs(odometry.x()) >= kMinComparableM) {
      const double fraction = measured.x() / odometry.x();
      if (fraction < options_.min_progress_fraction()) {
        return SafetyVerdict::Recover(Fmt("the wheels slip: the terrain maps show %.3f m of the %.3f m the odometry "
                                          "reports",
                                          measured.x(), odometry.x()));
      }
    }
    const double turned_deg = RadToDeg(std::abs(measured.z() - odometry.z()));
    if (turned_deg > options_.max_heading_error_deg()) {
      return SafetyVerdict::Recover(Fmt("a wheel is held: the rover turned %.1f deg on a straight step (limit %.1f)",
                                        turned_deg, options_.max_heading_error_deg()));
    }
  } else if (std::abs(odometry.z()) >= kMinComparableRad) {
    const double fraction = measured.z() / odometry.z();
    if (fraction < options_.min_progress_fraction()) {
      return SafetyVerdict::Recover(Fmt("the turn slips: the terrain maps show %.1f deg of the %.1f deg the odometry "
                                        "reports",
                                        RadToDeg(measured.z()), RadToDeg(odometry.z())));
    }
  }
  return SafetyVerdict::Continue();
}

SafetyVerdict SafetyMonitor::AfterStep(const SafetyStep& step, const DriveResult& reported) {
  if (SafetyVerdict v = CheckDrive(step, reported); !v.ok()) return v;
  if (!looks_) return CheckEstimate();
  return CheckLook(&step, context_->perception->Look(*context_->hardware, *context_->state, context_->publisher));
}

SafetyVerdict SafetyMonitor::Look() {
  if (!looks_) return CheckEstimate();
  return CheckLook(nullptr, context_->perception->Look(*context_->hardware, *context_->state, context_->publisher));
}

SafetyVerdict SafetyMonitor::Recover(bool turn, const std::string& why, double* heading_change_rad) {
  if (heading_change_rad) *heading_change_rad = 0.0;
  if (recoveries_ >= static_cast<int>(options_.max_recoveries())) {
    return SafetyVerdict::Stop(proto::REASON_STUCK, "gave up after " + std::to_string(recoveries_) +
                                                        " recoveries: " + why);
  }
  ++recoveries_;
  confirmed_since_recovery_ = false;
  DriveInterface* drive = context_->hardware->drive;
  auto run = [&](const DriveResult& r) -> SafetyVerdict {
    context_->state->ApplyOdometry(r);
    if (!r.fault.empty()) return SafetyVerdict::Stop(proto::REASON_HARDWARE_FAULT, "drive fault while recovering: " + r.fault);
    if (r.collided) return SafetyVerdict::Stop(proto::REASON_COLLISION, "collision while recovering from: " + why);
    if (r.stopped || context_->cancelled()) return SafetyVerdict::Stop(proto::REASON_STOPPED, "stopped while recovering");
    return SafetyVerdict::Continue();
  };
  // Backing off retraces ground the rover has just crossed, so it needs no hazard check.
  if (options_.back_off_m() > 0.0) {
    if (SafetyVerdict v = run(drive->Backward(options_.back_off_m() / drive->NominalSpeedMPerS())); !v.ok()) return v;
  }
  double turned = 0.0;
  if (!turn) {
    // Headings +1, -1, +2, -2 ... retry_turn_deg from the original, one turn from the last.
    auto offset = [&](int k) { return k == 0 ? 0.0 : ((k % 2) ? 1.0 : -1.0) * ((k + 1) / 2) * options_.retry_turn_deg(); };
    turned = DegToRad(offset(recoveries_) - offset(recoveries_ - 1));
    const DriveResult r = drive->TurnInPlace(std::abs(turned) / drive->NominalTurnRateRadPerS(),
                                             turned > 0 ? TurnDirection::kLeft : TurnDirection::kRight);
    if (SafetyVerdict v = run(r); !v.ok()) return v;
  }
  if (heading_change_rad) *heading_change_rad = turned;
  if (context_->publisher) {
    context_->publisher->PublishEvent(proto::SEVERITY_WARNING_LO, "safety",
                                      why + Fmt("; backed off %.2f m", options_.back_off_m()) +
                                          (turn ? "" : Fmt(" and turned %.0f deg to try another heading", RadToDeg(turned))) +
                                          " (recovery " + std::to_string(recoveries_) + " of " +
                                          std::to_string(options_.max_recoveries()) + ")");
  }
  // The next step's checks need a fresh map from here.
  if (looks_) {
    if (SafetyVerdict v = Look(); !v.ok()) return v;
  }
  return SafetyVerdict::Continue();
}

SafetyVerdict CheckArmEncoders(const ArmController& arm) {
  if (!arm.homed() || !arm.devices().home) return SafetyVerdict::Continue();
  const MicroArmJoints q = arm.JointsRad();
  const MicroArmJoints home = arm.StowJoints();
  const std::array<bool, kArmJoints> sensors = arm.devices().home->ReadHomeSensors();
  for (int j = 0; j < kArmJoints; ++j) {
    const double off_deg = RadToDeg(std::abs(q[j] - home[j]));
    if (off_deg < 0.5 && !sensors[j]) {
      return SafetyVerdict::Stop(proto::REASON_ARM_FAULT,
                                 "arm fault: joint " + std::to_string(j + 1) +
                                     "'s encoder says it is home but its home sensor does not see it; the arm stays put");
    }
    if (sensors[j] && off_deg > 3.0) {
      return SafetyVerdict::Stop(proto::REASON_ARM_FAULT,
                                 Fmt("arm fault: joint %.0f's home sensor sees it home but its encoder reads %.1f deg away; "
                                     "the arm stays put",
                                     j + 1, off_deg));
    }
  }
  return SafetyVerdict::Continue();
}

}  // namespace rover
