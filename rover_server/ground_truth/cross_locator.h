#pragma once

#include <optional>

#include <Eigen/Core>
#include <opencv2/core/mat.hpp>

#include "common/geometry/pose2.h"
#include "common/status/status.h"
#include "proto/calibration.pb.h"

namespace rover {

// The LSR's top as the template is made of it: body 0.60 x 0.30 m, cross bars 0.24 x 0.04 m at
// 0.30 m above the floor (thesis 4.3; rover_server/sim/rover_body.h draws the same), search
// 0.5 m and 45 deg around the seed, found when the correlation reaches 0.5.
proto::CrossLocatorOptions DefaultCrossLocatorOptions();
Status ValidateCrossLocatorOptions(const proto::CrossLocatorOptions& options);

struct RoverFix {
  Pose2 pose;                       // the cross centre's yard x, y and the body's heading
  double score = 0.0;               // normalized correlation of the template, in [-1, 1]
  Eigen::Vector2d cross_pixel;      // where the cross centre is in the image
};

// Ground truth from the sky image (thesis 4.3's white cross, found automatically as the thesis
// proposes): normalized correlation (eq. 3.2) of a template of the rover's top, laid in the yard
// at a candidate pose and seen through the calibration at the cross's height, searched around
// the seed (the state estimate), then refined to a millimetre and a tenth of a degree. The body
// is symmetric under a half turn; the seed picks the heading nearer to it. Fails when the best
// score is below options.min_score (the rover is not near the seed, or hidden).
StatusOr<RoverFix> LocateRover(const cv::Mat& gray, const proto::SkyCameraCalibration& calibration,
                               const Pose2& seed, const proto::CrossLocatorOptions& options);

// The sky image in colour with poses drawn as the console draws them (a cross along the body
// axes, 0.3 m nose with a ring, 0.15 m arms): the estimate blue, the ground truth white, placed
// at the cross's height so the truth sits on the cross the camera sees.
cv::Mat DrawSkyOverlay(const cv::Mat& gray, const proto::SkyCameraCalibration& calibration,
                       const std::optional<Pose2>& estimate, const std::optional<Pose2>& truth,
                       double height_m);

}  // namespace rover
