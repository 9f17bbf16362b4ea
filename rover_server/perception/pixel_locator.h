#pragma once

#include <Eigen/Core>
#include <opencv2/core/mat.hpp>

#include "common/status/status.h"
#include "rover_server/perception/calibrated_geometry.h"

namespace rover {

// A point an operator designates by clicking it in the left image (thesis 2.4: scientists pick
// samples in the stereo images), found again in the right image and triangulated.
struct PixelFix {
  Eigen::Vector2d left_px = Eigen::Vector2d::Zero();
  Eigen::Vector2d right_px = Eigen::Vector2d::Zero();  // subpixel
  double score = 0.0;                                   // ZNCC of the match
  int window_px = 0;                                    // the window that matched
  Eigen::Vector3f p_left_m = Eigen::Vector3f::Zero();   // left camera frame
  float range_sigma_m = 0.0f;
};

// Correlates the clicked pixel along its epipolar band (zero-mean NCC, thesis 3.1.4), a 7-pixel
// window first (a pebble is a few pixels across and the ground behind it shifts between the
// cameras), 9 and 11 when it does not hold, and keeps a match only if searching back from the
// right image finds the clicked pixel again (the left-right check, which catches a window locked
// on the ground beside the rock). The threshold is below the mapper's 0.80: a designated point is
// one match the operator vouches for. Errors say why: outside the image, no texture to match, the
// best score, the failed check, rays that do not meet.
StatusOr<PixelFix> LocateClickedPixel(const cv::Mat& left, const cv::Mat& right, const CalibratedGeometry& geometry,
                                      int u, int v, double min_score = 0.6);

}  // namespace rover
