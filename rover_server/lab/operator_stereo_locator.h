#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "common/camera/stereo_rig.h"
#include "common/status/status.h"

namespace rover {

struct StereoRender;

// Where a sample is, the way an operator at the console finds it: the operator clicks the pixel
// of the left image on the sample (here: where the sample's true centre projects, the operator's
// eye), the correlator finds it in the right image along the calibrated rig's epipolar curve
// (zero-mean NCC with subpixel, thesis 3.1.4), the calibrated rig triangulates it (3.1.5) and its
// mount puts it in the rover frame. The routine then carries it into the arm's frame through the
// hand-eye transform. Nothing but the click comes from the simulator's truth.
class OperatorStereoLocator {
 public:
  // `true_rig`: the cameras as they are (for the operator's eye only); `calibrated`: as the rover
  // believes them.
  OperatorStereoLocator(const StereoRig& true_rig, const StereoRig& calibrated);

  struct Fix {
    Eigen::Vector3d p_rover_m = Eigen::Vector3d::Zero();
    Eigen::Vector2d left_px = Eigen::Vector2d::Zero(), right_px = Eigen::Vector2d::Zero();
    double score = 0.0;
  };
  // `render` holds the images and the true camera pose behind them; `target_world_m` is what the
  // operator looks at.
  StatusOr<Fix> Locate(const StereoRender& render, const Eigen::Vector3d& target_world_m) const;

  // Triangulates a matched pair with the calibrated rig, in the rover frame.
  StatusOr<Eigen::Vector3d> Triangulate(const Eigen::Vector2d& left_px, const Eigen::Vector2d& right_px) const;

 private:
  StereoRig true_rig_, calibrated_;
};

}  // namespace rover
