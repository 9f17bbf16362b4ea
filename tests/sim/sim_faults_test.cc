// The simulator's injected faults, each on its own part: the drive, the cameras, the arm.
#include "rover_server/sim/sim_faults.h"

#include <cmath>

#include <gtest/gtest.h>

#include "rover_server/sim/sim_arm.h"
#include "rover_server/sim/sim_drive.h"

namespace rover {
namespace {

SimWorld FlatWorld() {
  proto::World w;
  w.set_name("flat");
  w.set_size_x_m(10.0);
  w.set_size_y_m(10.0);
  w.set_base_softness(0.3);
  w.set_start_x_m(2.0);
  w.set_start_y_m(5.0);
  return std::move(SimWorld::FromProto(w)).value();
}

double Moved(const Pose2& a, const Pose2& b) { return std::hypot(b.x_m - a.x_m, b.y_m - a.y_m); }

TEST(SimFaultsTest, OptionsAreValidatedWithTheFieldNamed) {
  EXPECT_TRUE(ValidateSimFaultOptions(DefaultSimFaultOptions()).ok());
  proto::SimFaultOptions o = DefaultSimFaultOptions();
  o.set_stuck_wheel(6);
  EXPECT_NE(ValidateSimFaultOptions(o).message().find("stuck_wheel"), std::string::npos);
  o = DefaultSimFaultOptions();
  o.set_soft_soil_slip(1.0);
  EXPECT_NE(ValidateSimFaultOptions(o).message().find("soft_soil_slip"), std::string::npos);
  o = DefaultSimFaultOptions();
  o.set_arm_encoder_offset_deg(std::nan(""));
  EXPECT_FALSE(ValidateSimFaultOptions(o).ok());
  o = DefaultSimFaultOptions();
  o.add_active_at_start(static_cast<proto::FaultKind>(9));
  EXPECT_FALSE(ValidateSimFaultOptions(o).ok());
}

TEST(SimFaultsTest, SwitchesStartFromTheOptionsAndSetAndClear) {
  proto::SimFaultOptions o = DefaultSimFaultOptions();
  o.add_active_at_start(proto::FAULT_SOFT_SOIL);
  SimFaults faults(o);
  EXPECT_EQ(faults.ActiveFaults(), std::vector<proto::FaultKind>{proto::FAULT_SOFT_SOIL});
  ASSERT_TRUE(faults.SetFault(proto::FAULT_CAMERA_NOISE, true).ok());
  ASSERT_TRUE(faults.SetFault(proto::FAULT_SOFT_SOIL, false).ok());
  EXPECT_EQ(faults.ActiveFaults(), std::vector<proto::FaultKind>{proto::FAULT_CAMERA_NOISE});
  EXPECT_FALSE(faults.SetFault(proto::FAULT_KIND_UNSPECIFIED, true).ok());
}

TEST(SimFaultsTest, AStuckWheelStallsTheDriveWhichReportsHowLongItRan) {
  const SimWorld world = FlatWorld();
  SimClock clock;
  SimDrive drive(&world, &clock, DefaultSimDriveOptions());
  SimFaults faults(DefaultSimFaultOptions());
  drive.SetFaults(&faults);
  faults.SetFault(proto::FAULT_STUCK_WHEEL, true);
  const Pose2 before = *drive.TruePose();
  const DriveResult r = drive.Forward(5.0);
  EXPECT_NEAR(r.duration_s, 0.5, 1e-9);  // stuck_stall_s
  EXPECT_NEAR(r.distance_m, 0.02, 1e-9);
  EXPECT_LT(Moved(before, *drive.TruePose()), 0.02);
  faults.SetFault(proto::FAULT_STUCK_WHEEL, false);
  EXPECT_NEAR(drive.Forward(5.0).duration_s, 5.0, 1e-9);
}

TEST(SimFaultsTest, SoftSoilSpinsTheWheelsWhileTheOdometryReportsTheCommand) {
  const SimWorld world = FlatWorld();
  SimClock clock;
  SimDrive drive(&world, &clock, DefaultSimDriveOptions());
  SimFaults faults(DefaultSimFaultOptions());
  drive.SetFaults(&faults);
  faults.SetFault(proto::FAULT_SOFT_SOIL, true);
  const Pose2 before = *drive.TruePose();
  const DriveResult r = drive.Forward(5.0);
  EXPECT_NEAR(r.distance_m, 0.2, 1e-9);
  EXPECT_LT(Moved(before, *drive.TruePose()), 0.2 * (1.0 - 0.9) + 0.005);
  const Pose2 turned_from = *drive.TruePose();
  drive.TurnInPlace(5.0, TurnDirection::kLeft);  // 10 deg commanded
  EXPECT_LT(std::abs(drive.TruePose()->yaw_rad - turned_from.yaw_rad), DegToRad(2.0));
}

TEST(SimFaultsTest, AnArmEncoderFaultOffsetsTheReadingAndTheMotionsByTheSameAngle) {
  SimWorld world = FlatWorld();
  SimClock clock;
  const Pose2 start = world.start_pose();
  SimArm arm(&world, &clock, [start] { return Eigen::Isometry3d(Eigen::Translation3d(start.x_m, start.y_m, 0.0)); },
             DefaultSimArmOptions());
  SimFaults faults(DefaultSimFaultOptions());
  arm.SetFaults(&faults);
  const JointAngles before = arm.ReadJoints();
  faults.SetFault(proto::FAULT_ARM_ENCODER, true);
  const JointAngles after = arm.ReadJoints();
  EXPECT_NEAR(RadToDeg(after[1] - before[1]), 6.0, 1e-9);  // joint 2
  EXPECT_DOUBLE_EQ(after[0], before[0]);
  // Driving joint 2 "back" to its old reading moves the real joint 6 deg the wrong way.
  const JointAngles true_before = arm.TrueJoints();
  ASSERT_TRUE(arm.MoveTo(before).fault.empty());
  EXPECT_NEAR(RadToDeg(arm.TrueJoints()[1] - true_before[1]), -6.0, 0.05);
}

}  // namespace
}  // namespace rover
