#include "rover_server/perception/stereo_geometry.h"

#include <cmath>

namespace rover {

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
