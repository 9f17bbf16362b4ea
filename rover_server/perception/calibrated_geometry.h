#pragma once

#include <optional>
#include <vector>

#include <Eigen/Core>

#include "common/camera/stereo_rig.h"
#include "rover_server/perception/stereo_geometry.h"

namespace rover {

// A triangulated match with its first-order uncertainty (thesis 5.3.6: point quality, for the
// stages that weight points by it).
struct TriangulatedPoint {
  Eigen::Vector3d p_left_m = Eigen::Vector3d::Zero();        // left camera frame
  Eigen::Matrix3d cov_left_m2 = Eigen::Matrix3d::Zero();     // its covariance, same frame
  double range_m = 0.0;                                      // from the left optical centre
  double range_sigma_m = 0.0;                                // sqrt of the covariance along the ray
  // The same point and covariance in the rover frame (through rig.T_rover_leftcam).
  Eigen::Vector3d p_rover_m = Eigen::Vector3d::Zero();
  Eigen::Matrix3d cov_rover_m2 = Eigen::Matrix3d::Zero();
};

// Unrectified wide-angle pairs through a calibrated rig (thesis 3.1.4-3.1.5). Epipolar lines are
// computed in the distorted images the correlator reads: the left pixel's ray, between the near
// and far ends of the working range, projected through the right camera's lens; the "line" is the
// chord of that curve, and MaxCurveDeviationPx() says how far the curve strays from it, which is
// what the search band must cover. Matches are triangulated as the midpoint of the two undistorted
// rays' closest approach, in the left camera's frame.
class CalibratedGeometry : public StereoGeometry {
 public:
  // `near_m` and `far_m` bound the depths searched along each ray.
  CalibratedGeometry(const StereoRig& rig, double near_m = 0.2, double far_m = 6.0,
                     double pixel_sigma_px = 0.25);

  EpipolarLine RightLineFor(double u1, double v1) const override;
  EpipolarLine LeftLineFor(double u2, double v2) const override;
  // range_sigma_m is TriangulateWithCovariance's, for the right pixel's matching sigma.
  bool Triangulate(double u1, double v1, double u2, double v2, Eigen::Vector3f* p_left_m,
                   float* range_sigma_m) const override;
  // The point with its covariance, propagated to first order through the lens models from
  // independent pixel errors: `left_sigma_px` on (u1, v1) (0: the left pixel is where the
  // correlator put it, exactly) and `right_sigma_px` on the match (u2, v2). Nullopt when the rays
  // do not meet in front of both cameras.
  std::optional<TriangulatedPoint> TriangulateWithCovariance(double u1, double v1, double u2, double v2,
                                                             double left_sigma_px, double right_sigma_px) const;

  // The lens's epipolar curve (not its chord): the nearest point by Gauss-Newton in inverse depth.
  bool RightCurveNear(double u1, double v1, double u2, double v2, Eigen::Vector2d* point,
                      Eigen::Vector2d* tangent) const override;
  // The right-image columns a left pixel's match can take, between the far and near depths
  // (the disparity arguments do not apply to an unrectified pair and are ignored).
  void RightColumnRange(double u1, double v1, double d_lo, double d_hi, double* u_min, double* u_max) const override;
  void RightSearchFor(double u1, double v1, double d_lo, double d_hi, EpipolarLine* line, double* u_min,
                      double* u_max) const override;
  // The largest distance, over a grid of left pixels, between the true epipolar curve and its
  // chord: the band half-height the lens demands (in right-image rows).
  double MaxCurveDeviationPx() const { return max_curve_deviation_px_; }
  // Tabulates both cameras' rays at every whole pixel. From then on the searches, lines, curves
  // and triangulations above look a whole pixel's ray up (the same doubles the lens model's
  // Unproject gives) instead of inverting the distortion, about a thousand instructions a call
  // and most of the pixels they are asked about. 16 bytes a pixel a camera (2 MB at 256x243);
  // for a geometry that serves many frames, built once before it is shared.
  void CacheWholePixelRays();
  const StereoRig& rig() const { return rig_; }
  bool LeftCameraMount(Eigen::Isometry3d* T_rover_left) const override {
    if (rig_.T_rover_leftcam.isApprox(Eigen::Isometry3d::Identity())) return false;
    *T_rover_left = rig_.T_rover_leftcam;
    return true;
  }

 private:
  // Where the left pixel's ray at depth z (left camera z) lands in the right image.
  Eigen::Vector2d RightPixelAtDepth(double u1, double v1, double z) const;
  Eigen::Vector2d RightPixelOnRay(const Eigen::Vector3d& ray, double z) const;  // ray = (x, y, 1)
  bool TriangulateRays(const Eigen::Vector3d& left_ray, const Eigen::Vector3d& right_ray_in_left,
                       Eigen::Vector3d* p_left) const;
  // d(ray)/d(pixel) of a camera's Unproject at `ray` (x, y, 1): the inverse of the projection's
  // Jacobian, so no extra Newton solves.
  static Eigen::Matrix<double, 3, 2> RayJacobian(const CameraModel& camera, const Eigen::Vector3d& ray);

  // A camera's rays (x, y; z = 1) at its whole pixels, row-major; empty until cached.
  struct RayTable {
    int width = 0, height = 0;
    std::vector<double> xy;
  };
  // The ray through pixel (u, v): the table's for a whole pixel inside it, else Unproject's.
  static Eigen::Vector3d Ray(const CameraModel& camera, const RayTable& table, double u, double v);
  static RayTable Tabulate(const CameraModel& camera);

  StereoRig rig_;
  RayTable left_rays_, right_rays_;
  double near_m_, far_m_, pixel_sigma_px_;
  Eigen::Isometry3d T_left_right_;  // right camera pose in the left frame
  double max_curve_deviation_px_ = 0.0;
};

}  // namespace rover
