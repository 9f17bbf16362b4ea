#pragma once

#include <opencv2/core/mat.hpp>

#include "common/status/status.h"

namespace rover {

// One synchronized grayscale pair from the navigation cameras (thesis 2.2.1).
struct StereoFrame {
  cv::Mat left;   // CV_8UC1
  cv::Mat right;  // CV_8UC1, same size as left
  double stamp_s = 0.0;
};

class StereoCameraInterface {
 public:
  virtual ~StereoCameraInterface() = default;
  // Grabs a pair. Fails (with the reason) on a camera dropout rather than returning stale images.
  virtual StatusOr<StereoFrame> Capture() = 0;
};

}  // namespace rover
