#pragma once

#include <cstdint>
#include <vector>

#include <Eigen/Core>

namespace rover {

// An obstacle in the world frame (x east, y north, metres), as the potential-flow planner models
// it (thesis 3.4.1): a circle or an ellipse in the ground plane.
struct Obstacle {
  enum class Shape { kCircle, kEllipse };
  enum class Source { kOperator, kMap };

  Shape shape = Shape::kCircle;
  Eigen::Vector2d center_m = Eigen::Vector2d::Zero();
  double radius_m = 0.0;         // circles
  double semi_major_m = 0.0;     // ellipses: semi-axis along orientation_rad
  double semi_minor_m = 0.0;     //   and across it; semi_minor_m <= semi_major_m
  double orientation_rad = 0.0;  //   major axis from the world x axis, CCW+
  Source source = Source::kOperator;
  std::uint32_t id = 0;

  static Obstacle Circle(const Eigen::Vector2d& center_m, double radius_m, std::uint32_t id = 0,
                         Source source = Source::kOperator);
  // Swaps the axes (and turns the orientation by 90 deg) when minor > major.
  static Obstacle Ellipse(const Eigen::Vector2d& center_m, double semi_major_m, double semi_minor_m,
                          double orientation_rad, std::uint32_t id = 0, Source source = Source::kOperator);

  // Finite centre and sizes, sizes > 0.
  bool IsValid() const;
  // Largest distance from the centre to the outline.
  double BoundingRadius() const;
  // Whether p_m lies strictly inside the outline.
  bool Contains(const Eigen::Vector2d& p_m) const;
  // The outline's implicit value at p_m: < 1 inside, 1 on it, > 1 outside (x²/a² + y²/b² in the
  // body's own frame; (|p - c| / r)² for circles).
  double Level(const Eigen::Vector2d& p_m) const;
  // Signed distance from p_m to the outline (negative inside), exact for circles, to a micrometre
  // for ellipses (Newton on the closest-point equation).
  double SignedDistance(const Eigen::Vector2d& p_m) const;
  // n points on the outline, evenly spaced in the ellipse's parameter.
  std::vector<Eigen::Vector2d> Outline(int n) const;
};

// An outline that contains every point within margin_m of `obstacle` (its Minkowski sum with a
// disc): the exact circle for circles; for ellipses the ellipse of axes a + m, b + m scaled up just
// enough to hold the offset curve (an ellipse's parallel curve is not an ellipse, and the a + m,
// b + m ellipse alone cuts it near the ends of a long one).
Obstacle Grown(const Obstacle& obstacle, double margin_m);

// The smallest-area-ish ellipse (or circle) enclosing both outlines, oriented along their
// principal axis: what overlapping bodies are merged into.
Obstacle EnclosingObstacle(const Obstacle& a, const Obstacle& b);

// Whether two outlines overlap (sampled: true when a point of one lies inside the other, or
// their centres' distance is below the sum of their inscribed radii).
bool Overlap(const Obstacle& a, const Obstacle& b);

// The yard the rover may drive in: x/y bounds in metres, world frame.
struct Yard {
  double min_x_m = 0.0, max_x_m = 6.0;
  double min_y_m = 0.0, max_y_m = 6.0;

  bool IsValid() const;
  // Whether p_m is inside with margin_m to spare on every side.
  bool Contains(const Eigen::Vector2d& p_m, double margin_m = 0.0) const;
};

}  // namespace rover
