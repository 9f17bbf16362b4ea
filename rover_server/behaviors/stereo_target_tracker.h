#pragma once

#include <Eigen/Core>
#include <opencv2/core/mat.hpp>

#include "rover_server/behaviors/perception_service.h"
#include "rover_server/hardware/stereo_camera.h"
#include "rover_server/manipulation/routines.h"

namespace rover {

// The instrument deployment's visual fixes on the rover (what the arm evaluation's operator does
// by eye, done through the stereo cameras): a fresh pair; the predicted point projected into the
// left image through the calibrated rig; the sample found there again by the patch it showed at
// the previous fix (zero-mean NCC, TM_CCOEFF_NORMED, within search_px), or at the prediction for
// the first fix; that pixel correlated along its epipolar band and triangulated
// (LocateClickedPixel, the console's designation). Errors say why; the routine then carries on
// from its prediction. One deployment at a time, on the command thread.
class StereoTargetTracker : public TargetTracker {
 public:
  // `camera` and `perception` must outlive the tracker.
  StereoTargetTracker(StereoCameraInterface* camera, const PerceptionService* perception, int search_px = 24,
                      int patch_px = 21, double min_score = 0.6);

  StatusOr<Eigen::Vector3d> Relocate(const Eigen::Vector3d& predicted_rover_m) override;
  // Forgets the previous fix's patch (a new deployment begins).
  void Reset() { patch_.release(); }

 private:
  StereoCameraInterface* camera_;
  const PerceptionService* perception_;
  int search_px_, patch_px_;
  double min_score_;
  cv::Mat patch_;  // the sample as the left camera saw it at the last fix
};

}  // namespace rover
