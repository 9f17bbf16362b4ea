#include "rover_server/behaviors/rover_state.h"

#include <cmath>

namespace rover {

RoverStateStore::RoverStateStore(Pose2 start) {
  state_.T_world_rover = start;
  state_.dead_reckoned = start;
}

RoverStateStore::RoverStateStore(Pose2 start, const proto::EstimationOptions& options) : RoverStateStore(start) {
  if (options.enabled()) {
    estimator_ = std::make_unique<PoseEstimator>(options, start);
    CopyEstimate();
  }
}

RoverStateSnapshot RoverStateStore::Snapshot() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return state_;
}

void RoverStateStore::CopyEstimate() {
  // The boundary: a pose that is not a number never leaves the estimator.
  const Pose2 estimate = estimator_->estimate();
  const Eigen::Matrix3d& covariance = estimator_->covariance();
  if (estimate.IsFinite() && covariance.allFinite()) {
    state_.T_world_rover = estimate;
    state_.covariance = covariance;
  } else if (state_.estimate_fault.empty()) {
    state_.estimate_fault = "the estimator's pose or covariance is not a number; kept the last finite pose";
  }
  if (estimator_->dead_reckoned().IsFinite()) state_.dead_reckoned = estimator_->dead_reckoned();
  state_.registrations_accepted = estimator_->accepted();
  state_.registrations_refused = estimator_->refused();
}

void RoverStateStore::ApplyOdometry(const DriveResult& motion) {
  if (!std::isfinite(motion.distance_m) || !std::isfinite(motion.rotation_rad)) return;
  std::lock_guard<std::mutex> lock(mutex_);
  state_.odometer_m += std::abs(motion.distance_m);
  if (estimator_) {
    estimator_->ApplyOdometry(motion.distance_m, motion.rotation_rad);
    CopyEstimate();
    return;
  }
  // A bang-bang increment is either a straight line or a turn in place, so composing the two in
  // this order is exact for both.
  state_.T_world_rover = state_.T_world_rover.Compose({motion.distance_m, 0.0, motion.rotation_rad});
  state_.dead_reckoned = state_.T_world_rover;
}

RegistrationReport RoverStateStore::ApplyTerrainMap(const std::vector<Eigen::Vector3f>& points_rover_m,
                                                    const std::vector<float>& range_sigma_m,
                                                    const std::vector<Eigen::Vector3f>& tracked_previous_m,
                                                    const std::vector<Eigen::Vector3f>& tracked_current_m) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (!estimator_) return {};
  const PoseEstimator::VisionStep step =
      estimator_->ApplyTerrainMap(points_rover_m, range_sigma_m, tracked_previous_m, tracked_current_m);
  RegistrationReport report;
  report.registered = step.registered;
  report.fused = step.fused;
  report.pairs = step.registration.pairs;
  report.iterations = step.registration.iterations;
  report.residual_m = step.registration.residual_m;
  report.time_ms = step.registration.time_ms;
  report.summary = step.summary;
  report.accepted = step.registration.accepted;
  report.correction_too_large = step.registration.correction_too_large;
  report.underdetermined = step.registration.underdetermined;
  report.measured_motion = step.motion;
  report.odometry_motion = step.predicted;
  state_.registration = report;
  CopyEstimate();
  return report;
}

}  // namespace rover
