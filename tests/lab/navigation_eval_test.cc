// The navigation evaluation's own parts: the A* reference against an analytic shortest path, the
// shard argument, and the obstructed yards it draws (the straight line blocked, the goal reachable).
#include <cmath>

#include <gtest/gtest.h>

#include "rover_server/lab/astar_reference.h"
#include "rover_server/lab/navigation_eval.h"
#include "rover_server/lab/shard_argument.h"
#include "rover_server/sim/world.h"

namespace rover {
namespace {

TEST(AStarReferenceTest, AnOpenYardGivesTheStraightLine) {
  auto path = AStarShortestPath({}, 6.0, 6.0, {1.0, 1.0}, {4.0, 5.0});
  ASSERT_TRUE(path.has_value());
  EXPECT_NEAR(path->length_m, 5.0, 0.03);
}

TEST(AStarReferenceTest, ADiscInTheWayGivesTheTangentsAndTheArc) {
  // Start and goal d = 1.5 m either side of a disc of radius R = 0.6 m: two tangents and the arc.
  const double d = 1.5, R = 0.6;
  const double exact = 2.0 * std::sqrt(d * d - R * R) + R * (M_PI - 2.0 * std::acos(R / d));
  auto path = AStarShortestPath({{{3.0, 3.0}, R}}, 6.0, 6.0, {3.0 - d, 3.0}, {3.0 + d, 3.0});
  ASSERT_TRUE(path.has_value());
  EXPECT_GT(path->length_m, 2.0 * d + 0.05);
  EXPECT_NEAR(path->length_m / exact, 1.0, 0.02) << path->length_m << " against " << exact;
  for (const Eigen::Vector2d& p : path->points_m) EXPECT_GE((p - Eigen::Vector2d(3.0, 3.0)).norm(), R - 0.03);
}

TEST(AStarReferenceTest, ABlockedGoalOrAWallGivesNothing) {
  EXPECT_FALSE(AStarShortestPath({{{4.0, 3.0}, 0.5}}, 6.0, 6.0, {1.0, 3.0}, {4.0, 3.0}).has_value());
  std::vector<ForbiddenDisc> wall;
  for (double y = 0.0; y <= 6.0; y += 0.2) wall.push_back({{3.0, y}, 0.2});
  EXPECT_FALSE(AStarShortestPath(wall, 6.0, 6.0, {1.0, 3.0}, {5.0, 3.0}).has_value());
  AStarOptions margin;
  margin.yard_margin_m = 0.5;
  EXPECT_FALSE(AStarShortestPath({}, 6.0, 6.0, {0.2, 3.0}, {5.0, 3.0}, margin).has_value());
}

TEST(ShardArgumentTest, KOfNIsOneBased) {
  auto s = ParseShard("2/4");
  ASSERT_TRUE(s.ok());
  EXPECT_TRUE(s->Takes(1));
  EXPECT_TRUE(s->Takes(5));
  EXPECT_FALSE(s->Takes(2));
  EXPECT_TRUE(ParseShard("")->Takes(7));
  for (const char* bad : {"0/4", "5/4", "1/0", "a/b", "1/2x", "-1/2", "3"}) EXPECT_FALSE(ParseShard(bad).ok()) << bad;
}

TEST(NavigationEvalTest, ObstructedYardsBlockTheStraightLineAndLeaveAWay) {
  for (std::uint64_t seed = 1; seed <= 8; ++seed) {
    const proto::World w = MakeObstructedYard(seed, 0.23);
    auto world = SimWorld::FromProto(w);
    ASSERT_TRUE(world.ok()) << world.status().message();
    ASSERT_EQ(w.goals_size(), 1);
    const Eigen::Vector2d start(w.start_x_m(), w.start_y_m()), goal(w.goals(0).x_m(), w.goals(0).y_m());
    const std::vector<ForbiddenDisc> hazards = TrueHazards(*world, 0.23, 0.065);
    AStarOptions options;
    options.yard_margin_m = 0.23;
    auto path = AStarShortestPath(hazards, w.size_x_m(), w.size_y_m(), start, goal, options);
    ASSERT_TRUE(path.has_value()) << seed;
    EXPECT_GT(path->length_m, (goal - start).norm() + 0.01) << seed;  // the straight line is blocked
    // Reproducible from the seed.
    EXPECT_EQ(MakeObstructedYard(seed, 0.23).SerializeAsString(), w.SerializeAsString());
  }
}

TEST(NavigationEvalTest, ObstructedYardsKeepTheGoalClearOfEveryRockTheMapsCount) {
  // Any rock higher than half a wheel becomes a map obstacle, grown by the rover's radius (0.39 m)
  // and the clearance (0.05 m): the goal stays outside all of them, so it can be reached.
  for (std::uint64_t seed = 1; seed <= 40; ++seed) {
    const proto::World w = MakeObstructedYard(seed, 0.23);
    auto world = SimWorld::FromProto(w);
    ASSERT_TRUE(world.ok()) << world.status().message();
    const Eigen::Vector2d goal(w.goals(0).x_m(), w.goals(0).y_m());
    for (const ForbiddenDisc& d : TrueHazards(*world, 0.0, 0.0325)) {
      EXPECT_GT((d.center_m - goal).norm() - d.radius_m, 0.39 + 0.05 + 0.05) << "seed " << seed;
    }
  }
}

}  // namespace
}  // namespace rover
