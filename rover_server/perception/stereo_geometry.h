#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace rover {

// A line a*u + b*v + c = 0 in image pixel coordinates (u column, v row).
struct EpipolarLine {
  double a = 0.0, b = 1.0, c = 0.0;
  // The line's row at column u; requires a line that is not vertical (|b| > 0).
  double RowAt(double u) const { return -(a * u + c) / b; }
};

// What the correlator needs to know about the two cameras: where a pixel's match can lie in the
// other image, and how a match becomes a 3-D point in the left camera's frame (OpenCV
// convention: x right, y down, z forward).
class StereoGeometry {
 public:
  virtual ~StereoGeometry() = default;
  // The epipolar line in the right image of left pixel (u1, v1), and the reverse.
  virtual EpipolarLine RightLineFor(double u1, double v1) const = 0;
  virtual EpipolarLine LeftLineFor(double u2, double v2) const = 0;
  // Triangulates a subpixel match. False when there is no sensible point (rays diverge, behind
  // the cameras, or the geometry has no metric scale).
  virtual bool Triangulate(double u1, double v1, double u2, double v2, Eigen::Vector3f* p_left_m,
                           float* range_sigma_m) const = 0;
  // The point of left pixel (u1, v1)'s epipolar curve in the right image nearest (u2, v2), and the
  // curve's unit tangent there, pointing towards larger disparity (nearer depths). False when the
  // curve is not defined near there. The default is the straight line RightLineFor, its tangent
  // pointing towards smaller right columns; calibrated pairs override it with the lens's curve.
  virtual bool RightCurveNear(double u1, double v1, double u2, double v2, Eigen::Vector2d* point,
                              Eigen::Vector2d* tangent) const;
  // RightLineFor and RightColumnRange together, for a search: calibrated pairs unproject the left
  // pixel once for both (the lens's undistortion is iterative, and was called four times a
  // candidate). The same values as the two calls.
  virtual void RightSearchFor(double u1, double v1, double d_lo, double d_hi, EpipolarLine* line, double* u_min,
                              double* u_max) const {
    *line = RightLineFor(u1, v1);
    RightColumnRange(u1, v1, d_lo, d_hi, u_min, u_max);
  }
  // Where the left camera sits on the rover (rover frame: x forward, y left, z up, origin on the
  // ground plane under the body). False when the geometry knows no mount (rectified pairs; a
  // calibration without T_rover_leftcam reads as the identity, which is no camera mount).
  virtual bool LeftCameraMount(Eigen::Isometry3d* /*T_rover_left*/) const { return false; }
  // True when every epipolar line is the image row of its point (rectified pairs).
  virtual bool RowsAreEpipolar() const { return false; }
  // False when Triangulate always returns false (a rectified pair without focal length or
  // baseline): callers may then skip it.
  virtual bool HasMetricScale() const { return true; }
  // The other image's columns a match of (u1, v1) can take. Rectified pairs: disparities
  // [d_lo, d_hi]; calibrated pairs override this with their working depth range.
  virtual void RightColumnRange(double u1, double /*v1*/, double d_lo, double d_hi, double* u_min,
                                double* u_max) const {
    *u_min = u1 - d_hi;
    *u_max = u1 - d_lo;
  }
};

// Rectified pairs: epipolar lines are rows, depth is focal * baseline / disparity. With
// focal_px or baseline_m unset (0) the geometry has no scale and Triangulate returns false: the
// pipeline still returns disparities.
class RectifiedGeometry : public StereoGeometry {
 public:
  RectifiedGeometry(double focal_px = 0.0, double baseline_m = 0.0, double cx_px = 0.0, double cy_px = 0.0,
                    double disparity_sigma_px = 0.25)
      : focal_px_(focal_px), baseline_m_(baseline_m), cx_px_(cx_px), cy_px_(cy_px),
        disparity_sigma_px_(disparity_sigma_px) {}

  EpipolarLine RightLineFor(double, double v1) const override { return {0.0, 1.0, -v1}; }
  EpipolarLine LeftLineFor(double, double v2) const override { return {0.0, 1.0, -v2}; }
  bool Triangulate(double u1, double v1, double u2, double v2, Eigen::Vector3f* p_left_m,
                   float* range_sigma_m) const override;
  bool RowsAreEpipolar() const override { return true; }
  bool HasMetricScale() const override { return focal_px_ > 0.0 && baseline_m_ > 0.0; }

 private:
  double focal_px_, baseline_m_, cx_px_, cy_px_, disparity_sigma_px_;
};

}  // namespace rover
