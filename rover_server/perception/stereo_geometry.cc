#include "rover_server/perception/stereo_geometry.h"

#include <cmath>

namespace rover {

bool StereoGeometry::RightCurveNear(double u1, double v1, double u2, double v2, Eigen::Vector2d* point,
                                    Eigen::Vector2d* tangent) const {
  const EpipolarLine l = RightLineFor(u1, v1);
  const double n = std::hypot(l.a, l.b);
  if (!(n > 0.0)) return false;
  const double a = l.a / n, b = l.b / n, c = l.c / n;
  const double distance = a * u2 + b * v2 + c;
  *point = Eigen::Vector2d(u2 - distance * a, v2 - distance * b);
  // Along the line (b, -a) or its reverse, whichever lowers the right column.
  *tangent = b > 0.0 || (b == 0.0 && a < 0.0) ? Eigen::Vector2d(-b, a) : Eigen::Vector2d(b, -a);
  return true;
}

bool RectifiedGeometry::Triangulate(double u1, double v1, double u2, double, Eigen::Vector3f* p,
                                    float* range_sigma_m) const {
  const double disparity = u1 - u2;
  if (!(focal_px_ > 0.0) || !(baseline_m_ > 0.0) || !(disparity > 0.0)) return false;
  const double z = focal_px_ * baseline_m_ / disparity;
  *p = Eigen::Vector3f(static_cast<float>((u1 - cx_px_) * z / focal_px_),
                       static_cast<float>((v1 - cy_px_) * z / focal_px_), static_cast<float>(z));
  // dZ/dd = -Z^2 / (f B): range error grows with the square of range.
  const double range = p->cast<double>().norm();
  *range_sigma_m = static_cast<float>(z * z / (focal_px_ * baseline_m_) * disparity_sigma_px_ * range / z);
  return true;
}

}  // namespace rover
