// The server's instrument-deployment tracker through the simulated stereo cameras: the sample is
// found again after the rover moved, from a prediction that is centimetres off.
#include "rover_server/behaviors/stereo_target_tracker.h"

#include <memory>

#include <gtest/gtest.h>

#include "rover_server/sim/sim_rover.h"
#include "tests/support/flat_arm_yard.h"
#include "tests/support/loopback_server.h"

namespace rover {
namespace {

using testing::kRoverX;
using testing::kRoverY;

struct TrackerYard {
  proto::RoverConfig config = testing::TestConfig();
  std::unique_ptr<SimRover> sim;
  std::unique_ptr<PerceptionService> perception;
  TrackerYard() {
    config.mutable_sim()->set_ideal_drive(false);
    // A 5 cm sample 0.9 m ahead, a little to the left.
    std::unique_ptr<SimWorld> world = testing::FlatYard(0.3, {{0.9, 0.08, 0.025, 0.02, 0.005, true}});
    sim = std::move(SimRover::Create(config, std::move(*world), "flat")).value();
    perception = std::move(PerceptionService::Create(config.perception(), std::string(ROVER_SOURCE_DIR) + "/deploy")).value();
  }
  // The sample's near surface as the rover sees it, in the rover frame at the true pose.
  Eigen::Vector3d SampleInRover() {
    const RockModel* rock = nullptr;
    for (const RockModel& r : sim->world().rocks()) {
      if (r.sample) rock = &r;
    }
    const Pose2 pose = *sim->hardware().ground_truth->TruePose();
    const Eigen::Vector2d d(rock->center_m.x() - pose.x_m, rock->center_m.y() - pose.y_m);
    const double c = std::cos(pose.yaw_rad), s = std::sin(pose.yaw_rad);
    return {c * d.x() + s * d.y(), -s * d.x() + c * d.y(), rock->center_m.z() - sim->world().GroundHeight(pose.x_m, pose.y_m)};
  }
};

TEST(StereoTargetTrackerTest, RelocatesTheSampleAfterTheRoverMovesFromAnOffPrediction) {
  TrackerYard yard;
  StereoTargetTracker tracker(yard.sim->hardware().stereo, yard.perception.get());
  const Eigen::Vector3d truth0 = yard.SampleInRover();
  auto first = tracker.Relocate(truth0 + Eigen::Vector3d(0.01, -0.01, 0.0));
  ASSERT_TRUE(first.ok()) << first.status().message();
  EXPECT_LT((first->head<2>() - truth0.head<2>()).norm(), 0.035) << first->transpose() << " vs " << truth0.transpose();

  // The rover drives 0.2 m on and turns a little; dead reckoning puts the sample 8 cm off.
  auto* drive = dynamic_cast<SimDrive*>(&yard.sim->drive());
  ASSERT_NE(drive, nullptr);
  drive->SetTruePose({kRoverX + 0.2, kRoverY, DegToRad(3.0)});
  const Eigen::Vector3d truth1 = yard.SampleInRover();
  const Eigen::Vector3d predicted = truth1 + Eigen::Vector3d(0.05, 0.06, 0.0);
  auto second = tracker.Relocate(predicted);
  ASSERT_TRUE(second.ok()) << second.status().message();
  EXPECT_LT((second->head<2>() - truth1.head<2>()).norm(), 0.035) << second->transpose() << " vs " << truth1.transpose();
  EXPECT_LT((second->head<2>() - truth1.head<2>()).norm(), (predicted.head<2>() - truth1.head<2>()).norm());
}

TEST(StereoTargetTrackerTest, OutOfViewAndDropoutAreErrorsWithTheReason) {
  TrackerYard yard;
  StereoTargetTracker tracker(yard.sim->hardware().stereo, yard.perception.get());
  auto behind = tracker.Relocate({-1.0, 0.0, 0.0});
  ASSERT_FALSE(behind.ok());
  EXPECT_NE(behind.status().message().find("behind"), std::string::npos);
  yard.sim->faults().SetFault(proto::FAULT_CAMERA_DROPOUT, true);
  auto dropped = tracker.Relocate({0.9, 0.0, 0.0});
  ASSERT_FALSE(dropped.ok());
  EXPECT_NE(dropped.status().message().find("dropout"), std::string::npos);
}

}  // namespace
}  // namespace rover
