#pragma once

#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "common/status/status.h"

namespace rover {

struct HandEyeFit {
  Eigen::Isometry3d T_cam_arm0 = Eigen::Isometry3d::Identity();
  double rms_residual_m = 0.0;
  double max_residual_m = 0.0;
  int points = 0;
};

// The rigid transform taking arm-frame points (the arm's own forward kinematics of a fiducial on
// the end effector, after homing) onto the same points as the stereo cameras triangulate them:
// p_cam = T_cam_arm0 p_arm0, least squares (Umeyama / Kabsch, no scale). Needs at least 4 points
// not all on one line; reports the residuals so a bad calibration is visible.
StatusOr<HandEyeFit> FitHandEye(const std::vector<Eigen::Vector3d>& p_arm0_m,
                                const std::vector<Eigen::Vector3d>& p_cam_m);

}  // namespace rover
