#pragma once

#include <vector>

#include <Eigen/Core>
#include <opencv2/core/mat.hpp>

#include "proto/perception.pb.h"
#include "rover_server/perception/calibrated_geometry.h"

namespace rover {

// A feature seen in two successive stereo pairs: its triangulated point in each left camera frame.
struct FeaturePair {
  Eigen::Vector3f previous_left_m = Eigen::Vector3f::Zero();
  Eigen::Vector3f current_left_m = Eigen::Vector3f::Zero();
};

// Tracks soil and rock texture from one stereo pair to the next for the state estimator: corners
// of the left image, followed into the next left image by pyramidal Lucas-Kanade and located in
// both right images, so each feature gives a 3-D point in both camera frames. One instance per
// camera, fed every pair in order.
class FeatureTracker {
 public:
  explicit FeatureTracker(const proto::FeatureTrackOptions& options) : options_(options) {}

  // The pairs of the features the previous call located that are found and located again here;
  // empty on the first call. Then detects and locates this pair's features for the next call.
  std::vector<FeaturePair> Update(const cv::Mat& left, const cv::Mat& right, const CalibratedGeometry& geometry);

  // Forgets the previous frame (a gap in the pairs: the next call starts afresh).
  void Reset();

 private:
  struct Located {
    cv::Point2f left_px;
    Eigen::Vector3f p_left_m;
  };
  proto::FeatureTrackOptions options_;
  cv::Mat previous_left_;
  std::vector<Located> previous_;
};

}  // namespace rover
