#pragma once

#include <vector>

#include <Eigen/Core>

#include "rover_server/planning/obstacle.h"

namespace rover {

// The shortest 8-connected path on a grid of cell_m cells over the yard between two points,
// through cells whose centres lie outside every `blocked` outline and at least margin_m inside
// the yard's bounds: the rover's centre's free space when `blocked` holds the obstacles grown by
// the rover's reach. Used as the flow navigator's way out of a trap and as the reference path
// the navigation evaluation measures against.
struct GridPath {
  bool found = false;
  std::vector<Eigen::Vector2d> points_m;  // start, the cell centres between, goal
  double length_m = 0.0;                  // of points_m
  int expanded = 0;                       // cells taken off the open list
};

GridPath PlanGridPath(const Yard& yard, const std::vector<Obstacle>& blocked, const Eigen::Vector2d& start_m,
                      const Eigen::Vector2d& goal_m, double cell_m = 0.05, double margin_m = 0.0);

// Whether the straight segment a-b stays outside every outline (exact for circles and ellipses).
bool SegmentIsFree(const std::vector<Obstacle>& blocked, const Eigen::Vector2d& a, const Eigen::Vector2d& b);

// The same path with every point dropped that a straight free segment can skip (string pulling).
std::vector<Eigen::Vector2d> ShortcutPath(const std::vector<Obstacle>& blocked, const std::vector<Eigen::Vector2d>& path);

}  // namespace rover
