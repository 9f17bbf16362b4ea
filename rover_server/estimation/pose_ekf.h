#pragma once

#include <Eigen/Core>

#include "common/geometry/pose2.h"
#include "proto/estimation.pb.h"

namespace rover {

// The thesis's extended Kalman filter over the planar pose x = (X, Y, phi) (3.3.2-3.3.4).
//
// Prediction integrates the commanded motion: driving straight (eq. 3.10 with u = 0) moves along
// the heading, turning in place (3.14) changes phi only; the covariance follows eq. 3.15 in its
// discrete form P <- F P F^T + Q, with Q from the motion's size (EkfOptions, body frame, rotated
// into the world). The vision update takes the registration's motion since the previous update:
//   VISION_THESIS: z = x(previous update) + motion (eq. 3.16), H = I, R = G^2 Q where Q is what the
//     motions since the previous update added (3.3.4's gains), K = P H^T (H P H^T + R)^-1 (3.18);
//   VISION_RELATIVE_COVARIANCE: the odometric and the registered increments fused by their own
//     covariances (the registration's), and the fused increment composed onto the previous update.
// Both gate the innovation with chi-square and update the covariance in Joseph form, which keeps it
// symmetric and positive definite.
class PoseEkf {
 public:
  PoseEkf(const proto::EkfOptions& options, const Pose2& start);

  // Dead-reckoned motions, as the drive reports them (odometry).
  void PredictForward(double distance_m);
  void PredictTurn(double angle_rad);

  struct UpdateOutcome {
    bool accepted = false;
    double chi2 = 0.0;            // normalized innovation squared
    Eigen::Vector3d innovation = Eigen::Vector3d::Zero();  // z - h(x), phi wrapped
  };
  // `motion` = (dx, dy, dphi) of the rover since the previous update, in the rover frame of the
  // previous update (what registering this map onto the previous one gives). `motion_covariance`
  // is used by VISION_RELATIVE_COVARIANCE only.
  UpdateOutcome UpdateVision(const Eigen::Vector3d& motion, const Eigen::Matrix3d& motion_covariance);
  // Starts the next increment here without a measurement (a refused registration): the motion
  // since this point is what the next update measures.
  void Rebase();

  Pose2 pose() const { return {x_(0), x_(1), x_(2)}; }
  const Eigen::Matrix3d& covariance() const { return P_; }
  // The estimate at the previous update, and the increment predicted since, in that pose's frame.
  Pose2 anchor() const { return anchor_; }
  Eigen::Vector3d PredictedIncrement() const;
  const proto::EkfOptions& options() const { return options_; }

 private:
  void AddProcessNoise(const Eigen::Matrix3d& q_body);

  proto::EkfOptions options_;
  Eigen::Vector3d x_;
  Eigen::Matrix3d P_;
  Pose2 anchor_;                     // x at the previous update (or rebase)
  Eigen::Matrix3d anchor_P_;         // P there
  Eigen::Matrix3d q_since_anchor_;   // process noise added since, world frame (thesis R = G^2 Q)
  Eigen::Matrix3d increment_cov_;    // covariance of the odometric increment since, anchor frame
};

// Normalised for the filter: a symmetric copy, for callers that build covariances by hand.
Eigen::Matrix3d Symmetrized(const Eigen::Matrix3d& m);

}  // namespace rover
