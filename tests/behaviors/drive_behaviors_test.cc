#include "rover_server/behaviors/drive_behaviors.h"

#include <gtest/gtest.h>

#include "tests/support/fake_drive.h"

namespace rover {
namespace {

using testing::FakeDrive;

proto::DriveOptions Options() {
  proto::DriveOptions d;
  d.set_increment_m(0.2);
  d.set_increment_deg(10);
  return d;
}

struct Harness {
  FakeDrive drive;
  RoverHardware hardware;
  RoverStateStore state{Pose2{1.0, 1.0, 0.0}};
  std::vector<double> progress;
  bool cancel = false;
  BehaviorContext context;
  Harness() {
    hardware.drive = &drive;
    context.hardware = &hardware;
    context.state = &state;
    context.report_progress = [this](double f) { progress.push_back(f); };
    context.cancelled = [this] { return cancel; };
  }
};

TEST(DriveBehaviorsTest, DriveSplitsIntoBangBangIncrementsAndUpdatesTheEstimate) {
  Harness h;
  DriveDistanceBehavior drive(0.5, Options());
  const Outcome outcome = drive.Run(h.context);
  EXPECT_EQ(outcome.state, proto::ACK_COMPLETED);
  const auto calls = h.drive.calls();
  ASSERT_EQ(calls.size(), 3u);  // 0.2 + 0.2 + 0.1
  EXPECT_NEAR(calls[0].duration_s, 5.0, 1e-9);  // thesis: 20 cm per 5 s
  EXPECT_NEAR(calls[2].duration_s, 2.5, 1e-9);
  EXPECT_NEAR(h.state.Snapshot().T_world_rover.x_m, 1.5, 1e-9);
  EXPECT_NEAR(h.state.Snapshot().odometer_m, 0.5, 1e-9);
  EXPECT_DOUBLE_EQ(h.progress.back(), 1.0);
}

TEST(DriveBehaviorsTest, NegativeDistanceDrivesBackward) {
  Harness h;
  DriveDistanceBehavior drive(-0.2, Options());
  EXPECT_EQ(drive.Run(h.context).state, proto::ACK_COMPLETED);
  EXPECT_EQ(h.drive.calls().at(0).kind, FakeDrive::Call::kBackward);
  EXPECT_NEAR(h.state.Snapshot().T_world_rover.x_m, 0.8, 1e-9);
}

TEST(DriveBehaviorsTest, RotateTurnsTheRequestedWayInTenDegreeSteps) {
  Harness h;
  RotateBehavior rotate(-25.0, Options());
  EXPECT_EQ(rotate.Run(h.context).state, proto::ACK_COMPLETED);
  const auto calls = h.drive.calls();
  ASSERT_EQ(calls.size(), 3u);
  EXPECT_EQ(calls[0].kind, FakeDrive::Call::kTurnRight);
  EXPECT_NEAR(RadToDeg(h.state.Snapshot().T_world_rover.yaw_rad), -25.0, 1e-6);
}

TEST(DriveBehaviorsTest, CollisionFailsWithReasonAndKeepsWhatWasDriven) {
  Harness h;
  h.drive.CollideOnCall(1);
  DriveDistanceBehavior drive(1.0, Options());
  const Outcome outcome = drive.Run(h.context);
  EXPECT_EQ(outcome.state, proto::ACK_FAILED);
  EXPECT_EQ(outcome.reason, proto::REASON_COLLISION);
  EXPECT_EQ(h.drive.calls().size(), 2u);
  EXPECT_NEAR(h.state.Snapshot().T_world_rover.x_m, 1.0 + 0.2 + 0.05, 1e-9);
}

TEST(DriveBehaviorsTest, CancelBeforeTheFirstStepMovesNothing) {
  Harness h;
  h.cancel = true;
  DriveDistanceBehavior drive(1.0, Options());
  EXPECT_EQ(drive.Run(h.context).state, proto::ACK_CANCELLED);
  EXPECT_TRUE(h.drive.calls().empty());
}

}  // namespace
}  // namespace rover
