#include "rover_server/lab/opencv_peer_map.h"

#include <chrono>
#include <cmath>

#include <opencv2/core/eigen.hpp>
#include <opencv2/imgproc.hpp>

namespace rover {

StatusOr<PeerStereo> ParsePeerStereo(const std::string& name) {
  if (name == "bm") return PeerStereo::kBlockMatching;
  if (name == "sgbm") return PeerStereo::kSemiGlobal;
  return Status::Error("unknown peer '" + name + "' (expected bm or sgbm)");
}

std::string PeerStereoName(PeerStereo method) {
  return method == PeerStereo::kBlockMatching ? "StereoBM" : "StereoSGBM";
}

StatusOr<OpenCvPeerMapper> OpenCvPeerMapper::Create(const StereoRig& rig, PeerStereo method) {
  OpenCvPeerMapper peer;
  peer.rig_ = rig;
  const cv::Size size(rig.left.width(), rig.left.height());
  if (size.width < 32 || size.height < 32) return Status::Error("the calibration's images are too small to rectify");
  cv::Mat R, T, R1, R2, P1, P2;
  cv::eigen2cv(rig.R_right_left, R);
  cv::eigen2cv(rig.T_right_left_m, T);
  const cv::Mat k1 = OpenCvCameraMatrix(rig.left), d1 = OpenCvDistortion(rig.left);
  const cv::Mat k2 = OpenCvCameraMatrix(rig.right), d2 = OpenCvDistortion(rig.right);
  cv::stereoRectify(k1, d1, k2, d2, size, R, T, R1, R2, P1, P2, peer.Q_, cv::CALIB_ZERO_DISPARITY, 0.0, size);
  cv::initUndistortRectifyMap(k1, d1, R1, P1, size, CV_32FC1, peer.left_x_, peer.left_y_);
  cv::initUndistortRectifyMap(k2, d2, R2, P2, size, CV_32FC1, peer.right_x_, peer.right_y_);
  cv::cv2eigen(R1, peer.R1_);
  // stereo_bench's settings for the Middlebury peers, with the disparities the rover's pair needs:
  // a quarter of the width, a multiple of 16 (0.2 m is 63 px at 256x243, 126 px at 512x486).
  const int disparities = 16 * ((size.width / 4 + 15) / 16);
  if (method == PeerStereo::kBlockMatching) {
    peer.matcher_ = cv::StereoBM::create(disparities, 7);
  } else {
    peer.matcher_ = cv::StereoSGBM::create(0, disparities, 5, 8 * 25, 32 * 25);
  }
  return peer;
}

Status OpenCvPeerMapper::Compute(const cv::Mat& left, const cv::Mat& right, TerrainMap* map) const {
  const auto t0 = std::chrono::steady_clock::now();
  if (left.type() != CV_8UC1 || right.type() != CV_8UC1 || left.size() != right.size() ||
      left.cols != rig_.left.width() || left.rows != rig_.left.height()) {
    return Status::Error("the peer needs two 8-bit grey images at the calibration's size");
  }
  cv::Mat left_rect, right_rect, disparity, xyz;
  cv::remap(left, left_rect, left_x_, left_y_, cv::INTER_LINEAR);
  cv::remap(right, right_rect, right_x_, right_y_, cv::INTER_LINEAR);
  matcher_->compute(left_rect, right_rect, disparity);  // CV_16S, 16 x disparity, negative invalid
  cv::Mat disparity_px;
  disparity.convertTo(disparity_px, CV_32F, 1.0 / 16.0);
  cv::reprojectImageTo3D(disparity_px, xyz, Q_, false, CV_32F);
  map->width = left.cols;
  map->height = left.rows;
  map->points.clear();
  map->levels.clear();
  map->interesting_uv.clear();
  const Eigen::Isometry3d T_right_left = rig_.T_rightcam_leftcam();
  for (int y = 0; y < disparity.rows; ++y) {
    for (int x = 0; x < disparity.cols; ++x) {
      if (disparity.at<short>(y, x) <= 0) continue;
      const cv::Vec3f r = xyz.at<cv::Vec3f>(y, x);
      if (!std::isfinite(r[2])) continue;
      const Eigen::Vector3d p_left = R1_.transpose() * Eigen::Vector3d(r[0], r[1], r[2]);
      const Eigen::Vector3d p_right = T_right_left * p_left;
      if (p_left.z() <= 0.0 || p_right.z() <= 0.0) continue;
      const Eigen::Vector2d l = rig_.left.Project(p_left), m = rig_.right.Project(p_right);
      if (!rig_.left.InImage(l)) continue;
      TerrainPoint& p = map->points.emplace_back();
      p.u = static_cast<float>(l.x());
      p.v = static_cast<float>(l.y());
      p.u_right = static_cast<float>(m.x());
      p.v_right = static_cast<float>(m.y());
      p.p_left_m = p_left.cast<float>();
      p.has_xyz = true;
      p.step_px = 1;
    }
  }
  map->times = TerrainStageTimes{};
  map->times.total_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  return Status::Ok();
}

}  // namespace rover
