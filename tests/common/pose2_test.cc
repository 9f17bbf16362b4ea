#include "common/geometry/pose2.h"

#include <random>

#include <gtest/gtest.h>

namespace rover {
namespace {

TEST(Pose2Test, ComposeMovesAlongTheHeading) {
  const Pose2 T_world_rover{1.0, 2.0, DegToRad(90.0)};
  const Pose2 moved = T_world_rover.Compose({0.5, 0.0, 0.0});
  EXPECT_NEAR(moved.x_m, 1.0, 1e-12);
  EXPECT_NEAR(moved.y_m, 2.5, 1e-12);
}

TEST(Pose2Test, InverseUndoesCompose) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-5.0, 5.0);
  for (int i = 0; i < 100; ++i) {
    const Pose2 a{u(rng), u(rng), u(rng)};
    const Pose2 identity = a.Compose(a.Inverse());
    EXPECT_NEAR(identity.x_m, 0.0, 1e-12);
    EXPECT_NEAR(identity.y_m, 0.0, 1e-12);
    EXPECT_NEAR(identity.yaw_rad, 0.0, 1e-12);
  }
}

TEST(Pose2Test, WrapAngleStaysInHalfOpenInterval) {
  EXPECT_NEAR(WrapAngleRad(3 * kPi), kPi, 1e-12);
  EXPECT_NEAR(WrapAngleRad(-kPi), kPi, 1e-12);
  EXPECT_NEAR(WrapAngleRad(DegToRad(370.0)), DegToRad(10.0), 1e-12);
  EXPECT_NEAR(WrapAngleRad(DegToRad(-190.0)), DegToRad(170.0), 1e-12);
}

}  // namespace
}  // namespace rover
