#include "rover_server/sim/sim_stereo_camera.h"

#include <memory>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>

#include "rover_server/sim/rover_body.h"
#include "rover_server/sim/sim_clock.h"
#include "tests/sim/sim_test_worlds.h"

namespace rover {
namespace {

TEST(SimStereoCameraTest, CapturesAtTheTruePoseStampedWithSimTime) {
  const SimWorld world = testing::RoamingYard();
  std::shared_ptr<const StereoRenderer> renderer =
      std::move(StereoRenderer::Create(world, DefaultSimStereoOptions())).value();
  SimClock clock;
  clock.Advance(12.5);
  Pose2 pose{2.0, 2.5, 0.7};
  SimStereoCamera camera(
      world, renderer, [&pose] { return pose; }, clock);
  EXPECT_FALSE(camera.LastRender().has_value());

  StatusOr<StereoFrame> first = camera.Capture();
  ASSERT_TRUE(first.ok()) << first.status().message();
  EXPECT_EQ(first->left.size(), cv::Size(256, 243));
  EXPECT_EQ(first->right.size(), cv::Size(256, 243));
  EXPECT_DOUBLE_EQ(first->stamp_s, 12.5);
  ASSERT_TRUE(camera.LastRender().has_value());
  const Eigen::Isometry3d expected = PoseOnTerrain(world, pose);
  EXPECT_NEAR((camera.LastRender()->T_world_rover.matrix() - expected.matrix()).norm(), 0.0, 1e-12);
  EXPECT_EQ(camera.rig().left.width(), 256);

  // Same pose again: same scene, fresh noise; the first frame's images are left untouched.
  const cv::Mat first_left = first->left.clone();
  StatusOr<StereoFrame> second = camera.Capture();
  ASSERT_TRUE(second.ok());
  EXPECT_EQ(cv::norm(first->left, first_left, cv::NORM_INF), 0.0);
  EXPECT_GT(cv::norm(first->left, second->left, cv::NORM_L1), 0.0);

  // The rover moves: the truth follows it.
  pose = {3.0, 3.0, 0.0};
  ASSERT_TRUE(camera.Capture().ok());
  EXPECT_NEAR(camera.LastRender()->T_world_rover.translation().x(), 3.0, 1e-12);
}

TEST(SimStereoCameraTest, RefusesANonFinitePose) {
  const SimWorld world = testing::RoamingYard();
  std::shared_ptr<const StereoRenderer> renderer =
      std::move(StereoRenderer::Create(world, DefaultSimStereoOptions())).value();
  SimClock clock;
  SimStereoCamera camera(
      world, renderer,
      [] {
        return Pose2{std::nan(""), 0.0, 0.0};
      },
      clock);
  EXPECT_FALSE(camera.Capture().ok());
}

}  // namespace
}  // namespace rover
