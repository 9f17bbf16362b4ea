#pragma once

#include <Eigen/Core>

#include "common/status/status.h"

namespace rover {

// OpenCV's radial-tangential ("plumb bob") lens coefficients, in OpenCV's order (k1 k2 p1 p2 k3),
// acting on normalized undistorted coordinates (x/z, y/z). k4 k5 k6 are the denominator of
// OpenCV's rational model (CALIB_RATIONAL_MODEL, 8 coefficients); zero for the plain model.
struct DistortionCoefficients {
  double k1 = 0.0;
  double k2 = 0.0;
  double p1 = 0.0;
  double p2 = 0.0;
  double k3 = 0.0;
  double k4 = 0.0;
  double k5 = 0.0;
  double k6 = 0.0;
  bool rational() const { return k4 != 0.0 || k5 != 0.0 || k6 != 0.0; }
};

// A pinhole camera with OpenCV's distortion model: the same equations as cv::projectPoints, so a
// model recovered by cv::calibrateCamera / cv::stereoCalibrate is this model. Camera frame is
// OpenCV's: x right, y down, z forward. Pixel coordinates put integers at pixel centres, so the
// image spans [-0.5, width - 0.5] x [-0.5, height - 0.5].
class CameraModel {
 public:
  CameraModel() = default;
  CameraModel(int width_px, int height_px, double fx_px, double fy_px, double cx_px, double cy_px,
              const DistortionCoefficients& distortion);

  // A camera whose horizontal field of view (between the outer edges of the centre row, through the
  // distortion) is `horizontal_fov_deg`, with square pixels and the principal point at the image
  // centre plus an offset. Used to build simulated lenses from a datasheet-like description.
  static StatusOr<CameraModel> FromHorizontalFov(int width_px, int height_px, double horizontal_fov_deg,
                                                 const DistortionCoefficients& distortion,
                                                 double principal_offset_x_px = 0.0,
                                                 double principal_offset_y_px = 0.0);

  int width() const { return width_px_; }
  int height() const { return height_px_; }
  double fx() const { return fx_px_; }
  double fy() const { return fy_px_; }
  double cx() const { return cx_px_; }
  double cy() const { return cy_px_; }
  const DistortionCoefficients& distortion() const { return distortion_; }
  // The 3x3 camera matrix K (OpenCV's M).
  Eigen::Matrix3d K() const;

  // Normalized undistorted -> normalized distorted coordinates; optionally the 2x2 Jacobian.
  Eigen::Vector2d Distort(const Eigen::Vector2d& xy, Eigen::Matrix2d* jacobian = nullptr) const;
  // Inverse of Distort by damped Newton iterations. Converges to machine precision wherever the
  // distortion is invertible (see ValidateInvertible); `converged` reports whether it did.
  Eigen::Vector2d Undistort(const Eigen::Vector2d& xy_distorted, bool* converged = nullptr) const;

  // Pixel of a camera-frame point. Requires p_cam.z() > 0; the caller culls points behind.
  Eigen::Vector2d Project(const Eigen::Vector3d& p_cam) const;
  // The ray (x, y, 1) through a pixel, in normalized undistorted coordinates: Project of any
  // positive multiple of it returns the pixel.
  Eigen::Vector3d Unproject(const Eigen::Vector2d& pixel) const;

  bool InImage(const Eigen::Vector2d& pixel) const {
    return pixel.x() >= -0.5 && pixel.y() >= -0.5 && pixel.x() <= width_px_ - 0.5 && pixel.y() <= height_px_ - 0.5;
  }

  // The same lens on an image resampled by `scale` (0.5 for the thesis's 512x486 -> 256x243),
  // keeping pixel centres consistent: u' = (u + 0.5) * scale - 0.5.
  CameraModel Scaled(double scale) const;

  // Fails unless Unproject/Project round-trip to < 1e-6 px with a positive Jacobian determinant
  // over the whole image (borders and corners included): a lens whose distortion folds over
  // inside the image cannot be inverted, rendered, or calibrated.
  Status ValidateInvertible() const;

 private:
  int width_px_ = 0;
  int height_px_ = 0;
  double fx_px_ = 1.0;
  double fy_px_ = 1.0;
  double cx_px_ = 0.0;
  double cy_px_ = 0.0;
  DistortionCoefficients distortion_;
};

}  // namespace rover
