#include "rover_server/behaviors/command_factory.h"

#include <cmath>
#include <limits>

#include <gtest/gtest.h>

namespace rover {
namespace {

proto::DriveOptions Limits() {
  proto::DriveOptions d;
  d.set_max_distance_m(10.0);
  d.set_max_rotation_deg(360.0);
  d.set_increment_m(0.2);
  d.set_increment_deg(10.0);
  return d;
}

proto::Command Drive(double m) {
  proto::Command c;
  c.mutable_drive_forward()->set_distance_m(m);
  return c;
}

TEST(CommandFactoryTest, ValidMotionsBecomeBehaviors) {
  auto made = MakeBehavior(Drive(0.4), Limits());
  ASSERT_NE(made.behavior, nullptr);
  EXPECT_EQ(made.behavior->Name(), "drive_forward");
  proto::Command rotate;
  rotate.mutable_rotate()->set_angle_deg(-30);
  ASSERT_NE(MakeBehavior(rotate, Limits()).behavior, nullptr);
}

TEST(CommandFactoryTest, OutOfRangeAndNonFiniteArgumentsAreRejectedWithReason) {
  for (double bad : {0.0, 10.5, -11.0, std::nan(""), std::numeric_limits<double>::infinity()}) {
    auto made = MakeBehavior(Drive(bad), Limits());
    EXPECT_EQ(made.behavior, nullptr) << bad;
    EXPECT_EQ(made.reason, proto::REASON_OUT_OF_RANGE) << bad;
    EXPECT_NE(made.message.find("out of range"), std::string::npos) << made.message;
  }
  proto::Command rotate;
  rotate.mutable_rotate()->set_angle_deg(400);
  EXPECT_EQ(MakeBehavior(rotate, Limits()).reason, proto::REASON_OUT_OF_RANGE);
}

TEST(CommandFactoryTest, AnEmptyCommandIsUnknown) {
  auto made = MakeBehavior(proto::Command(), Limits());
  EXPECT_EQ(made.behavior, nullptr);
  EXPECT_EQ(made.reason, proto::REASON_UNKNOWN_COMMAND);
  EXPECT_EQ(CommandName(proto::Command()), "unknown");
  EXPECT_EQ(CommandName(Drive(1)), "drive_forward");
}

}  // namespace
}  // namespace rover
