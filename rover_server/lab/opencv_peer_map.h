#pragma once

#include <string>

#include <opencv2/core/mat.hpp>
#include <opencv2/calib3d.hpp>

#include "common/camera/stereo_rig.h"
#include "common/status/status.h"
#include "rover_server/perception/terrain_map.h"

namespace rover {

// OpenCV's dense matchers as peers of the terrain mapper on the rover's own (unrectified,
// wide-angle) pairs: both images rectified through the believed calibration, matched by
// cv::StereoBM or cv::StereoSGBM with stereo_bench's settings, and every valid disparity turned
// into a TerrainPoint at its original left pixel, so the simulator's grading applies unchanged.
enum class PeerStereo { kBlockMatching, kSemiGlobal };

// "bm" or "sgbm"; an error names the accepted values.
StatusOr<PeerStereo> ParsePeerStereo(const std::string& name);
// "StereoBM" or "StereoSGBM", for reports.
std::string PeerStereoName(PeerStereo method);

class OpenCvPeerMapper {
 public:
  // Rectifies for `rig` (alpha 0: the rectified images hold valid pixels only, the lens's
  // periphery cropped), at the calibration's image size.
  static StatusOr<OpenCvPeerMapper> Create(const StereoRig& rig, PeerStereo method);

  // `left` and `right` CV_8UC1 at the calibration's size. Rebuilds `map` with one point a valid
  // rectified pixel (no levels; times.total_ms the whole call).
  Status Compute(const cv::Mat& left, const cv::Mat& right, TerrainMap* map) const;

 private:
  OpenCvPeerMapper() = default;

  StereoRig rig_;
  cv::Mat left_x_, left_y_, right_x_, right_y_;  // cv::remap tables, rectified -> original
  cv::Mat Q_;                                     // disparity -> rectified left-frame point
  Eigen::Matrix3d R1_;                            // left camera frame -> rectified left frame
  cv::Ptr<cv::StereoMatcher> matcher_;
};

}  // namespace rover
