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

Eigen::Vector2d CalibratedGeometry::RightPixelAtDepth(double u1, double v1, double z) const {
  const Eigen::Vector3d ray = rig_.left.Unproject({u1, v1});  // (x, y, 1)
  const Eigen::Vector3d p_left = ray * z;
  const Eigen::Vector3d p_right = rig_.R_right_left * p_left + rig_.T_right_left_m;
  if (p_right.z() <= 1e-6) return {std::nan(""), std::nan("")};
  return rig_.right.Project(p_right);
}

EpipolarLine CalibratedGeometry::RightLineFor(double u1, double v1) const {
  return LineThrough(RightPixelAtDepth(u1, v1, far_m_), RightPixelAtDepth(u1, v1, near_m_));
}

EpipolarLine CalibratedGeometry::LeftLineFor(double u2, double v2) const {
  const Eigen::Vector3d ray = rig_.right.Unproject({u2, v2});
  auto left_at = [&](double z) {
    const Eigen::Vector3d p_left = T_left_right_ * (ray * z);
    return p_left.z() > 1e-6 ? rig_.left.Project(p_left) : Eigen::Vector2d(std::nan(""), std::nan(""));
  };
  return LineThrough(left_at(far_m_), left_at(near_m_));
}

void CalibratedGeometry::RightColumnRange(double u1, double v1, double, double, double* u_min, double* u_max) const {
  const Eigen::Vector2d far = RightPixelAtDepth(u1, v1, far_m_), near = RightPixelAtDepth(u1, v1, near_m_);
  *u_min = std::min(far.x(), near.x());
  *u_max = std::max(far.x(), near.x());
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

bool CalibratedGeometry::Triangulate(double u1, double v1, double u2, double v2, Eigen::Vector3f* p_left_m,
                                     float* range_sigma_m) const {
  const Eigen::Vector3d d1 = rig_.left.Unproject({u1, v1});
  const Eigen::Matrix3d R_left_right = T_left_right_.linear();
  auto right_ray = [&](double uu, double vv) { return Eigen::Vector3d(R_left_right * rig_.right.Unproject({uu, vv})); };
  Eigen::Vector3d p;
  if (!d1.allFinite() || !TriangulateRays(d1, right_ray(u2, v2), &p) || !p.allFinite()) return false;
  *p_left_m = p.cast<float>();
  // Range sensitivity to the match's position along the baseline direction: move the right
  // pixel by the matching sigma both ways and take half the spread of the ranges.
  Eigen::Vector3d lo, hi;
  const bool have_lo = TriangulateRays(d1, right_ray(u2 - pixel_sigma_px_, v2), &lo);
  const bool have_hi = TriangulateRays(d1, right_ray(u2 + pixel_sigma_px_, v2), &hi);
  *range_sigma_m = have_lo && have_hi ? static_cast<float>(0.5 * std::abs(hi.norm() - lo.norm()))
                                      : static_cast<float>(p.norm());  // at the edge of meaning: say so
  return true;
}

}  // namespace rover
