#include "rover_server/behaviors/stereo_target_tracker.h"

#include <cmath>

#include <opencv2/imgproc.hpp>

#include "rover_server/perception/pixel_locator.h"

namespace rover {

StereoTargetTracker::StereoTargetTracker(StereoCameraInterface* camera, const PerceptionService* perception,
                                         int search_px, int patch_px, double min_score)
    : camera_(camera), perception_(perception), search_px_(search_px), patch_px_(patch_px | 1), min_score_(min_score) {}

StatusOr<Eigen::Vector3d> StereoTargetTracker::Relocate(const Eigen::Vector3d& predicted_rover_m) {
  if (!camera_ || !perception_) return Status::Error("no stereo cameras to track the sample with");
  if (!predicted_rover_m.allFinite()) return Status::Error("the predicted sample position is not a number");
  StatusOr<StereoFrame> frame = camera_->Capture();
  if (!frame.ok()) return Status::Error("tracking: " + frame.status().message());
  const StereoRig& rig = perception_->rig();
  const Eigen::Vector3d p_left = rig.T_rover_leftcam.inverse() * predicted_rover_m;
  if (p_left.z() <= 0.05) return Status::Error("tracking: the sample is behind the cameras");
  const Eigen::Vector2d predicted_px = rig.left.Project(p_left);
  if (!predicted_px.allFinite() || !rig.left.InImage(predicted_px)) {
    return Status::Error("tracking: the sample is out of the left camera's view");
  }
  int u = static_cast<int>(std::lround(predicted_px.x())), v = static_cast<int>(std::lround(predicted_px.y()));
  const cv::Mat& left = frame->left;
  const int half = patch_px_ / 2;
  if (!patch_.empty()) {
    const cv::Rect image(0, 0, left.cols, left.rows);
    const cv::Rect search =
        cv::Rect(u - search_px_ - half, v - search_px_ - half, 2 * (search_px_ + half) + 1, 2 * (search_px_ + half) + 1) &
        image;
    if (search.width > patch_.cols && search.height > patch_.rows) {
      cv::Mat scores;
      cv::matchTemplate(left(search), patch_, scores, cv::TM_CCOEFF_NORMED);
      double best = 0.0;
      cv::Point at;
      cv::minMaxLoc(scores, nullptr, &best, nullptr, &at);
      if (best >= min_score_) {
        u = search.x + at.x + half;
        v = search.y + at.y + half;
      }
    }
  }
  StatusOr<PixelFix> fix = LocateClickedPixel(left, frame->right, perception_->geometry(), u, v);
  if (!fix.ok()) return Status::Error("tracking: " + fix.status().message());
  const cv::Rect around(u - half, v - half, patch_px_, patch_px_);
  if ((around & cv::Rect(0, 0, left.cols, left.rows)) == around) patch_ = left(around).clone();
  return Eigen::Vector3d(rig.T_rover_leftcam * fix->p_left_m.cast<double>());
}

}  // namespace rover
