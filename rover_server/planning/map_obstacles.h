#pragma once

#include <vector>

#include <Eigen/Core>

#include "common/geometry/pose2.h"
#include "common/status/status.h"
#include "proto/planning.pb.h"
#include "rover_server/planning/obstacle.h"

namespace rover {

// Obstacles found on the way (thesis 3.4.1: "located automatically by processing the terrain
// map"), so that the flow is a dynamic environment. Points (the world map's voxel means, or one
// terrain map carried into the world frame) go into a height grid of cell_m cells; a cell rising
// more than min_height_m (default: half a wheel height) above its local ground is an obstacle
// cell; 8-connected clusters of at least min_cells become circles or, when elongated, ellipses,
// Source::kMap, in the world frame. Deterministic; ids count up from first_id in scan order.
class MapObstacleFinder {
 public:
  static StatusOr<MapObstacleFinder> Create(const proto::MapObstacleOptions& options,
                                            const proto::PlanningRoverGeometry& rover);

  // World-frame points; when max_range_m > 0 only those within it of `rover_world` count.
  std::vector<Obstacle> FromWorldPoints(const std::vector<Eigen::Vector3f>& points_world_m,
                                        const Pose2& rover_world, std::uint32_t first_id = 1000) const;
  // One terrain map's rover-frame points, placed at T_world_rover.
  std::vector<Obstacle> FromTerrainMap(const std::vector<Eigen::Vector3f>& points_rover_m,
                                       const Pose2& T_world_rover, std::uint32_t first_id = 1000) const;

  // The height grid of the latest call (world frame, max height a cell, NaN unknown; ground and
  // obstacle flags), for the console's map.
  struct Grid {
    double cell_m = 0.05, x_min_m = 0.0, y_min_m = 0.0;
    int cols = 0, rows = 0;
    std::vector<float> max_z_m;          // row-major [j * cols + i]
    std::vector<float> ground_z_m;       // NaN unknown
    std::vector<std::uint8_t> obstacle;  // 1: an obstacle cell
  };
  const Grid& grid() const { return grid_; }

 private:
  MapObstacleFinder(const proto::MapObstacleOptions& options, double min_height_m);
  proto::MapObstacleOptions options_;
  double min_height_m_;
  mutable Grid grid_;
};

// The operator's obstacles, then each map obstacle that is not already one of them (its centre
// inside an operator outline grown by same_obstacle_m): the operator's designation wins.
std::vector<Obstacle> MergeObstacleSources(const std::vector<Obstacle>& operator_obstacles,
                                           const std::vector<Obstacle>& map_obstacles, double same_obstacle_m);

}  // namespace rover
