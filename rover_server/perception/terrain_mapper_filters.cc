#include <cmath>
#include <vector>

#include <Eigen/Geometry>

#include "rover_server/perception/terrain_mapper_frame.h"
#include "rover_server/perception/texture_centroid.h"

// The passes after the refinement and the growth: points moved to their window's texture centroid
// (TerrainMapOptions.place_at_texture_centroid), points below the wheels' plane dropped, and the
// consistency filter.

namespace rover {

using terrain_mapper_internal::Clock;
using terrain_mapper_internal::MovePoint;
using terrain_mapper_internal::Ms;

void TerrainMapper::Frame::PlaceAtTextureCentroids() {
  // After the refinement and the growth, which both work on the grid.
  const auto tp = Clock::now();
  for (TerrainPoint& p : map_.points) {
    float du, dv;
    if (options_.texture_centroid_along_epipolar()) {
      Eigen::Vector2d on_curve, t;
      if (!geometry_.RightCurveNear(p.u, p.v, p.u_right, p.v_right, &on_curve, &t) ||
          !TextureCentroidOffsetAlong(left_, static_cast<int>(p.u), static_cast<int>(p.v), matcher_->half(), t.x(),
                                      t.y(), &du, &dv)) {
        continue;
      }
    } else if (!TextureCentroidOffset(left_, static_cast<int>(p.u), static_cast<int>(p.v), matcher_->half(), &du,
                                      &dv)) {
      continue;
    }
    MovePoint(du, dv, &p);
    Triangulate(&p);
  }
  map_.times.triangulation_ms += Ms(tp, Clock::now());
}

void TerrainMapper::Frame::PlaceAndFilter() {
  if (options_.place_at_texture_centroid()) PlaceAtTextureCentroids();
  Eigen::Isometry3d T_rover_left;
  if (options_.max_below_wheel_plane_m() > 0.0 && geometry_.LeftCameraMount(&T_rover_left)) {
    // Before the consistency filter, so that no point below the ground vouches for another.
    DropPointsBelowWheelPlane(T_rover_left, options_.max_below_wheel_plane_m(),
                              options_.max_below_wheel_plane_range_m(), &map_);
  }
  if (options_.consistency_radius_px() > 0.0) {
    ConsistencyRule rule;
    rule.radius_px = options_.consistency_radius_px();
    rule.max_deviation = options_.consistency_max_range_deviation();
    rule.min_support = static_cast<int>(options_.consistency_min_support());
    rule.isolated_radius_px = options_.consistency_isolated_radius_px();
    rule.isolated_max_deviation = options_.consistency_isolated_max_range_deviation();
    DropInconsistentPoints(rule, &map_);
  }
}

void DropPointsBelowWheelPlane(const Eigen::Isometry3d& T_rover_left, double margin_m, double range_m,
                               TerrainMap* map) {
  const Eigen::Isometry3f T = T_rover_left.cast<float>();
  const float floor_z = -static_cast<float>(margin_m), reach2 = static_cast<float>(range_m * range_m);
  std::size_t kept = 0;
  for (const TerrainPoint& p : map->points) {
    const bool below = p.has_xyz && p.p_left_m.squaredNorm() <= reach2 && (T * p.p_left_m).z() < floor_z;
    if (!below) map->points[kept++] = p;
  }
  map->points.resize(kept);
}

void DropInconsistentPoints(const ConsistencyRule& rule, TerrainMap* map) {
  // Range where the geometry is metric, else disparity (its reciprocal up to scale): a relative
  // deviation means about the same in either.
  auto depth = [](const TerrainPoint& p) { return p.has_xyz ? p.p_left_m.norm() : p.disparity(); };
  const int width = map->width, height = map->height;
  std::vector<int> point_at(static_cast<std::size_t>(width) * height, -1);
  for (std::size_t i = 0; i < map->points.size(); ++i) {
    const TerrainPoint& p = map->points[i];
    point_at[static_cast<std::size_t>(p.v) * width + static_cast<std::size_t>(p.u)] = static_cast<int>(i);
  }
  std::vector<unsigned char> keep(map->points.size(), 1);
  std::vector<float> around;
  // The depths of the other points within radius_px of point i, into `around`.
  auto gather = [&](std::size_t i, double radius_px) {
    const TerrainPoint& p = map->points[i];
    const int u = static_cast<int>(p.u), v = static_cast<int>(p.v), radius = static_cast<int>(radius_px);
    const double r2 = radius_px * radius_px;
    around.clear();
    for (int y = std::max(0, v - radius); y <= std::min(height - 1, v + radius); ++y) {
      for (int x = std::max(0, u - radius); x <= std::min(width - 1, u + radius); ++x) {
        const int j = point_at[static_cast<std::size_t>(y) * width + x];
        if (j < 0 || j == static_cast<int>(i) || (x - u) * (x - u) + (y - v) * (y - v) > r2) continue;
        around.push_back(depth(map->points[j]));
      }
    }
  };
  // How many of `around` lie within `deviation` of depth `own`.
  auto support_for = [&](double own, double deviation) {
    int support = 0;
    for (float d : around) support += std::abs(d - own) <= deviation * std::abs(own);
    return support;
  };
  for (std::size_t i = 0; i < map->points.size(); ++i) {
    const double own = depth(map->points[i]);
    gather(i, rule.radius_px);
    if (around.size() < 2) {
      if (rule.isolated_radius_px > 0.0) {
        gather(i, rule.isolated_radius_px);
        if (!around.empty() && support_for(own, rule.isolated_max_deviation) == 0) keep[i] = 0;
      }
      continue;
    }
    // Kept, whatever the median says, when enough neighbours lie at about its depth: a point on
    // a rock's outline, whose neighbours are half soil, keeps the company of the rock's points;
    // an isolated mismatch has none.
    if (rule.min_support > 0 && support_for(own, rule.max_deviation) >= rule.min_support) continue;
    std::nth_element(around.begin(), around.begin() + static_cast<std::ptrdiff_t>(around.size() / 2), around.end());
    const double median = around[around.size() / 2];
    if (std::abs(own - median) > rule.max_deviation * std::abs(median)) keep[i] = 0;
  }
  // Judged against the unfiltered map (so the order of points does not matter), then dropped.
  std::size_t out = 0;
  for (std::size_t i = 0; i < map->points.size(); ++i) {
    if (keep[i]) map->points[out++] = map->points[i];
  }
  map->points.resize(out);
}

}  // namespace rover
