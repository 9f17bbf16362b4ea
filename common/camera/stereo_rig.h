#pragma once

#include <functional>
#include <string>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "common/camera/camera_model.h"
#include "common/status/status.h"

namespace cv {
class FileStorage;
class Mat;
}

namespace rover {

// The navigation camera pair (thesis 2.2.1) in OpenCV's stereoCalibrate convention: a point in the
// left camera frame maps to the right camera frame as x_right = R_right_left * x_left + T_right_left_m.
// The mount places the left camera on the rover body; the autonomy turns image measurements into
// rover-frame points through it.
struct StereoRig {
  CameraModel left;
  CameraModel right;
  Eigen::Matrix3d R_right_left = Eigen::Matrix3d::Identity();
  Eigen::Vector3d T_right_left_m = Eigen::Vector3d::Zero();
  Eigen::Isometry3d T_rover_leftcam = Eigen::Isometry3d::Identity();

  Eigen::Isometry3d T_rightcam_leftcam() const;
  Eigen::Isometry3d T_rover_rightcam() const { return T_rover_leftcam * T_rightcam_leftcam().inverse(); }
  double baseline_m() const { return T_right_left_m.norm(); }

  // E = [T]x R, so that for normalized undistorted rays x_right^T E x_left = 0.
  Eigen::Matrix3d Essential() const;
  // F = M2^-T E M1^-1, so that for undistorted pixels m_right^T F m_left = 0 (thesis 3.1.4). Lens
  // distortion must be removed first: F holds for the pinhole part only.
  Eigen::Matrix3d Fundamental() const;

  // Both cameras resampled by `scale` (0.5 for 512x486 -> 256x243); the geometry is unchanged.
  StereoRig Scaled(double scale) const;
};

// A camera's matrix (3x3) and distortion row (k1 k2 p1 p2 k3, or k1 k2 p1 p2 k3 k4 k5 k6 for the
// rational model) as OpenCV's calib3d functions and YAML files take them (CV_64F).
cv::Mat OpenCvCameraMatrix(const CameraModel& camera);
cv::Mat OpenCvDistortion(const CameraModel& camera);

// OpenCV YAML (cv::FileStorage) with the keys the field already reads: image_width, image_height,
// M1 D1 M2 D2 R T E F (D as k1 k2 p1 p2 k3, or
// k1 k2 p1 p2 k3 k4 k5 k6 for the rational model), plus T_rover_leftcam (4x4) for the mount. E and F are
// computed from R, T and the camera matrices on writing and ignored on reading.
// `extra`, when given, writes more keys after these (a calibration's rms, rectification...).
Status WriteStereoRigYaml(const StereoRig& rig, const std::string& path,
                          const std::function<void(cv::FileStorage&)>& extra = nullptr);
// Reads what WriteStereoRigYaml writes, or a stereoCalibrate result with the same keys. Every key
// except E, F and T_rover_leftcam (identity when absent) is required; errors name the file and key.
StatusOr<StereoRig> ReadStereoRigYaml(const std::string& path);

}  // namespace rover
