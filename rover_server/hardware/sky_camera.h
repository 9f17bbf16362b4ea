#pragma once

#include <opencv2/core/mat.hpp>

#include "common/status/status.h"

namespace rover {

// The overhead camera over the yard (thesis 4.3): the operators' map and the ground truth that
// localization is graded against. Not part of the rover; the autonomy never steers by it.
class SkyCameraInterface {
 public:
  virtual ~SkyCameraInterface() = default;
  virtual StatusOr<cv::Mat> Capture() = 0;  // CV_8UC1 or CV_8UC3
};

}  // namespace rover
