// MicroArm-I's commands through the server and the link: start-up homing, designation, the
// routines' life cycle with their results in the final ack, the refusals, and arm telemetry.
#include <cstdio>
#include <fstream>
#include <string>
#include <unistd.h>

#include <gtest/gtest.h>

#include "ground_station/link/rover_link.h"
#include "tests/support/loopback_server.h"
#include "tests/support/test_pki.h"
#include "tests/support/wait_for.h"

namespace rover {
namespace {

using testing::LoopbackServer;
using testing::WaitFor;

LinkOptions Options(std::uint16_t port) {
  LinkOptions o;
  o.port = port;
  o.tls = testing::GetTestPki().commander;
  o.client_name = "arm-test";
  o.request_authority = true;
  o.connect_timeout_s = 3.0;
  return o;
}

// The flat test yard with one 4 cm sample 0.62 m ahead of the rover's start (0.5, 3.0, facing +x).
// Named by process: ctest runs each test in a process of its own, in parallel (and other checkouts
// run theirs on the same machine), and a yard file another process is rewriting reads as empty.
std::string YardWithSample() {
  const std::string path = ::testing::TempDir() + "/arm_commands_yard_" + std::to_string(getpid()) + ".textproto";
  std::ofstream out(path);
  out << "name: \"arm_yard\"\nsize_x_m: 6\nsize_y_m: 6\nbase_softness: 0.3\nstart_x_m: 0.5\nstart_y_m: 3.0\n"
         "rocks { id: 5 x_m: 1.12 y_m: 3.03 radius_x_m: 0.02 radius_y_m: 0.02 radius_z_m: 0.014 embed_m: 0.003 sample: true }\n";
  return path;
}

proto::RoverConfig Config(double real_time_factor = 0.0) {
  proto::RoverConfig c = testing::TestConfig();
  c.mutable_sim()->set_world_file(YardWithSample());
  c.mutable_sim()->set_real_time_factor(real_time_factor);
  return c;
}

proto::Command PointCommand(const char* kind, double x, double y, double z) {
  proto::Command c;
  proto::ArmTarget* t = std::string(kind) == "image"    ? c.mutable_image_sample()->mutable_target()
                        : std::string(kind) == "acquire" ? c.mutable_acquire_sample()->mutable_target()
                                                         : c.mutable_abrade_sample()->mutable_target();
  t->mutable_point_rover_m()->set_x_m(x);
  t->mutable_point_rover_m()->set_y_m(y);
  t->mutable_point_rover_m()->set_z_m(z);
  return c;
}

TEST(ArmCommandsTest, ArmIsHomedAtStartupAndShowsInTelemetry) {
  LoopbackServer server(Config());
  RoverLink link(Options(server.port()));
  ASSERT_TRUE(link.Connect().ok());
  ASSERT_TRUE(WaitFor([&] {
    auto t = link.latest_telemetry();
    return t && t->has_arm() && t->arm().homed();
  }, 10.0));
  const proto::ArmTelemetry arm = link.latest_telemetry()->arm();
  EXPECT_EQ(arm.joints_rad_size(), 5);
  EXPECT_EQ(arm.frames_rover_m_size(), 6);
  EXPECT_EQ(arm.microstrain_size(), 2);
  EXPECT_NEAR(arm.joints_rad(0), DegToRad(90.0), DegToRad(1.0));  // stowed
  EXPECT_GT(arm.tool_rover_m().z_m(), 0.1);
}

TEST(ArmCommandsTest, DesignatedSampleIsImagedAndCachedByItsId) {
  LoopbackServer server(Config());
  RoverLink link(Options(server.port()));
  ASSERT_TRUE(link.Connect().ok());
  proto::Command designate;
  auto* d = designate.mutable_designate_sample();
  // Where the cameras would see the sample's near side.
  d->mutable_point_rover_m()->set_x_m(0.607);
  d->mutable_point_rover_m()->set_y_m(0.03);
  d->mutable_point_rover_m()->set_z_m(0.014);
  auto designated = link.Execute(designate, 10.0);
  ASSERT_TRUE(designated.ok());
  ASSERT_EQ(designated->state(), proto::ACK_COMPLETED) << designated->message();
  const std::uint32_t id = designated->arm_result().sample_id();
  EXPECT_GT(id, 0u);

  proto::Command image;
  image.mutable_image_sample()->mutable_target()->set_sample_id(id);
  auto imaged = link.Execute(image, 60.0);
  ASSERT_TRUE(imaged.ok());
  ASSERT_EQ(imaged->state(), proto::ACK_COMPLETED) << imaged->message();
  const std::string& png = imaged->arm_result().micro_image_png();
  ASSERT_GT(png.size(), 8u);
  EXPECT_EQ(png.substr(1, 3), "PNG");

  proto::Command acquire;
  acquire.mutable_acquire_sample()->mutable_target()->set_sample_id(id);
  auto acquired = link.Execute(acquire, 60.0);
  ASSERT_TRUE(acquired.ok());
  ASSERT_EQ(acquired->state(), proto::ACK_COMPLETED) << acquired->message();
  EXPECT_EQ(server.sim().arm().cache().sample_ids(), std::vector<std::uint32_t>{5});
  ASSERT_TRUE(WaitFor([&] {
    auto t = link.latest_telemetry();
    return t && t->arm().cache_fill_fraction() > 0.0 && t->arm().cached_sample_ids_size() == 1;
  }, 5.0));
  // The id is used up: it is in the cache now.
  auto again = link.Execute(acquire, 10.0);
  ASSERT_TRUE(again.ok());
  EXPECT_EQ(again->state(), proto::ACK_REJECTED);
  EXPECT_NE(again->message().find("no sample"), std::string::npos) << again->message();
}

TEST(ArmCommandsTest, BadTargetsAreRejectedWithTheReason) {
  LoopbackServer server(Config());
  RoverLink link(Options(server.port()));
  ASSERT_TRUE(link.Connect().ok());
  auto under = link.Execute(PointCommand("image", 0.1, 0.0, 0.02), 10.0);
  ASSERT_TRUE(under.ok());
  EXPECT_EQ(under->state(), proto::ACK_REJECTED);
  EXPECT_EQ(under->reason(), proto::REASON_OUT_OF_RANGE);
  EXPECT_NE(under->message().find("under the rover"), std::string::npos) << under->message();
  auto far = link.Execute(PointCommand("abrade", 1.4, 0.0, 0.02), 10.0);
  ASSERT_TRUE(far.ok());
  EXPECT_EQ(far->state(), proto::ACK_REJECTED);
  EXPECT_EQ(far->reason(), proto::REASON_UNREACHABLE);
  proto::Command trench;
  trench.mutable_dig_trench()->set_x_m(0.7);
  trench.mutable_dig_trench()->set_length_m(0.15);
  trench.mutable_dig_trench()->set_depth_m(0.5);
  auto deep = link.Execute(trench, 10.0);
  ASSERT_TRUE(deep.ok());
  EXPECT_EQ(deep->state(), proto::ACK_REJECTED);
  EXPECT_NE(deep->message().find("depth"), std::string::npos) << deep->message();
  proto::Command unknown;
  unknown.mutable_abrade_sample()->mutable_target()->set_sample_id(99);
  auto missing = link.Execute(unknown, 10.0);
  ASSERT_TRUE(missing.ok());
  EXPECT_EQ(missing->state(), proto::ACK_REJECTED);
}

TEST(ArmCommandsTest, ToolCommandsAreRefusedWhileTheRoverDrives) {
  LoopbackServer server(Config(20.0));  // 20x life: a 1 m drive takes ~1.3 s of wall time
  RoverLink link(Options(server.port()));
  ASSERT_TRUE(link.Connect().ok());
  ASSERT_TRUE(WaitFor([&] {
    auto t = link.latest_telemetry();
    return t && t->arm().homed() && t->active_command().empty();
  }, 20.0));
  proto::Command drive;
  drive.mutable_drive_forward()->set_distance_m(1.0);
  auto sequence = link.Send(drive);
  ASSERT_TRUE(sequence.ok());
  ASSERT_TRUE(WaitFor([&] {
    auto t = link.latest_telemetry();
    return t && t->active_command() == "drive_forward";
  }, 10.0));
  auto refused = link.Execute(PointCommand("image", 0.62, 0.0, 0.02), 10.0);
  ASSERT_TRUE(refused.ok());
  EXPECT_EQ(refused->state(), proto::ACK_REJECTED);
  EXPECT_EQ(refused->reason(), proto::REASON_BUSY);
  EXPECT_NE(refused->message().find("driving"), std::string::npos) << refused->message();
  proto::Command stop;
  stop.mutable_stop();
  ASSERT_TRUE(link.Execute(stop, 5.0).ok());
  EXPECT_TRUE(link.AwaitFinal(*sequence, 10.0).has_value());
}

}  // namespace
}  // namespace rover
