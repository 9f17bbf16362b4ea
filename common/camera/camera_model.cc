#include "common/camera/camera_model.h"

#include <algorithm>
#include <cmath>
#include <string>

#include <Eigen/LU>

namespace rover {
namespace {

constexpr double kPiLocal = 3.14159265358979323846;

// Radial factor (1 + k1 r^2 + k2 r^4 + k3 r^6) / (1 + k4 r^2 + k5 r^4 + k6 r^6) and its derivative
// with respect to r^2.
void Radial(const DistortionCoefficients& d, double r2, double* factor, double* dfactor_dr2) {
  const double num = 1.0 + r2 * (d.k1 + r2 * (d.k2 + r2 * d.k3));
  const double dnum = d.k1 + r2 * (2.0 * d.k2 + 3.0 * d.k3 * r2);
  if (!d.rational()) {
    *factor = num;
    *dfactor_dr2 = dnum;
    return;
  }
  const double den = 1.0 + r2 * (d.k4 + r2 * (d.k5 + r2 * d.k6));
  const double dden = d.k4 + r2 * (2.0 * d.k5 + 3.0 * d.k6 * r2);
  *factor = num / den;
  *dfactor_dr2 = (dnum * den - num * dden) / (den * den);
}

}  // namespace

CameraModel::CameraModel(int width_px, int height_px, double fx_px, double fy_px, double cx_px, double cy_px,
                         const DistortionCoefficients& distortion)
    : width_px_(width_px),
      height_px_(height_px),
      fx_px_(fx_px),
      fy_px_(fy_px),
      cx_px_(cx_px),
      cy_px_(cy_px),
      distortion_(distortion) {}

StatusOr<CameraModel> CameraModel::FromHorizontalFov(int width_px, int height_px, double horizontal_fov_deg,
                                                     const DistortionCoefficients& distortion,
                                                     double principal_offset_x_px, double principal_offset_y_px) {
  if (width_px <= 0 || height_px <= 0) return Status::Error("camera width and height must be > 0");
  if (!(horizontal_fov_deg > 0.0 && horizontal_fov_deg < 179.0)) {
    return Status::Error("horizontal_fov_deg must be in (0, 179)");
  }
  // The radial map r -> r * factor(r^2) must still be rising at the edge of the centre row, or the
  // requested field of view lies beyond the point where the lens folds over.
  const double edge_r = std::tan(0.5 * horizontal_fov_deg * kPiLocal / 180.0);
  constexpr int kSteps = 2000;
  for (int i = 1; i <= kSteps; ++i) {
    const double r = edge_r * i / kSteps, r2 = r * r;
    double f, df;
    Radial(distortion, r2, &f, &df);
    if (!(f + 2.0 * r2 * df > 0.0)) {
      return Status::Error("the distortion folds over at " + std::to_string(std::atan(r) * 180.0 / kPiLocal) +
                           " deg off axis, inside the requested field of view");
    }
  }
  double f, df;
  Radial(distortion, edge_r * edge_r, &f, &df);
  const double edge_distorted = edge_r * f;
  const double focal_px = 0.5 * width_px / edge_distorted;
  CameraModel model(width_px, height_px, focal_px, focal_px, 0.5 * (width_px - 1) + principal_offset_x_px,
                    0.5 * (height_px - 1) + principal_offset_y_px, distortion);
  return model;
}

Eigen::Matrix3d CameraModel::K() const {
  Eigen::Matrix3d k;
  k << fx_px_, 0.0, cx_px_, 0.0, fy_px_, cy_px_, 0.0, 0.0, 1.0;
  return k;
}

Eigen::Vector2d CameraModel::Distort(const Eigen::Vector2d& xy, Eigen::Matrix2d* jacobian) const {
  const DistortionCoefficients& d = distortion_;
  const double x = xy.x(), y = xy.y();
  const double r2 = x * x + y * y;
  double radial, dradial;
  Radial(d, r2, &radial, &dradial);
  // cv::projectPoints: xd = x cdist + p1 2xy + p2 (r2 + 2x^2), yd = y cdist + p1 (r2 + 2y^2) + p2 2xy.
  const Eigen::Vector2d out(x * radial + 2.0 * d.p1 * x * y + d.p2 * (r2 + 2.0 * x * x),
                            y * radial + d.p1 * (r2 + 2.0 * y * y) + 2.0 * d.p2 * x * y);
  if (jacobian) {
    const double cross = 2.0 * x * y * dradial + 2.0 * d.p1 * x + 2.0 * d.p2 * y;
    (*jacobian)(0, 0) = radial + 2.0 * x * x * dradial + 2.0 * d.p1 * y + 6.0 * d.p2 * x;
    (*jacobian)(0, 1) = cross;
    (*jacobian)(1, 0) = cross;
    (*jacobian)(1, 1) = radial + 2.0 * y * y * dradial + 6.0 * d.p1 * y + 2.0 * d.p2 * x;
  }
  return out;
}

Eigen::Vector2d CameraModel::Undistort(const Eigen::Vector2d& target, bool* converged) const {
  // Newton's method on Distort(xy) = target, halving the step whenever it would not reduce the
  // residual: strong barrel lenses have a nearly flat radial map near the image edge, where a full
  // Newton step from the wrong side overshoots.
  const double tolerance = 1e-15 * (1.0 + target.norm());
  Eigen::Vector2d xy = target;
  Eigen::Matrix2d jacobian;
  Eigen::Vector2d residual = Distort(xy, &jacobian) - target;
  double error = residual.norm();
  for (int iteration = 0; iteration < 100 && error > tolerance; ++iteration) {
    const double det = jacobian.determinant();
    if (!(std::abs(det) > 1e-300)) break;
    const Eigen::Vector2d step = jacobian.inverse() * residual;
    bool improved = false;
    double alpha = 1.0;
    for (int halving = 0; halving < 40; ++halving, alpha *= 0.5) {
      const Eigen::Vector2d candidate = xy - alpha * step;
      Eigen::Matrix2d candidate_jacobian;
      const Eigen::Vector2d candidate_residual = Distort(candidate, &candidate_jacobian) - target;
      const double candidate_error = candidate_residual.norm();
      if (candidate_error < error) {
        xy = candidate;
        jacobian = candidate_jacobian;
        residual = candidate_residual;
        error = candidate_error;
        improved = true;
        break;
      }
    }
    if (!improved) break;
  }
  if (converged) *converged = error <= 1e-12 * (1.0 + target.norm());
  return xy;
}

Eigen::Vector2d CameraModel::Project(const Eigen::Vector3d& p_cam) const {
  const Eigen::Vector2d d = Distort(Eigen::Vector2d(p_cam.x() / p_cam.z(), p_cam.y() / p_cam.z()));
  return {fx_px_ * d.x() + cx_px_, fy_px_ * d.y() + cy_px_};
}

Eigen::Vector3d CameraModel::Unproject(const Eigen::Vector2d& pixel) const {
  const Eigen::Vector2d distorted((pixel.x() - cx_px_) / fx_px_, (pixel.y() - cy_px_) / fy_px_);
  const Eigen::Vector2d xy = Undistort(distorted);
  return {xy.x(), xy.y(), 1.0};
}

CameraModel CameraModel::Scaled(double scale) const {
  return CameraModel(static_cast<int>(std::lround(width_px_ * scale)),
                     static_cast<int>(std::lround(height_px_ * scale)), fx_px_ * scale, fy_px_ * scale,
                     (cx_px_ + 0.5) * scale - 0.5, (cy_px_ + 0.5) * scale - 0.5, distortion_);
}

Status CameraModel::ValidateInvertible() const {
  if (width_px_ <= 0 || height_px_ <= 0) return Status::Error("camera width and height must be > 0");
  if (!(fx_px_ > 0.0) || !(fy_px_ > 0.0)) return Status::Error("camera fx and fy must be > 0");
  constexpr int kSteps = 64;
  for (int j = 0; j <= kSteps; ++j) {
    for (int i = 0; i <= kSteps; ++i) {
      const Eigen::Vector2d pixel(-0.5 + width_px_ * static_cast<double>(i) / kSteps,
                                  -0.5 + height_px_ * static_cast<double>(j) / kSteps);
      const Eigen::Vector2d distorted((pixel.x() - cx_px_) / fx_px_, (pixel.y() - cy_px_) / fy_px_);
      bool converged = false;
      const Eigen::Vector2d xy = Undistort(distorted, &converged);
      Eigen::Matrix2d jacobian;
      Distort(xy, &jacobian);
      const double error_px = (Project(Eigen::Vector3d(xy.x(), xy.y(), 1.0)) - pixel).norm();
      if (!converged || !(error_px < 1e-6) || !(jacobian.determinant() > 0.0)) {
        return Status::Error("the lens distortion is not invertible near pixel (" + std::to_string(pixel.x()) + ", " +
                             std::to_string(pixel.y()) + "): it folds over inside the image");
      }
    }
  }
  return Status::Ok();
}

}  // namespace rover
