#include "rover_server/perception/feature_tracker.h"

#include <cmath>

#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>

#include "rover_server/perception/pixel_locator.h"

namespace rover {
namespace {

bool LocateInRight(const cv::Mat& left, const cv::Mat& right, const CalibratedGeometry& geometry, cv::Point2f px,
                   const proto::FeatureTrackOptions& options, Eigen::Vector3f* p_left_m) {
  const int u = static_cast<int>(std::lround(px.x)), v = static_cast<int>(std::lround(px.y));
  if (u < 0 || v < 0 || u >= left.cols || v >= left.rows) return false;
  StatusOr<PixelFix> fix = LocateClickedPixel(left, right, geometry, u, v, options.min_match_score());
  if (!fix.ok() || !fix->p_left_m.allFinite()) return false;
  if (options.max_range_m() > 0 && fix->p_left_m.norm() > options.max_range_m()) return false;
  *p_left_m = fix->p_left_m;
  return true;
}

}  // namespace

void FeatureTracker::Reset() {
  previous_left_.release();
  previous_.clear();
}

std::vector<FeaturePair> FeatureTracker::Update(const cv::Mat& left, const cv::Mat& right,
                                                const CalibratedGeometry& geometry) {
  std::vector<FeaturePair> pairs;
  if (!previous_.empty() && !previous_left_.empty() && previous_left_.size() == left.size()) {
    std::vector<cv::Point2f> from, to;
    for (const Located& f : previous_) from.push_back(f.left_px);
    std::vector<unsigned char> status;
    std::vector<float> error;
    const int window = static_cast<int>(options_.track_window_px());
    cv::calcOpticalFlowPyrLK(previous_left_, left, from, to, status, error, cv::Size(window, window),
                             static_cast<int>(options_.pyramid_levels()));
    for (std::size_t i = 0; i < from.size(); ++i) {
      if (!status[i] || error[i] > options_.max_track_error()) continue;
      FeaturePair pair;
      pair.previous_left_m = previous_[i].p_left_m;
      if (!LocateInRight(left, right, geometry, to[i], options_, &pair.current_left_m)) continue;
      pairs.push_back(pair);
    }
  }
  // Fresh corners for the next pair, in the lower two thirds of the image (the ground near the
  // rover; the far field triangulates poorly).
  std::vector<cv::Point2f> corners;
  cv::Mat mask = cv::Mat::zeros(left.size(), CV_8U);
  mask(cv::Rect(0, left.rows / 3, left.cols, left.rows - left.rows / 3)).setTo(255);
  cv::goodFeaturesToTrack(left, corners, static_cast<int>(options_.max_features()), options_.quality_level(),
                          options_.min_distance_px(), mask);
  previous_.clear();
  for (const cv::Point2f& c : corners) {
    Located f{c, Eigen::Vector3f::Zero()};
    if (LocateInRight(left, right, geometry, c, options_, &f.p_left_m)) previous_.push_back(f);
  }
  previous_left_ = left.clone();
  return pairs;
}

}  // namespace rover
