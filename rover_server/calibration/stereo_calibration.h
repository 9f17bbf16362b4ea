#pragma once

#include <functional>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core/mat.hpp>
#include <opencv2/core/types.hpp>

#include "common/camera/stereo_rig.h"
#include "common/status/status.h"
#include "proto/calibration.pb.h"
#include "rover_server/calibration/calibration_pattern.h"

namespace rover {

// Defaults: RADIAL3 (the rover's 120 deg lenses need k3), reject views above 3x the median view's
// error (never below 0.5 px), at least 5 pairs, detection on copies at most 1600 px.
proto::StereoCalibrationOptions DefaultStereoCalibrationOptions();
Status ValidateStereoCalibrationOptions(const proto::StereoCalibrationOptions& options);
// "radial3" | "radial2" | "rational" (the --model names).
StatusOr<proto::DistortionModel> ParseDistortionModel(const std::string& name);
std::string DistortionModelName(proto::DistortionModel model);

// One left/right image pair of the target.
struct StereoViewFiles {
  std::string left_path;
  std::string right_path;
};

// Expands both globs (sorted by name) and pairs the files in order. Fails when a glob matches
// nothing or the two match different numbers of files.
StatusOr<std::vector<StereoViewFiles>> PairImageFiles(const std::string& left_glob, const std::string& right_glob);

// What detection found in one pair: each side's points (in the pattern's order, the right side
// aligned to the left's), or nothing.
struct StereoViewDetection {
  StereoViewFiles files;
  std::optional<std::vector<cv::Point2f>> left;
  std::optional<std::vector<cv::Point2f>> right;
  std::string left_why, right_why;  // why a side found nothing
};

// Reads every pair (8-bit, colour converted to gray) and detects the pattern. Fails, naming the
// file, when an image cannot be read or its size differs from the first image's.
StatusOr<std::vector<StereoViewDetection>> DetectStereoViews(const std::vector<StereoViewFiles>& files,
                                                            const CalibrationPattern& pattern,
                                                            const proto::StereoCalibrationOptions& options,
                                                            cv::Size* image_size);

struct StereoViewReport {
  StereoViewFiles files;
  bool used = false;
  std::string rejected_because;   // empty when used
  double left_rms_px = -1.0;      // reprojection rms in the final calibration (-1: not in it)
  double right_rms_px = -1.0;
  double epipolar_rms_px = -1.0;  // of its corners, undistorted pixels
};

struct StereoCalibrationResult {
  StereoRig rig;                 // T_rover_leftcam identity: the mount is not calibrated here
  cv::Size image_size;
  proto::DistortionModel model = proto::RADIAL3;
  double rms_px = 0.0;           // stereoCalibrate's reprojection rms over both cameras
  double left_rms_px = 0.0;      // each camera's own calibration, on its usable views
  double right_rms_px = 0.0;
  // Matched corners' distance from the other corner's epipolar curve, in the images as taken
  // (through the lenses), both directions pooled: rms and largest.
  double epipolar_error_px = 0.0;
  double epipolar_max_px = 0.0;
  // The same in undistorted pinhole pixels (F of the calibration), as OpenCV's stereo sample
  // reports it; a wide lens's stretched periphery inflates it.
  double epipolar_error_undistorted_px = 0.0;
  // The largest distance of a matched right corner from the chord the correlator searches along
  // (CalibratedGeometry, distorted image): the epipolar band this calibration needs.
  double chord_band_px = 0.0;
  int views_used = 0;
  int views_rejected = 0;
  std::vector<StereoViewReport> views;
};

// The robust procedure (thesis 4.2): each camera calibrated on the views it found the pattern in,
// then the pair on the views both found, dropping the worst view while its error is far above the
// others' (options.reject_ratio) and re-calibrating. Fails when fewer than options.min_views pairs
// remain; the message says how many were found and why the rest were not.
StatusOr<StereoCalibrationResult> CalibrateStereo(const std::vector<StereoViewDetection>& views,
                                                  const CalibrationPattern& pattern, const cv::Size& image_size,
                                                  const proto::StereoCalibrationOptions& options);

// Writes the OpenCV YAML the field reads (image_width image_height M1 D1 M2 D2 R T E F, with
// T_rover_leftcam), plus the rectification stereoRectify gives (R1 R2 P1 P2 Q) and the quality
// figures (rms_px, epipolar_error_px, views_used, ...). Written to a temporary file beside `path`
// and renamed over it, so a failure leaves no half-written calibration.
Status WriteStereoCalibration(const StereoCalibrationResult& result, const std::string& path);

// Writes anything through `write` to a temporary file beside `path` (same extension, so OpenCV
// picks the same format) and renames it into place; removes the temporary file on failure.
Status WriteAtomically(const std::string& path, const std::function<Status(const std::string& tmp_path)>& write);

// The fundamental matrix from point matches alone (thesis 3.1.4 used one from matches in the
// scene), robust to wrong matches (MAGSAC++): F with m_right^T F m_left = 0 for the pixels given,
// which inliers agreed with it (within threshold_px of their epipolar lines), and their
// symmetric epipolar rms. Given raw pixels of a wide lens the "lines" are the best straight fit to
// curves; undistort first (with a calibration) for the pinhole F to compare with rig.Fundamental().
struct FundamentalFromMatches {
  Eigen::Matrix3d F = Eigen::Matrix3d::Zero();
  std::vector<bool> inlier;
  int inliers = 0;
  double rms_px = 0.0;
};
StatusOr<FundamentalFromMatches> EstimateFundamental(const std::vector<cv::Point2f>& left,
                                                     const std::vector<cv::Point2f>& right, double threshold_px = 1.0);
// Distance of m_right from m_left's epipolar line and back, averaged.
double SymmetricEpipolarDistancePx(const Eigen::Matrix3d& F, const cv::Point2f& left, const cv::Point2f& right);

// The JSON --json prints: {"rms_px", "epipolar_error_px", "views_used", "views_rejected", ...}.
std::string StereoCalibrationJson(const StereoCalibrationResult& result, const std::string& out_path);

}  // namespace rover
