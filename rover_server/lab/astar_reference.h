#pragma once

#include <optional>
#include <vector>

#include <Eigen/Core>

namespace rover {

class SimWorld;

// A disc the rover's centre may not enter: a true rock or pit grown by the rover's half width.
struct ForbiddenDisc {
  Eigen::Vector2d center_m = Eigen::Vector2d::Zero();
  double radius_m = 0.0;
};

struct AStarOptions {
  double cell_m = 0.02;        // grid resolution; the path is measured through cell centres
  double yard_margin_m = 0.0;  // the centre keeps this far inside the yard's edge
};

struct AStarPath {
  double length_m = 0.0;
  std::vector<Eigen::Vector2d> points_m;  // start .. goal
};

// The shortest collision-free path on an 8-connected grid over the yard [0, size_x] x [0, size_y]
// from start to goal, avoiding every disc; the reference the navigation evaluation measures its
// paths against. Diagonal moves cost sqrt 2; the path is then shortened by line-of-sight
// (string pulling) on the same grid so that grid zig-zags do not make the reference longer than
// a real shortest path. Nothing when start or goal is forbidden or no path exists.
std::optional<AStarPath> AStarShortestPath(const std::vector<ForbiddenDisc>& discs, double size_x_m, double size_y_m,
                                           const Eigen::Vector2d& start_m, const Eigen::Vector2d& goal_m,
                                           const AStarOptions& options = {});

// The simulated yard's hazards as the rover must avoid them: rocks rising more than
// min_height_m above the ground (sample rocks included: the rover must not drive over them
// either when taller) and pits, each grown by half_width_m.
std::vector<ForbiddenDisc> TrueHazards(const SimWorld& world, double half_width_m, double min_height_m);

}  // namespace rover
