#include "rover_server/planning/obstacle.h"

#include <algorithm>
#include <cmath>

#include <Eigen/Eigenvalues>

#include "common/geometry/pose2.h"

namespace rover {
namespace {

// p in the body's own frame (major axis along x).
Eigen::Vector2d ToBody(const Obstacle& o, const Eigen::Vector2d& p_m) {
  const Eigen::Vector2d d = p_m - o.center_m;
  const double c = std::cos(o.orientation_rad), s = std::sin(o.orientation_rad);
  return {c * d.x() + s * d.y(), -s * d.x() + c * d.y()};
}

Eigen::Vector2d FromBody(const Obstacle& o, const Eigen::Vector2d& q) {
  const double c = std::cos(o.orientation_rad), s = std::sin(o.orientation_rad);
  return o.center_m + Eigen::Vector2d(c * q.x() - s * q.y(), s * q.x() + c * q.y());
}

double SemiMajor(const Obstacle& o) { return o.shape == Obstacle::Shape::kCircle ? o.radius_m : o.semi_major_m; }
double SemiMinor(const Obstacle& o) { return o.shape == Obstacle::Shape::kCircle ? o.radius_m : o.semi_minor_m; }

// Distance from q (body frame, first quadrant after folding) to the ellipse x²/a² + y²/b² = 1:
// the closest point's parameter solves (a² - b²) sin t cos t - a qx sin t + b qy cos t = 0, which
// Newton finds from a start on the same quadrant (Eberly's "distance from a point to an ellipse").
double EllipseDistance(double a, double b, double qx, double qy) {
  qx = std::abs(qx);
  qy = std::abs(qy);
  // Outside, the start below converges to the closest point; inside, the closest-point equation
  // has several roots in the quadrant (the centre is equidistant-ish to both axis ends), so the
  // ends of the quadrant are tried as well and the nearest result kept.
  double best = 1e300;
  for (double t : {std::atan2(a * qy, b * qx), 0.0, kPi / 2}) {
    for (int i = 0; i < 30; ++i) {
      const double s = std::sin(t), c = std::cos(t);
      const double f = (a * a - b * b) * s * c - a * qx * s + b * qy * c;
      const double df = (a * a - b * b) * (c * c - s * s) - a * qx * c - b * qy * s;
      if (std::abs(df) < 1e-15) break;
      const double step = f / df;
      t = std::clamp(t - step, 0.0, kPi / 2);
      if (std::abs(step) < 1e-12) break;
    }
    best = std::min(best, std::hypot(qx - a * std::cos(t), qy - b * std::sin(t)));
  }
  return best;
}

}  // namespace

Obstacle Obstacle::Circle(const Eigen::Vector2d& center_m, double radius_m, std::uint32_t id, Source source) {
  Obstacle o;
  o.shape = Shape::kCircle;
  o.center_m = center_m;
  o.radius_m = radius_m;
  o.semi_major_m = o.semi_minor_m = radius_m;
  o.source = source;
  o.id = id;
  return o;
}

Obstacle Obstacle::Ellipse(const Eigen::Vector2d& center_m, double semi_major_m, double semi_minor_m,
                           double orientation_rad, std::uint32_t id, Source source) {
  Obstacle o;
  o.shape = Shape::kEllipse;
  o.center_m = center_m;
  if (semi_minor_m > semi_major_m) {
    std::swap(semi_major_m, semi_minor_m);
    orientation_rad += kPi / 2;
  }
  o.semi_major_m = semi_major_m;
  o.semi_minor_m = semi_minor_m;
  o.radius_m = semi_major_m;
  o.orientation_rad = WrapAngleRad(orientation_rad);
  o.source = source;
  o.id = id;
  return o;
}

bool Obstacle::IsValid() const {
  if (!center_m.allFinite()) return false;
  if (shape == Shape::kCircle) return std::isfinite(radius_m) && radius_m > 0.0;
  return std::isfinite(semi_major_m) && std::isfinite(semi_minor_m) && std::isfinite(orientation_rad) &&
         semi_minor_m > 0.0 && semi_major_m >= semi_minor_m;
}

double Obstacle::BoundingRadius() const { return SemiMajor(*this); }

double Obstacle::Level(const Eigen::Vector2d& p_m) const {
  if (shape == Shape::kCircle) return (p_m - center_m).squaredNorm() / (radius_m * radius_m);
  const Eigen::Vector2d q = ToBody(*this, p_m);
  return q.x() * q.x() / (semi_major_m * semi_major_m) + q.y() * q.y() / (semi_minor_m * semi_minor_m);
}

bool Obstacle::Contains(const Eigen::Vector2d& p_m) const { return Level(p_m) < 1.0; }

double Obstacle::SignedDistance(const Eigen::Vector2d& p_m) const {
  if (shape == Shape::kCircle) return (p_m - center_m).norm() - radius_m;
  const Eigen::Vector2d q = ToBody(*this, p_m);
  const double d = EllipseDistance(semi_major_m, semi_minor_m, q.x(), q.y());
  return Contains(p_m) ? -d : d;
}

std::vector<Eigen::Vector2d> Obstacle::Outline(int n) const {
  std::vector<Eigen::Vector2d> out;
  out.reserve(std::max(n, 0));
  const double a = SemiMajor(*this), b = SemiMinor(*this);
  for (int i = 0; i < n; ++i) {
    const double t = 2.0 * kPi * i / n;
    out.push_back(FromBody(*this, {a * std::cos(t), b * std::sin(t)}));
  }
  return out;
}

Obstacle Grown(const Obstacle& obstacle, double margin_m) {
  if (margin_m <= 0.0) return obstacle;
  if (obstacle.shape == Obstacle::Shape::kCircle) {
    Obstacle g = obstacle;
    g.radius_m += margin_m;
    g.semi_major_m = g.semi_minor_m = g.radius_m;
    return g;
  }
  const double a = obstacle.semi_major_m, b = obstacle.semi_minor_m;
  // The parallel curve (outline + margin along the normal), one quadrant (it is symmetric).
  constexpr int kSamples = 128;
  double px[kSamples], py[kSamples];
  for (int i = 0; i < kSamples; ++i) {
    const double t = 0.5 * kPi * i / (kSamples - 1);
    Eigen::Vector2d n(b * std::cos(t), a * std::sin(t));
    n.normalize();
    px[i] = a * std::cos(t) + margin_m * n.x();
    py[i] = b * std::sin(t) + margin_m * n.y();
  }
  // For a few minor semi-axes from b + m up, the least major semi-axis holding the curve; keep the
  // pair of least area. Tight at the minor axis's ends for round ellipses, and for long thin ones
  // (whose offset ends are half-discs) a little fatter and much shorter than a uniform scaling.
  double best_A = 0.0, best_B = 0.0;
  for (double s : {1.0, 1.02, 1.05, 1.1, 1.2, 1.35, 1.5, 1.75, 2.0, 2.5}) {
    const double B = (b + margin_m) * s;
    double A = a + margin_m;
    bool ok = true;
    for (int i = 0; i < kSamples; ++i) {
      const double r = 1.0 - py[i] * py[i] / (B * B);
      if (r <= 1e-9) {
        if (px[i] > 1e-9) ok = false;
        continue;
      }
      A = std::max(A, px[i] / std::sqrt(r));
    }
    if (ok && (best_A == 0.0 || A * B < best_A * best_B)) best_A = A, best_B = B;
  }
  // 0.2 % for the curve between the samples.
  return Obstacle::Ellipse(obstacle.center_m, best_A * 1.002, best_B * 1.002, obstacle.orientation_rad, obstacle.id,
                           obstacle.source);
}

Obstacle EnclosingObstacle(const Obstacle& a, const Obstacle& b) {
  std::vector<Eigen::Vector2d> points = a.Outline(64);
  const std::vector<Eigen::Vector2d> more = b.Outline(64);
  points.insert(points.end(), more.begin(), more.end());
  Eigen::Vector2d mean = Eigen::Vector2d::Zero();
  for (const auto& p : points) mean += p;
  mean /= static_cast<double>(points.size());
  Eigen::Matrix2d cov = Eigen::Matrix2d::Zero();
  for (const auto& p : points) cov += (p - mean) * (p - mean).transpose();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eig(cov);
  const Eigen::Vector2d major = eig.eigenvectors().col(1);
  const double theta = std::atan2(major.y(), major.x());
  // Extents along the principal axes, the centre at the middle of the box.
  const double c = std::cos(theta), s = std::sin(theta);
  double min_u = 1e300, max_u = -1e300, min_v = 1e300, max_v = -1e300;
  for (const auto& p : points) {
    const double u = c * p.x() + s * p.y(), v = -s * p.x() + c * p.y();
    min_u = std::min(min_u, u), max_u = std::max(max_u, u);
    min_v = std::min(min_v, v), max_v = std::max(max_v, v);
  }
  const double cu = 0.5 * (min_u + max_u), cv = 0.5 * (min_v + max_v);
  const Eigen::Vector2d center(c * cu - s * cv, s * cu + c * cv);
  const double half_u = std::max(0.5 * (max_u - min_u), 1e-6), half_v = std::max(0.5 * (max_v - min_v), 1e-6);
  // The ellipse with the box's aspect ratio scaled to hold every outline point.
  double scale = 0.0;
  for (const auto& p : points) {
    const Eigen::Vector2d d = p - center;
    const double u = c * d.x() + s * d.y(), v = -s * d.x() + c * d.y();
    scale = std::max(scale, std::sqrt(u * u / (half_u * half_u) + v * v / (half_v * half_v)));
  }
  scale *= 1.01;  // the outlines between the samples
  const Obstacle::Source source =
      (a.source == Obstacle::Source::kOperator || b.source == Obstacle::Source::kOperator) ? Obstacle::Source::kOperator
                                                                                         : Obstacle::Source::kMap;
  const double major_m = half_u * scale, minor_m = half_v * scale;
  if (major_m < minor_m * 1.02) return Obstacle::Circle(center, std::max(major_m, minor_m), a.id, source);
  return Obstacle::Ellipse(center, major_m, minor_m, theta, a.id, source);
}

bool Overlap(const Obstacle& a, const Obstacle& b) {
  const double d = (a.center_m - b.center_m).norm();
  if (d > a.BoundingRadius() + b.BoundingRadius()) return false;
  if (d < SemiMinor(a) + SemiMinor(b)) return true;
  for (const auto& p : a.Outline(48)) {
    if (b.Contains(p)) return true;
  }
  for (const auto& p : b.Outline(48)) {
    if (a.Contains(p)) return true;
  }
  return false;
}

bool Yard::IsValid() const {
  return std::isfinite(min_x_m) && std::isfinite(max_x_m) && std::isfinite(min_y_m) && std::isfinite(max_y_m) &&
         max_x_m > min_x_m && max_y_m > min_y_m;
}

bool Yard::Contains(const Eigen::Vector2d& p_m, double margin_m) const {
  return p_m.allFinite() && p_m.x() >= min_x_m + margin_m && p_m.x() <= max_x_m - margin_m &&
         p_m.y() >= min_y_m + margin_m && p_m.y() <= max_y_m - margin_m;
}

}  // namespace rover
