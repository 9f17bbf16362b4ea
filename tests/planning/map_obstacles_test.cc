// Obstacles found in the maps: rocks taller than half a wheel become circles or ellipses where
// they are; lower rocks, ground relief and the operator's own designations do not add any.
#include "rover_server/planning/map_obstacles.h"

#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "common/geometry/pose2.h"
#include "rover_server/planning/planning_options.h"

namespace rover {
namespace {

MapObstacleFinder Make() {
  const proto::PlanningOptions o = DefaultPlanningOptions();
  auto f = MapObstacleFinder::Create(o.map_obstacles(), o.rover());
  EXPECT_TRUE(f.ok()) << f.status().message();
  return std::move(f).value();
}

// Ground with gentle relief, world frame, 2 cm voxels over [0, 4] x [0, 4].
std::vector<Eigen::Vector3f> Ground(std::mt19937& rng) {
  std::normal_distribution<double> n(0.0, 0.004);
  std::vector<Eigen::Vector3f> pts;
  for (double x = 0.0; x < 4.0; x += 0.04) {
    for (double y = 0.0; y < 4.0; y += 0.04) pts.emplace_back(x, y, 0.02 * std::sin(x) + n(rng));
  }
  return pts;
}

// An ellipsoidal rock's top surface.
void AddRock(std::vector<Eigen::Vector3f>* pts, double cx, double cy, double a, double b, double yaw, double h) {
  for (double u = -a; u <= a; u += 0.02) {
    for (double v = -b; v <= b; v += 0.02) {
      const double q = u * u / (a * a) + v * v / (b * b);
      if (q > 1.0) continue;
      pts->emplace_back(cx + u * std::cos(yaw) - v * std::sin(yaw), cy + u * std::sin(yaw) + v * std::cos(yaw),
                        h * std::sqrt(1.0 - q));
    }
  }
}

TEST(MapObstaclesTest, TallRocksBecomeOutlinesWhereTheyAre) {
  std::mt19937 rng(5);
  std::vector<Eigen::Vector3f> pts = Ground(rng);
  AddRock(&pts, 1.0, 1.0, 0.15, 0.15, 0.0, 0.15);   // round and tall
  AddRock(&pts, 3.0, 2.5, 0.35, 0.10, 0.6, 0.12);   // long and tall
  AddRock(&pts, 2.0, 3.2, 0.10, 0.10, 0.0, 0.04);   // lower than half a wheel: passable
  MapObstacleFinder finder = Make();
  const std::vector<Obstacle> found = finder.FromWorldPoints(pts, {2.0, 2.0, 0.0});
  ASSERT_EQ(found.size(), 2u);
  const Obstacle* round = nullptr;
  const Obstacle* longer = nullptr;
  for (const Obstacle& o : found) ((o.center_m - Eigen::Vector2d(1.0, 1.0)).norm() < 0.1 ? round : longer) = &o;
  ASSERT_NE(round, nullptr);
  ASSERT_NE(longer, nullptr);
  EXPECT_EQ(round->shape, Obstacle::Shape::kCircle);
  EXPECT_EQ(round->source, Obstacle::Source::kMap);
  EXPECT_NEAR(round->radius_m, 0.15, 0.08);
  EXPECT_EQ(longer->shape, Obstacle::Shape::kEllipse);
  EXPECT_NEAR((longer->center_m - Eigen::Vector2d(3.0, 2.5)).norm(), 0.0, 0.06);
  EXPECT_NEAR(std::abs(WrapAngleRad(2.0 * (longer->orientation_rad - 0.6))), 0.0, 0.3);
  // Every point of the rock higher than half a wheel lies inside the outline.
  std::vector<Eigen::Vector3f> rock;
  AddRock(&rock, 3.0, 2.5, 0.35, 0.10, 0.6, 0.12);
  for (const auto& p : rock) {
    if (p.z() > 0.065 + 0.02) {
      EXPECT_TRUE(longer->Contains({p.x(), p.y()})) << p.transpose();
    }
  }
}

TEST(MapObstaclesTest, TerrainMapPointsArePlacedByThePose) {
  std::vector<Eigen::Vector3f> rover_points;
  AddRock(&rover_points, 1.0, 0.0, 0.12, 0.12, 0.0, 0.2);  // 1 m ahead of the rover
  MapObstacleFinder finder = Make();
  const auto found = finder.FromTerrainMap(rover_points, {2.0, 3.0, kPi / 2});
  ASSERT_EQ(found.size(), 1u);
  EXPECT_NEAR(found[0].center_m.x(), 2.0, 0.03);
  EXPECT_NEAR(found[0].center_m.y(), 4.0, 0.03);
}

TEST(MapObstaclesTest, OperatorDesignationsWin) {
  const std::vector<Obstacle> op{Obstacle::Circle({1.0, 1.0}, 0.2, 1)};
  const std::vector<Obstacle> map{Obstacle::Circle({1.05, 1.0}, 0.15, 1000, Obstacle::Source::kMap),
                                  Obstacle::Circle({3.0, 1.0}, 0.15, 1001, Obstacle::Source::kMap)};
  const auto merged = MergeObstacleSources(op, map, 0.1);
  ASSERT_EQ(merged.size(), 2u);
  EXPECT_EQ(merged[0].source, Obstacle::Source::kOperator);
  EXPECT_EQ(merged[1].id, 1001u);
}

TEST(MapObstaclesTest, EmptyAndNonFiniteInputsGiveNoObstacles) {
  MapObstacleFinder finder = Make();
  EXPECT_TRUE(finder.FromWorldPoints({}, {0, 0, 0}).empty());
  const float nan = std::numeric_limits<float>::quiet_NaN();
  EXPECT_TRUE(finder.FromWorldPoints({{nan, 0.f, 1.f}, {0.f, 0.f, nan}}, {0, 0, 0}).empty());
}

}  // namespace
}  // namespace rover
