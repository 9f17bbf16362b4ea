#pragma once

#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "common/geometry/pose2.h"
#include "proto/estimation.pb.h"
#include "rover_server/estimation/icp_registration.h"
#include "rover_server/estimation/pose_ekf.h"

namespace rover {

// The rover's state estimator (thesis 3.3, fig. 3.31's "registration -> EKF"): dead reckoning from
// the drive's odometry between looks, each new terrain map registered against the previous one
// with the commanded motion as the initial guess, the registered motion fused into the EKF. A
// registration that is refused (too few points, a featureless plain, a residual or correction
// beyond the limits) or gated as an outlier is reported and not fused: the filter carries on by
// dead reckoning with its covariance growing. Not thread-safe; the caller serialises.
class PoseEstimator {
 public:
  // `options` must have passed ValidateEstimationOptions().
  PoseEstimator(const proto::EstimationOptions& options, const Pose2& start);

  // One motion as the drive reports it: a straight move (signed distance) or a turn in place.
  void ApplyOdometry(double distance_m, double rotation_rad);

  struct VisionStep {
    bool registered = false;  // there was a previous map to register against
    RegistrationResult registration;
    PoseEkf::UpdateOutcome update;
    bool fused = false;       // registration accepted and the innovation passed the gate
    Eigen::Vector3d motion = Eigen::Vector3d::Zero();  // registered (dx, dy, dyaw), previous frame
    Eigen::Vector3d predicted = Eigen::Vector3d::Zero();  // the odometry's (dx, dy, dyaw) since the previous map
    bool from_features = false;  // registered from tracked features, not the terrain maps
    std::string summary;      // one line for logs and events
  };
  // A terrain map in the rover frame (x forward, y left, z up), with each point's range sigma
  // (may be empty). Non-finite points are ignored.
  // `tracked_previous_m[i]` and `tracked_current_m[i]` (rover frames of the previous and this
  // map) are one feature seen in both; with source TRACKED_FEATURES they register the motion, the
  // terrain maps only when too few agree.
  VisionStep ApplyTerrainMap(const std::vector<Eigen::Vector3f>& points_rover_m,
                             const std::vector<float>& range_sigma_m = {},
                             const std::vector<Eigen::Vector3f>& tracked_previous_m = {},
                             const std::vector<Eigen::Vector3f>& tracked_current_m = {});

  Pose2 estimate() const { return ekf_.pose(); }
  const Eigen::Matrix3d& covariance() const { return ekf_.covariance(); }
  Pose2 dead_reckoned() const { return dead_reckoned_; }
  const VisionStep& last_vision() const { return last_; }
  int accepted() const { return accepted_; }
  int refused() const { return refused_; }  // registrations refused or gated
  const proto::EstimationOptions& options() const { return options_; }

 private:
  proto::EstimationOptions options_;
  PoseEkf ekf_;
  Pose2 dead_reckoned_;
  std::vector<Eigen::Vector3f> previous_points_;
  std::vector<float> previous_sigma_;
  bool has_previous_ = false;
  VisionStep last_;
  int accepted_ = 0, refused_ = 0;
};

// Thins a cloud to the first point in each cubic voxel of `voxel_m` (0 = unchanged), keeping the
// sigmas beside their points.
void VoxelThin(double voxel_m, std::vector<Eigen::Vector3f>* points, std::vector<float>* sigma_m);

}  // namespace rover
