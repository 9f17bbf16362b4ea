#pragma once

#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "common/geometry/pose2.h"
#include "proto/estimation.pb.h"
#include "rover_server/estimation/pose_estimator.h"
#include "rover_server/hardware/drive.h"

namespace rover {

// What the last terrain map's registration came to, for telemetry and events.
struct RegistrationReport {
  bool registered = false;  // there was a map to register against
  bool fused = false;       // accepted and passed the filter's gate
  int pairs = 0, iterations = 0;
  double residual_m = 0.0, time_ms = 0.0;
  std::string summary;      // a sentence: what was found, or why it was refused
  // For the safety monitor: the registration's own verdict before the filter's gate, the motion
  // it measured and the odometry's since the previous map, (dx, dy, dyaw) in the previous frame.
  bool accepted = false;
  bool correction_too_large = false;  // refused as too far from the odometry
  bool underdetermined = false;       // refused as the maps do not constrain the motion
  Eigen::Vector3d measured_motion = Eigen::Vector3d::Zero();
  Eigen::Vector3d odometry_motion = Eigen::Vector3d::Zero();
};

struct RoverStateSnapshot {
  Pose2 T_world_rover;     // the rover's best estimate of its pose (the EKF's, or dead reckoning)
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();  // of (x, y, yaw); zero without a filter
  Pose2 dead_reckoned;     // odometry alone, for comparison
  double odometer_m = 0.0; // |distance| driven, as the drive reports it
  RegistrationReport registration;
  int registrations_accepted = 0, registrations_refused = 0;
  // Non-empty when the estimator produced a pose or covariance that is not a number: the store
  // kept the last finite one and says why (the safety monitor stops on it).
  std::string estimate_fault;
};

// The rover's belief about itself, shared between the behaviors that move the rover and look,
// and the server that publishes it. With estimation options it runs the thesis's estimator
// (odometry between looks, each terrain map registered and fused in the EKF); without, dead
// reckoning alone.
class RoverStateStore {
 public:
  explicit RoverStateStore(Pose2 start = {});
  // `options` must have passed ValidateEstimationOptions().
  RoverStateStore(Pose2 start, const proto::EstimationOptions& options);

  RoverStateSnapshot Snapshot() const;
  // Integrates what the drive believes it did into the estimate.
  void ApplyOdometry(const DriveResult& motion);
  // A terrain map in the rover frame, taken where the rover now is: registered against the
  // previous one and fused. Returns what the registration came to (nothing without a filter).
  // `tracked_*` are features seen in the previous and this map (PoseEstimator::ApplyTerrainMap).
  RegistrationReport ApplyTerrainMap(const std::vector<Eigen::Vector3f>& points_rover_m,
                                     const std::vector<float>& range_sigma_m,
                                     const std::vector<Eigen::Vector3f>& tracked_previous_m = {},
                                     const std::vector<Eigen::Vector3f>& tracked_current_m = {});

 private:
  void CopyEstimate();  // estimator -> state_, under mutex_

  mutable std::mutex mutex_;
  RoverStateSnapshot state_;
  std::unique_ptr<PoseEstimator> estimator_;
};

}  // namespace rover
