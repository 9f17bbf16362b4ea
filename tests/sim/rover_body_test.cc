#include "rover_server/sim/rover_body.h"

#include <cmath>

#include <gtest/gtest.h>

#include "tests/sim/sim_test_worlds.h"

namespace rover {
namespace {

using testing::AddRock;
using testing::Build;
using testing::FlatYardSpec;

TEST(RoverBodyTest, LevelGroundGivesALevelBodyOnTheGround) {
  const SimWorld world = Build(FlatYardSpec());
  const Eigen::Isometry3d T = PoseOnTerrain(world, {2.0, 3.0, DegToRad(30.0)});
  EXPECT_NEAR(T.translation().z(), 0.0, 1e-9);
  EXPECT_NEAR((T.linear() - Eigen::AngleAxisd(DegToRad(30.0), Eigen::Vector3d::UnitZ()).toRotationMatrix()).norm(), 0.0,
              1e-9);
  EXPECT_NEAR(T.translation().x(), 2.0, 1e-12);
  EXPECT_NEAR(T.translation().y(), 3.0, 1e-12);
}

TEST(RoverBodyTest, RockUnderTheLeftWheelsRollsTheBodyRight) {
  proto::World spec = FlatYardSpec();
  // A long low slab under the left track (rover at x = 2 facing +x: its left is +y).
  for (double x : {1.75, 2.0, 2.25}) AddRock(&spec, x, 3.0 + 0.5 * lsr::kTrackWidthM, 0.11, 0.06);
  const SimWorld world = Build(spec);
  const Eigen::Isometry3d T = PoseOnTerrain(world, {2.0, 3.0, 0.0});
  const Eigen::Vector3d left_axis = T.linear().col(1);
  EXPECT_GT(left_axis.z(), 0.05);  // the left side is lifted: positive roll
  EXPECT_GT(T.translation().z(), 0.01);
  EXPECT_NEAR(T.linear().col(0).z(), 0.0, 0.02);  // hardly any pitch
}

TEST(RoverBodyTest, RockUnderTheFrontWheelsPitchesTheNoseUp) {
  proto::World spec = FlatYardSpec();
  for (double side : {0.5, -0.5}) AddRock(&spec, 2.25, 3.0 + side * lsr::kTrackWidthM, 0.10, 0.07);
  const SimWorld world = Build(spec);
  const Eigen::Isometry3d T = PoseOnTerrain(world, {2.0, 3.0, 0.0});
  const Eigen::Vector3d forward = T.linear().col(0);
  EXPECT_GT(forward.z(), 0.05);                   // nose up
  EXPECT_NEAR(T.linear().col(1).z(), 0.0, 1e-6);  // symmetric: no roll
}

TEST(RoverBodyTest, WheelStartsClimbingWhenItsRimReachesARock) {
  proto::World spec = FlatYardSpec();
  AddRock(&spec, 2.0, 3.0, 0.05, 0.05);  // top 0.085 m above the ground
  const SimWorld world = Build(spec);
  const Eigen::Vector2d heading(1.0, 0.0);
  // Axle 0.09 m short of the rock's centre: only the rim overlaps the rock's footprint.
  EXPECT_GT(WheelContactHeight(world, {1.91, 3.0}, heading), 0.0);
  EXPECT_NEAR(WheelContactHeight(world, {1.70, 3.0}, heading), 0.0, 1e-12);
}

}  // namespace
}  // namespace rover
