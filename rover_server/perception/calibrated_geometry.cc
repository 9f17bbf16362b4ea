#include "rover_server/perception/calibrated_geometry.h"

#include <algorithm>
#include <cmath>

namespace rover {

namespace {
EpipolarLine LineThrough(const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
  // a*u + b*v + c = 0 through both points; normalized so (a, b) is a unit normal.
  double la = a.y() - b.y(), lb = b.x() - a.x();
  const double n = std::hypot(la, lb);
  if (n < 1e-12) return {0.0, 1.0, -a.y()};
  la /= n;
  lb /= n;
  return {la, lb, -(la * a.x() + lb * a.y())};
}

double DistanceToLine(const EpipolarLine& l, const Eigen::Vector2d& p) { return std::abs(l.a * p.x() + l.b * p.y() + l.c); }
}  // namespace

CalibratedGeometry::CalibratedGeometry(const StereoRig& rig, double near_m, double far_m, double pixel_sigma_px)
    : rig_(rig), near_m_(near_m), far_m_(far_m), pixel_sigma_px_(pixel_sigma_px),
      T_left_right_(rig.T_rightcam_leftcam().inverse()) {
  // Sample the curve of a grid of left pixels at several depths and keep the worst deviation.
  const int w = rig_.left.width(), h = rig_.left.height();
  for (int v = h / 12; v < h; v += h / 6) {
    for (int u = w / 12; u < w; u += w / 6) {
      const EpipolarLine chord = RightLineFor(u, v);
      for (int k = 1; k < 16; ++k) {
        // Depths spaced evenly in inverse depth, as disparity is.
        const double inverse = 1.0 / far_m_ + (1.0 / near_m_ - 1.0 / far_m_) * k / 16.0;
        const Eigen::Vector2d p = RightPixelAtDepth(u, v, 1.0 / inverse);
        if (!p.allFinite() || p.x() < 0 || p.y() < 0 || p.x() >= w || p.y() >= h) continue;
        max_curve_deviation_px_ = std::max(max_curve_deviation_px_, DistanceToLine(chord, p));
      }
    }
  }
}

CalibratedGeometry::RayTable CalibratedGeometry::Tabulate(const CameraModel& camera) {
  RayTable table;
  table.width = camera.width();
  table.height = camera.height();
  table.xy.resize(2 * static_cast<std::size_t>(table.width) * table.height);
  double* xy = table.xy.data();
  for (int v = 0; v < table.height; ++v) {
    for (int u = 0; u < table.width; ++u, xy += 2) {
      const Eigen::Vector3d ray = camera.Unproject({static_cast<double>(u), static_cast<double>(v)});
      xy[0] = ray.x();
      xy[1] = ray.y();
    }
  }
  return table;
}

void CalibratedGeometry::CacheWholePixelRays() {
  left_rays_ = Tabulate(rig_.left);
  right_rays_ = Tabulate(rig_.right);
}

Eigen::Vector3d CalibratedGeometry::Ray(const CameraModel& camera, const RayTable& table, double u, double v) {
  // The range tests first: they fail for NaN, which must not reach the casts.
  if (u >= 0.0 && v >= 0.0 && u < table.width && v < table.height) {
    const int iu = static_cast<int>(u), iv = static_cast<int>(v);
    if (iu == u && iv == v) {
      const double* xy = table.xy.data() + 2 * (static_cast<std::size_t>(iv) * table.width + iu);
      return {xy[0], xy[1], 1.0};
    }
  }
  return camera.Unproject({u, v});
}

Eigen::Vector2d CalibratedGeometry::RightPixelAtDepth(double u1, double v1, double z) const {
  return RightPixelOnRay(Ray(rig_.left, left_rays_, u1, v1), z);
}

Eigen::Vector2d CalibratedGeometry::RightPixelOnRay(const Eigen::Vector3d& ray, double z) const {
  const Eigen::Vector3d p_left = ray * z;  // ray = (x, y, 1)
  const Eigen::Vector3d p_right = rig_.R_right_left * p_left + rig_.T_right_left_m;
  if (p_right.z() <= 1e-6) return {std::nan(""), std::nan("")};
  return rig_.right.Project(p_right);
}

void CalibratedGeometry::RightSearchFor(double u1, double v1, double, double, EpipolarLine* line, double* u_min,
                                        double* u_max) const {
  const Eigen::Vector3d ray = Ray(rig_.left, left_rays_, u1, v1);
  const Eigen::Vector2d far = RightPixelOnRay(ray, far_m_), near = RightPixelOnRay(ray, near_m_);
  *line = LineThrough(far, near);
  *u_min = std::min(far.x(), near.x());
  *u_max = std::max(far.x(), near.x());
}

EpipolarLine CalibratedGeometry::RightLineFor(double u1, double v1) const {
  EpipolarLine line;
  double u_min, u_max;
  RightSearchFor(u1, v1, 0.0, 0.0, &line, &u_min, &u_max);
  return line;
}

EpipolarLine CalibratedGeometry::LeftLineFor(double u2, double v2) const {
  const Eigen::Vector3d ray = Ray(rig_.right, right_rays_, u2, v2);
  auto left_at = [&](double z) {
    const Eigen::Vector3d p_left = T_left_right_ * (ray * z);
    return p_left.z() > 1e-6 ? rig_.left.Project(p_left) : Eigen::Vector2d(std::nan(""), std::nan(""));
  };
  return LineThrough(left_at(far_m_), left_at(near_m_));
}

void CalibratedGeometry::RightColumnRange(double u1, double v1, double d_lo, double d_hi, double* u_min,
                                          double* u_max) const {
  EpipolarLine line;
  RightSearchFor(u1, v1, d_lo, d_hi, &line, u_min, u_max);
}

bool CalibratedGeometry::RightCurveNear(double u1, double v1, double u2, double v2, Eigen::Vector2d* point,
                                        Eigen::Vector2d* tangent) const {
  const Eigen::Vector3d ray = Ray(rig_.left, left_rays_, u1, v1);
  if (!ray.allFinite()) return false;
  auto at = [&](double inverse_depth) { return RightPixelOnRay(ray, 1.0 / inverse_depth); };
  const double w_near = 1.0 / near_m_, w_far = 1.0 / far_m_;
  // Start from the chord's parameter: the curve is monotonic in inverse depth and nearly straight.
  const Eigen::Vector2d far = at(w_far), near = at(w_near);
  if (!far.allFinite() || !near.allFinite()) return false;
  const Eigen::Vector2d chord = near - far;
  const Eigen::Vector2d target(u2, v2);
  double w = w_far + std::clamp((target - far).dot(chord) / std::max(1e-12, chord.squaredNorm()), 0.0, 1.0) *
                         (w_near - w_far);
  const double h = 1e-4 * (w_near - w_far);
  Eigen::Vector2d c, dc;
  // The curve's point and derivative at inverse depth w; false where either is undefined.
  auto curve_at = [&](double w_at) {
    c = at(w_at);
    dc = (at(w_at + h) - at(w_at - h)) / (2.0 * h);
    return c.allFinite() && dc.allFinite() && dc.squaredNorm() > 0.0;
  };
  for (int iteration = 0; iteration < 4; ++iteration) {
    if (!curve_at(w)) return false;
    const double step = (target - c).dot(dc) / dc.squaredNorm();
    w = std::clamp(w + step, w_far, w_near);
    if (std::abs(step) * dc.norm() < 1e-3) break;
  }
  if (!curve_at(w)) return false;
  *point = c;
  *tangent = dc.normalized();  // larger inverse depth: nearer, larger disparity
  return true;
}

bool CalibratedGeometry::TriangulateRays(const Eigen::Vector3d& d1, const Eigen::Vector3d& d2,
                                         Eigen::Vector3d* p_left) const {
  // Closest approach of c1 + s d1 (c1 = 0) and c2 + t d2, c2 the right centre in the left frame.
  const Eigen::Vector3d c2 = T_left_right_.translation();
  const double a = d1.dot(d1), b = d1.dot(d2), c = d2.dot(d2), d = d1.dot(c2), e = d2.dot(c2);
  const double det = a * c - b * b;
  if (std::abs(det) < 1e-12) return false;  // parallel rays: at infinity
  const double s = (d * c - b * e) / det, t = (d * b - a * e) / det;
  if (s <= 0.0 || t <= 0.0) return false;  // behind a camera
  *p_left = 0.5 * (s * d1 + (c2 + t * d2));
  return true;
}

Eigen::Matrix<double, 3, 2> CalibratedGeometry::RayJacobian(const CameraModel& camera, const Eigen::Vector3d& ray) {
  Eigen::Matrix2d distort;
  camera.Distort(ray.head<2>(), &distort);
  // pixel = K2 * Distort(xy): d xy / d pixel = Distort'^-1 * diag(1/fx, 1/fy).
  const Eigen::Matrix2d dxy_dpixel = distort.inverse() * Eigen::Vector2d(1.0 / camera.fx(), 1.0 / camera.fy()).asDiagonal();
  Eigen::Matrix<double, 3, 2> j = Eigen::Matrix<double, 3, 2>::Zero();
  j.topRows<2>() = dxy_dpixel;
  return j;
}

std::optional<TriangulatedPoint> CalibratedGeometry::TriangulateWithCovariance(double u1, double v1, double u2,
                                                                               double v2, double left_sigma_px,
                                                                               double right_sigma_px) const {
  const Eigen::Vector3d d1 = Ray(rig_.left, left_rays_, u1, v1);
  const Eigen::Vector3d r2 = Ray(rig_.right, right_rays_, u2, v2);
  const Eigen::Matrix3d R_left_right = T_left_right_.linear();
  const Eigen::Vector3d d2 = R_left_right * r2;
  TriangulatedPoint out;
  if (!d1.allFinite() || !d2.allFinite() || !TriangulateRays(d1, d2, &out.p_left_m) || !out.p_left_m.allFinite()) {
    return std::nullopt;
  }
  // Jacobian of the point with respect to (u1, v1, u2, v2) by central differences of the cheap
  // ray intersection, the rays moved along the lens's own pixel-to-ray Jacobians.
  const Eigen::Matrix<double, 3, 2> j1 = RayJacobian(rig_.left, d1);
  const Eigen::Matrix<double, 3, 2> j2 = R_left_right * RayJacobian(rig_.right, r2);
  constexpr double kStepPx = 0.05;
  Eigen::Matrix<double, 3, 4> jacobian;
  for (int c = 0; c < 4; ++c) {
    const Eigen::Vector3d delta = (c < 2 ? j1.col(c) : j2.col(c - 2)) * kStepPx;
    Eigen::Vector3d plus, minus;
    const bool ok = c < 2 ? TriangulateRays(d1 + delta, d2, &plus) && TriangulateRays(d1 - delta, d2, &minus)
                          : TriangulateRays(d1, d2 + delta, &plus) && TriangulateRays(d1, d2 - delta, &minus);
    if (!ok) return std::nullopt;  // at the edge of meaning: rays nearly parallel
    jacobian.col(c) = (plus - minus) / (2.0 * kStepPx);
  }
  Eigen::Vector4d variances(left_sigma_px * left_sigma_px, left_sigma_px * left_sigma_px,
                            right_sigma_px * right_sigma_px, right_sigma_px * right_sigma_px);
  out.cov_left_m2 = jacobian * variances.asDiagonal() * jacobian.transpose();
  out.range_m = out.p_left_m.norm();
  const Eigen::Vector3d along = out.p_left_m / out.range_m;
  out.range_sigma_m = std::sqrt(std::max(0.0, along.dot(out.cov_left_m2 * along)));
  const Eigen::Matrix3d R_rover_left = rig_.T_rover_leftcam.linear();
  out.p_rover_m = rig_.T_rover_leftcam * out.p_left_m;
  out.cov_rover_m2 = R_rover_left * out.cov_left_m2 * R_rover_left.transpose();
  return out;
}

bool CalibratedGeometry::Triangulate(double u1, double v1, double u2, double v2, Eigen::Vector3f* p_left_m,
                                     float* range_sigma_m) const {
  const std::optional<TriangulatedPoint> p = TriangulateWithCovariance(u1, v1, u2, v2, 0.0, pixel_sigma_px_);
  if (!p) return false;
  *p_left_m = p->p_left_m.cast<float>();
  *range_sigma_m = static_cast<float>(p->range_sigma_m);
  return true;
}

}  // namespace rover
